"""What the identified f_c does in closed loop at another load, with hysteresis in the plant.

The controller identified from the hysteresis-alone dataset of
:mod:`benchmarks.ident_effects_table` (and, with ``--pythonpath DIR``, the one another
checkout's ``identify`` gives, as ``old``) runs the paper's fig5 move against the independent
plant with that hysteresis (3 %) at 50 kg (the controllers' operating load set to 50 kg too),
without the controller's hysteresis compensation.  Prints the static, RMS and largest dynamic
errors; ``--json FILE`` writes them (tools/docs_sources.py, source ``ident_static_load``).

Usage: ``.venv/bin/python -m benchmarks.ident_static_load [--pythonpath DIR] [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

from pamgen.model.param_io import load_params
from pamgen.model.param_write import dump_params

MASS_KG = 50.0


def _at_mass(src: Path, dst: Path, **changes: float) -> Path:
    p = load_params(src).replace(load__mass_kg=MASS_KG, **changes)
    dst.write_text(dump_params(p, "at 50 kg"))
    return dst


def run(truth: Path, ctrl: Path) -> dict[str, float]:
    """fig5 at 50 kg: the controller of ``ctrl`` against the plant with 3 % hysteresis."""
    from pamgen.identify.reidentify import two_rig_scenario
    from pamgen.identify.simulated_data import Imperfections, truth_vector
    from pamgen.sim.report import metrics
    from pamgen.sim.rig_loop import LoopRunner, pressure_noise

    sc = two_rig_scenario("fig5", truth, ctrl, name="fig5_50kg")
    runner = LoopRunner.for_scenario(sc)
    rig = truth_vector(truth, Imperfections(hysteresis_fraction=0.03))
    res = runner.run(rig, pressure_noise(sc.n_steps, 200.0, 1))
    return metrics(res, runner.sample_period_s, sc.duration_s)


def _identify_old(d: Path, out: Path, pythonpath: str, cwd: Path) -> None:
    """Identify ``d`` with the code under ``pythonpath`` (a child process) into ``out``."""
    cmd = [sys.executable, "-m", "pamgen.cli.main", "identify", str(d), "--out", str(out)]
    cmd.append("--quiet")
    env = {**os.environ, "PYTHONPATH": pythonpath}
    subprocess.run(cmd, env=env, check=True, capture_output=True, cwd=cwd)


def main() -> int:
    from benchmarks.ident_effects_table import datasets
    from pamgen.identify.write import identify_to_file

    ap = argparse.ArgumentParser()
    ap.add_argument("--pythonpath", help="another checkout's code: its identify as 'old'")
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args()
    d = datasets()["hysteresis 3 %"]
    report: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        tags = ("new",)
        if args.pythonpath:
            _identify_old(d, t / "old.toml", args.pythonpath, t)
            tags = ("old", "new")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            identify_to_file(d, t / "new.toml")
        truth = _at_mass(d / "true_params.toml", t / "truth50.toml")
        for tag in tags:
            # the identified f_c alone: the controller's hysteresis compensation off
            ctrl = _at_mass(t / f"{tag}.toml", t / f"{tag}50.toml", muscle__hysteresis_fraction=0.0)
            fc = load_params(ctrl).load.coulomb_friction_N
            m = run(truth, ctrl)
            report[tag] = {"coulomb_friction_N": fc, **m}
            print(
                f"{tag} identify (f_c = {fc:.1f} N): static {m['static_error_m'] * 1e6:.2f} um, "
                f"RMS {m['rms_error_m'] * 1e6:.1f} um, max dynamic "
                f"{m['max_dynamic_error_m'] * 1e6:.1f} um, fault steps {m['fault_steps']}"
            )
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
