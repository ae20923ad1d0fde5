"""``pamgen tune`` against evidence it was not derived from.

* the generated C does not depend on the poles (what lets the tuner run every pole set in one
  compiled loop): two designs' sources differ in default values only;
* the tuner's closed loops are the scenario runs: fig5 and fig6 of ``pamgen simulate`` (the
  consistent truth, DP5(4)) and the independent plant's ``run_closed_loop``;
* the noise-driven valve activity predicted from the linearised loop (Lyapunov) is what the
  nonlinear C loop shows with the same pressure noise and encoder;
* on the rig identified from data/imperfect_rig, ``tune`` writes a file that passes the margin
  gate at every operating point, with only the three pole lines changed, and whose C loop
  meets the fig5 and fig6 bounds; the reference rig's shipped poles are tune's own choice;
* a budget nothing meets: exit 1 and nothing written; an invalid file: exit 2.
"""

from __future__ import annotations

import difflib
import re

import pytest

from pamgen.model.loop_linear import Linearizer
from pamgen.model.loop_noise import valve_noise
from pamgen.model.margin_gate import loop_verdict
from pamgen.model.param_io import load_params
from pamgen.model.param_write import dump_params
from pamgen.sim.report import metrics
from pamgen.sim.rig_loop import run_closed_loop
from pamgen.sim.scenario import load_scenario
from pamgen.sim.simulate import run_c
from pamgen.sim.tune_loops import LOOP_BOUNDS, ClosedLoops
from pamgen.sim.tune_search import Design
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import PARAMS_FILE, ROOT, reference_params

POLE_KEYS = ("tracking_poles_per_s", "observer_poles_per_s", "velocity_observer_pole_per_s")


@pytest.fixture(scope="module")
def loops():
    cl = ClosedLoops(PARAMS_FILE, reference_params())
    yield cl
    cl.close()


def test_generated_code_does_not_depend_on_the_poles(tmp_path):
    dirs = []
    for i, d in enumerate(
        [
            Design((-20.0, -25.0, -30.0), (-67.9, -84.8), -725.0),
            Design((-9.0,) * 3, (-50.0,) * 2, -400.0),
        ]
    ):
        f = tmp_path / "rig.toml"  # one name: the banners are the same
        f.write_text(dump_params(d.apply(reference_params())))
        out = tmp_path / f"gen{i}"
        assert run_pamgen("generate", "--params", f, "--out", out, "--warn-margins").returncode == 0
        dirs.append(out)
    number = re.compile(r"-?\d+(\.\d+)?([eE][-+]?\d+)?")
    for f in sorted(dirs[0].rglob("*.[ch]")):
        a, b = f.read_text(), (dirs[1] / f.relative_to(dirs[0])).read_text()
        if f.name in ("pam_params.c", "pam_gains.c"):  # the default values, their signs, and
            # where the formatter breaks lines and puts the unit comments around them
            a, b = (re.sub(r"/\*.*?\*/|\s+", "", number.sub("N", x), flags=re.S) for x in (a, b))
            a, b = (x.replace("(-PAM_R(N))", "PAM_R(N)") for x in (a, b))
        assert a == b, f.name


def test_the_closed_loops_are_the_scenario_runs(loops):
    p = reference_params()
    for name, mine in (("fig5", loops.fig5_model(p)), ("fig6", loops.fig6_model(p))):
        sc = load_scenario(name)
        m = metrics(run_c(sc), p.controller.sample_period_s, sc.duration_s)
        # RK4 (10 substeps) against DP5(4): the same loop integrated apart
        assert mine.dynamic_m == pytest.approx(m["max_dynamic_error_m"], rel=0.02), name
        assert mine.static_m <= LOOP_BOUNDS["static_m"] and m["static_error_m"] <= 10e-6
    sc = load_scenario("fig5")
    m = metrics(run_closed_loop(sc), p.controller.sample_period_s, sc.duration_s)
    ind = loops.fig5_independent(p)
    assert ind.dynamic_m == pytest.approx(m["max_dynamic_error_m"], rel=1e-9)
    assert ind.static_m == pytest.approx(m["static_error_m"], rel=1e-9)


