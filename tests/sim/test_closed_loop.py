"""Closed loop (issue 4): the generated C controller against the truth plant.

Regression bounds of the scenarios, C loop against the Python reference loop, the simulate CLI.
"""

from __future__ import annotations

import json
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from pamgen.sim.report import metrics
from pamgen.sim.runs import ScenarioRunner
from pamgen.sim.scenario import ScenarioError, load_scenario
from pamgen.sim.simulate import COLUMNS, run_c, run_python
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import ROOT

G = 9.81


@cache
def _metrics(name, on=True):
    sc = load_scenario(name)
    res = ScenarioRunner(sc).run(control_on=on)  # the scenario's truth plant
    return metrics(res, 1e-3, sc.duration_s), res


def test_fig5_regression_bounds():
    m, res = _metrics("fig5")
    assert m["max_dynamic_error_m"] <= 1e-3
    assert m["static_error_m"] <= 10e-6
    assert m["fault_steps"] == 0
    assert m["valve_saturated_fraction"] < 0.05
    # the move happened: from 300 mm to 50 mm
    assert res.col("z_m")[0] == pytest.approx(0.300, abs=1e-6)
    assert res.col("z_m")[-1] == pytest.approx(0.050, abs=10e-6)


def test_fig5_mismatch_regression_bounds():
    m, _ = _metrics("fig5_mismatch")
    assert m["max_dynamic_error_m"] <= 2e-3
    assert m["static_error_m"] <= 20e-6
    assert m["fault_steps"] == 0


def test_fig6_disturbance_estimate_and_damping():
    on, res_on = _metrics("fig6", True)
    off, res_off = _metrics("fig6", False)
    # 10 kg more than the controller's model: F_dis = -10 kg * g
    assert on["fdis_final_N"] == pytest.approx(-10 * G, rel=0.10)
    assert on["max_error_m"] <= 0.1 * off["max_error_m"]
    # before the mass step both hold 150 mm
    i = int(1.9 / 1e-3)
    assert abs(res_on.col("z_m")[i] - 0.150) < 20e-6
    # without the outer loop the muscle sags like a lightly damped spring (paper: ~20 mm)
    assert 5e-3 < off["max_error_m"] < 0.1


def test_c_loop_equals_python_loop():
    """Same scenario through the Python reference controller and Python truth plant.

    Both evaluate the same IEEE operations (CasADi's evaluator vs the printed C, the same libm),
    so the trajectories agree to rounding; stated tolerance 1 nm in position, 1 uV in command.
    """
    sc = load_scenario("fig5")
    n = 3000  # the whole move and its end
    c = run_c(sc).data[:n]
    p = run_python(replace(sc, duration_s=n * 1e-3)).data
    cols = {"z_m": 1e-9, "p_Pa": 1e-3, "valve_V": 1e-6}
    for name, tol in cols.items():
        j = COLUMNS.index(name)
        assert np.max(np.abs(c[:, j] - p[:, j])) <= tol, name


def test_simulate_cli_writes_outputs(tmp_path):
    res = run_pamgen("simulate", "fig6", "--out", tmp_path, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    names = {p.name for p in tmp_path.iterdir()}
    assert {
        "fig6_on.csv",
        "fig6_off.csv",
        "fig6.png",
        "fig6_disturbance.png",
        "metrics.json",
    } <= names
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in (
        "max_dynamic_error_m",
        "static_error_m",
        "rms_error_m",
        "fdis_final_N",
        "valve_saturated_fraction",
    ):
        assert np.isfinite(m[key]), key
    assert (tmp_path / "fig6.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    header = (tmp_path / "fig6_on.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t_s", "z_m", "zdot_m_per_s"]


def test_unknown_scenario_exit_2(tmp_path):
    res = run_pamgen("simulate", "fig99", "--out", tmp_path, cwd=ROOT)
    assert res.returncode == 2
    assert "no such scenario" in res.stderr and "fig5" in res.stderr


@pytest.mark.parametrize(
    "edit,key",
    [
        (("duration_s = 6.0", "duration_s = -1.0"), "scenario.duration_s"),
        (("v_max_m_per_s = 0.15", 'v_max_m_per_s = "fast"'), "move.v_max_m_per_s"),
        (("seed = 1", "seed = 1\nbogus = 3"), "truth.bogus"),
        (('runs = ["on"]', 'runs = ["maybe"]'), "scenario.runs"),
        (('method = "dp54"', 'method = "euler"'), "truth.integrator.method"),
        (("rtol = 1.0e-8", "rtol = 0.5"), "truth.integrator.rtol"),
        (("rtol = 1.0e-8", "rtol = 1.0e-8\nsteps = 3"), "truth.integrator.steps"),
        (("seed = 1", "seed = 1\nsubsteps = 0"), "truth.substeps"),
    ],
)
def test_bad_scenario_names_key(tmp_path, edit, key):
    text = (ROOT / "scenarios" / "fig5.toml").read_text()
    assert edit[0] in text
    f = tmp_path / "bad.toml"
    f.write_text(text.replace(edit[0], edit[1]).replace("../params", str(ROOT / "params")))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(f)
    assert key in str(exc.value)
