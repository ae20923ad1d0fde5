"""The margin gate of ``pamgen generate`` and ``pamgen analyze --strict`` (issue 27, item 2).

* the reference rig passes: every bound at every analysed operating point;
* designs of three classes that break a bound (the paper's hand-picked poles: phase margin
  29.5 deg; a fast tracking loop: a small phase margin; a slow observer: an unstable closed
  loop) are refused with exit 2, naming the pole keys, the bound and where it breaks, and
  nothing is written; ``--warn-margins`` generates them with a warning;
* the gate works without python-control (its import blocked in a subprocess);
* ``analyze --strict`` exits 1 exactly when a bound breaks;
* a second check of the same file reads the cached verdict.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from pamgen.model import margin_gate
from pamgen.model.loop_margins import analyze_params
from pamgen.model.param_write import dump_params
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import PARAMS_FILE, ROOT, reference_params

#: designs that break a bound, by class: (tracking, observer, velocity), what the error names
BROKEN = {
    "paper-poles": (((-20.0, -25.0, -30.0), (-80.0, -100.0), -300.0), "phase_margin_deg"),
    "fast-tracking": (((-40.0, -50.0, -60.0), (-80.0, -100.0), -725.0), "phase_margin_deg"),
    "slow-observer": (((-5.0, -6.0, -7.0), (-20.0, -25.0), -725.0), "closed loop unstable"),
}


def _write(tmp_path, name, design):
    P, O, c = design  # noqa: E741 - the paper's name
    p = reference_params().replace(
        controller__tracking_poles_per_s=P,
        controller__observer_poles_per_s=O,
        controller__velocity_observer_pole_per_s=c,
    )
    path = tmp_path / f"{name}.toml"
    path.write_text(dump_params(p))
    return path


def test_reference_rig_meets_every_bound_at_every_operating_point():
    p = reference_params()
    verdict = margin_gate.loop_verdict(p)
    assert verdict.holds, verdict.broken
    assert verdict.analysed >= 30
    for r in analyze_params(p):
        if r.margins is None:
            continue
        assert r.margins.closed_loop_stable
        assert r.margins.phase_margin_deg >= 30.0 and r.margins.gain_margin_dB >= 6.0


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_generate_refuses_a_design_that_breaks_a_bound(tmp_path, case):
    design, what = BROKEN[case]
    path = _write(tmp_path, case, design)
    out = tmp_path / "gen"
    res = run_pamgen("generate", "--params", path, "--out", out)
    assert res.returncode == 2, res.stderr
    assert "controller.tracking_poles_per_s" in res.stderr and what in res.stderr
    assert "breaks a margin bound" in res.stderr and "pamgen tune" in res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists()  # nothing written
    warned = run_pamgen("generate", "--params", path, "--out", out, "--warn-margins")
    assert warned.returncode == 0, warned.stderr
    assert "warning:" in warned.stderr and what in warned.stderr
    assert (out / "pam_controller.c").is_file()


def test_a_refused_design_leaves_an_existing_output_unchanged(tmp_path):
    out = tmp_path / "gen"
    assert run_pamgen("generate", "--params", PARAMS_FILE, "--out", out).returncode == 0
    before = {f: f.read_bytes() for f in out.rglob("*") if f.is_file()}
    path = _write(tmp_path, "paper", BROKEN["paper-poles"][0])
    assert run_pamgen("generate", "--params", path, "--out", out).returncode == 2
    assert {f: f.read_bytes() for f in out.rglob("*") if f.is_file()} == before


def test_the_gate_works_without_python_control(tmp_path):
    """python-control's import blocked: the gate still refuses and passes (NumPy/SciPy only)."""
    bad = _write(tmp_path, "paper", BROKEN["paper-poles"][0])
    code = textwrap.dedent(
        f"""
        import sys
        sys.modules["control"] = None  # import control raises ImportError
        from pamgen.cli.main import main
        import pamgen.model.margin_gate as gate
        gate.cached = lambda name, sources, build, *a, **k: build()  # computed, not read back
        bad = main(["generate", "--params", {str(bad)!r}, "--out", {str(tmp_path / "g1")!r}, "-q"])
        good = main(["generate", "--params", {str(PARAMS_FILE)!r}, "--out",
                     {str(tmp_path / "g2")!r}, "-q"])
        print(bad, good, "scipy.signal" in sys.modules)
        """
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=600
    )
    assert res.stdout.splitlines()[-1].split() == ["2", "0", "False"], (res.stdout, res.stderr)
    assert "breaks a margin bound" in res.stderr


def test_analyze_strict_exits_1_exactly_when_a_bound_breaks(tmp_path):
    bad = _write(tmp_path, "paper", BROKEN["paper-poles"][0])
    loose = run_pamgen("analyze", "--params", bad, "--out", tmp_path / "a1", "-q")
    assert loose.returncode == 0 and "BROKEN" in loose.stdout
    strict = run_pamgen("analyze", "--params", bad, "--out", tmp_path / "a2", "-q", "--strict")
    assert strict.returncode == 1 and "phase_margin_deg 29.45 < 30" in strict.stderr
    assert (tmp_path / "a2" / "margins.json").is_file()  # written all the same
    good = run_pamgen("analyze", "--out", tmp_path / "a3", "-q", "--strict")
    assert good.returncode == 0 and "hold" in good.stdout


def test_a_second_check_reads_the_cached_verdict(tmp_path, monkeypatch):
    p = reference_params().replace(controller__velocity_observer_pole_per_s=-700.0)
    first = margin_gate.loop_verdict(p)

    def no_analysis(*a, **k):
        raise AssertionError("linearised again")

    import pamgen.model.loop_margins as lm

    monkeypatch.setattr(lm, "analyze_params", no_analysis)
    assert margin_gate.loop_verdict(p) == first
    changed = p.replace(controller__velocity_observer_pole_per_s=-701.0)
    with pytest.raises(AssertionError, match="linearised again"):
        margin_gate.loop_verdict(changed)  # another file: another key
