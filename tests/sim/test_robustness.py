"""pamgen robustness: a small run (8 plants, 2 workers), its outputs, exact replay, bad input."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from pamgen.cli.main import main
from pamgen.sim.report import metrics
from pamgen.sim.robustness import (
    FACTORS,
    Spread,
    SpreadError,
    draw_factors,
    load_spread,
    run_robustness,
)
from pamgen.sim.robustness_report import write_outputs
from pamgen.sim.runs import ScenarioRunner
from pamgen.sim.scenario import load_scenario

N = 8


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("rob")
    # a static bound of 2 um makes some plants fail, so failing files are written
    spread = Spread(dict.fromkeys(FACTORS, 0.1), {"hysteresis": {"fraction": 0.03}})
    run = run_robustness(
        "fig5",
        N,
        spread=spread,
        workers=2,
        seed=7,
        bounds={"dynamic_m": 2e-3, "static_m": 2e-6},
        progress=False,
    )
    return out, run, write_outputs(run, out)


def test_small_run(result):
    """One run (the fixture costs seconds; under xdist each test would repeat it)."""
    _summary_and_csv(*result)
    _envelope_verdict_from_the_hold_pressure(*result)
    _failing_plant_replays_exactly(*result)


def _summary_and_csv(out, run, summary):
    s = json.loads((out / "summary.json").read_text())
    assert s["n"] == N and s["feasible"] + s["infeasible"] == N
    for key in ("dynamic_m", "whole_run_m", "static_m"):
        e = s["errors"]["all"][key]
        assert e["median"] <= e["p95"] <= e["max"]
    rows = list(csv.DictReader((out / "plants.csv").open()))
    assert len(rows) == N
    passed = [int(r["passed"]) for r in rows]
    assert s["pass_fraction"] == pytest.approx(sum(passed) / N)
    for r in rows:  # the pass verdict follows the bounds
        ok = float(r["dynamic_error_m"]) <= 2e-3 and float(r["static_error_m"]) <= 2e-6
        assert int(r["passed"]) == int(ok and not int(r["diverged"]))
    for name in ("histogram.png", "worst_dynamic.png", "worst_static.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the draws: seeded, independent of the workers, inside the spread
    f = draw_factors(N, run.spread, 7)
    assert np.all(np.abs(f - 1) <= 0.1)
    got = np.array([[float(r[f"f_{k}"]) for k in FACTORS] for r in rows])
    np.testing.assert_allclose(got, f, rtol=1e-8)


def _envelope_verdict_from_the_hold_pressure(out, run, summary):
    """Independent evidence: a plant whose hold at 300 mm (the start of fig5) needs more than
    pressure_max, by eq. (8)/(12) with the drawn mass and area, is outside the envelope, and
    one that holds with margin and moves like the nominal rig is inside."""
    from pamgen.sim.robustness import drawn_params

    ctx = run.context
    c = ctx.base_params.controller
    for r in run.rows:
        f = np.array([r[f"f_{k}"] for k in FACTORS])
        p = drawn_params(ctx.base_params, f)
        a300 = sum(ci * 0.3**i for i, ci in enumerate(p.muscle.area_coeffs))
        hold = p.gas.ambient_pressure_Pa + p.load.mass_kg * p.load.gravity_m_per_s2 / a300
        if hold > c.pressure_max_Pa:
            assert not r["feasible"] and r["envelope_margin"] > 0
        if r["feasible"]:
            assert r["envelope_margin"] <= 0 and r["slowdown"] == 1.0


def _failing_plant_replays_exactly(out, run, summary):
    files = sorted((out / "failing").glob("*.toml"))
    assert len(files) == summary["failing_files"] == N - sum(r["passed"] for r in run.rows)
    assert files, "the tight static bound should fail some plant"
    f = files[0]
    row = next(r for r in run.rows if f.stem.endswith(f"{r['plant']:04d}"))
    sc = load_scenario(f)
    m = metrics(ScenarioRunner(sc).run(), 1e-3, sc.duration_s)
    assert m["max_dynamic_error_m"] == row["dynamic_error_m"]
    assert m["static_error_m"] == row["static_error_m"]
    assert m["fdis_final_N"] == row["fdis_final_N"]


def test_bad_spread_file_exit_2(tmp_path, capsys):
    bad = tmp_path / "spread.toml"
    bad.write_text('[spread]\nmass = 1.5\nweight = 0.1\n[truth.hysteresis]\nfraction = "a"\n')
    with pytest.raises(SpreadError) as exc:
        load_spread(bad)
    for key in ("spread.mass", "spread.weight", "truth.hysteresis.fraction"):
        assert key in str(exc.value)
    assert (
        main(["robustness", "fig5", "--n", "2", "--spread", str(bad), "--out", str(tmp_path)]) == 2
    )
    assert "spread.mass" in capsys.readouterr().err
    assert main(["robustness", "fig5", "--n", "0", "--out", str(tmp_path)]) == 2


def test_progress_bar_only_on_a_terminal(tmp_path):
    """The robustness bar goes through pamgen's one progress path: nothing into a redirected
    stderr, a bar with the plant count on a terminal."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "pamgen.cli.main", "robustness", "fig5", "--n", "2"]
    cmd += ["--workers", "1", "--out", str(tmp_path / "r")]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""  # redirected: no bar, no carriage returns
    from pamgen.core import progress

    shown = []

    class FakeBar:
        def __init__(self, **kw):
            shown.append(kw)

        def update(self, n):
            shown.append(n)

        def close(self):
            shown.append("closed")

        def set_postfix_str(self, s):
            pass

    import tqdm

    orig = (progress._isatty, tqdm.tqdm)
    progress._isatty, tqdm.tqdm = (lambda: True), FakeBar
    try:
        run_robustness("fig5", 2, workers=1, progress=True)
    finally:
        progress._isatty, tqdm.tqdm = orig
    assert shown[0]["total"] == 2 and "plants" in shown[0]["bar_format"]
    assert sum(x for x in shown[1:] if isinstance(x, int)) == 2 and shown[-1] == "closed"