@pytest.mark.parametrize("v", [-0.1437, 0.1437])
def test_valve_noise_prediction_is_what_the_c_loop_shows(loops, v):
    """Cruising through mid-range with and without the pressure noise: the Lyapunov prediction
    of the linearised loop is the nonlinear C loop's.  (At a speed that is not a whole number
    of encoder counts per sample; the encoder's share: the same going down; see docs for the
    limits: slow upward motion near the dead zone adds up to 85 %.)"""
    p = reference_params()
    q, sigma = p.sensors.encoder_resolution_m, p.sensors.pressure_noise_Pa
    mid = 0.5 * (p.controller.z_min_m + p.controller.z_max_m)
    predicted = valve_noise(Linearizer(p).linearize(mid, v), q, sigma)
    pressure_only = loops.ramp_noise(p, v, encoder=False)
    assert pressure_only == pytest.approx(predicted.pressure_V, rel=0.1)
    if v < 0:  # venting: the valve's map is smooth around the command
        assert loops.ramp_noise(p, v) == pytest.approx(predicted.total_V, rel=0.1)


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    d = tmp_path_factory.mktemp("imperfect")
    out = d / "identified.toml"
    res = run_pamgen("identify", ROOT / "data" / "imperfect_rig", "--out", out, "-q")
    assert res.returncode == 0, res.stderr
    return out


def test_tune_of_the_identified_imperfect_rig_passes_the_bounds(identified, tmp_path):
    out = tmp_path / "tuned.toml"
    res = run_pamgen("tune", identified, "--out", out, "-q")
    assert res.returncode == 0, res.stderr
    assert "CHOSEN" in res.stdout and "candidate" in res.stdout.splitlines()[0]
    tuned = load_params(out)
    verdict = loop_verdict(tuned)  # the gate of generate: every operating point
    assert verdict.holds, verdict.broken
    assert verdict.worst["phase_margin_deg"]["value"] >= 30.0
    assert run_pamgen("generate", "--params", out, "--out", tmp_path / "gen").returncode == 0
    # only the three pole lines changed, comments and layout kept
    diff = [
        ln
        for ln in difflib.unified_diff(
            identified.read_text().splitlines(), out.read_text().splitlines(), n=0
        )
        if ln[:1] in "+-" and not ln.startswith(("+++", "---"))
    ]
    assert diff and all(ln[1:].startswith(POLE_KEYS) for ln in diff), diff
    # the tuned controller in the C loop, on the model and on the independent plant
    cl = ClosedLoops(identified, load_params(identified))
    try:
        for err in (cl.fig5_model(tuned), cl.fig5_independent(tuned), cl.fig6_model(tuned)):
            assert err.breaks() == []
    finally:
        cl.close()


def test_the_reference_rig_ships_tunes_own_choice(tmp_path):
    """Tuning the shipped file again gives its own poles back (and writes them unchanged)."""
    copy = tmp_path / "rig.toml"
    copy.write_bytes(PARAMS_FILE.read_bytes())
    res = run_pamgen("tune", copy, "--out", copy, "-q")
    assert res.returncode == 0, res.stderr
    assert copy.read_bytes() == PARAMS_FILE.read_bytes()
    assert "nothing changed" in res.stdout


def test_tune_exits_1_when_no_design_passes_and_writes_nothing(tmp_path):
    out = tmp_path / "never.toml"
    res = run_pamgen("tune", PARAMS_FILE, "--out", out, "--max-valve-noise", "1", "-q")
    assert res.returncode == 1 and "error:" in res.stderr and "noise" in res.stderr
    assert not out.exists()


def test_tune_of_an_invalid_file_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PARAMS_FILE.read_text().replace("mass_kg = 90.0", "mass_kg = -90.0"))
    res = run_pamgen("tune", bad, "--out", tmp_path / "x.toml", "-q")
    assert res.returncode == 2 and "load.mass_kg" in res.stderr
    assert not (tmp_path / "x.toml").exists()
