"""Issue 27's parameter files that cannot work: what the loader says, and what they would do.

Each case is the reference rig with one physical mistake.  For each, the loader's verdict
(``load_params``: refused with the rules it names, or accepted with its warnings) and, when the
file is accepted, the closed loop it gives: the controller *generated from the bad file* drives
the *reference rig* (the model-consistent truth plant, fig5's move 300 -> 50 mm, noise seed 1,
the generated C in the loop).  The printed error is the largest |z - z_ref| of the run and the
number of samples with a fault bit set.

Usage::

    .venv/bin/python -m benchmarks.bad_params_table                     # this branch
    .venv/bin/python -m benchmarks.bad_params_table --pythonpath DIR    # another pamgen (before)

``DIR`` holds a ``pamgen`` package of the other version (its ``pamgen/X`` linking to that
checkout's ``X/``); the cases then run in a child process with ``PYTHONPATH=DIR``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: the cases: id, what is wrong, the mutation of the parsed reference file
CASES: list[tuple[str, str, Callable[[dict[str, Any]], None]]] = [
    (
        "valve_gain_1000x",
        "valve area gain 1000x too small",
        lambda d: d["valve"].update(area_gain_m2_per_V=d["valve"]["area_gain_m2_per_V"] / 1000),
    ),
    (
        "viscous_2e4",
        "viscous friction 2e4 N s/m",
        lambda d: d["load"].update(viscous_friction_Ns_per_m=2.0e4),
    ),
    ("mass_tonnes", "mass in tonnes (0.09)", lambda d: d["load"].update(mass_kg=0.09)),
    (
        "coulomb_above_weight",
        "Coulomb friction above the weight (1000 N > 883 N)",
        lambda d: d["load"].update(coulomb_friction_N=1000.0),
    ),
    (
        "pmin_above_hold_mid",
        "pressure_min above the hold pressure at mid-range (4 bar)",
        lambda d: d["controller"].update(pressure_min_Pa=4.0e5),
    ),
    (
        "window_nowhere",
        "a pressure window that holds the load nowhere (7.50-7.51 bar)",
        lambda d: d["controller"].update(pressure_min_Pa=7.5e5),
    ),
    (
        "poles_100s",
        "tracking poles with 100 s time constants",
        lambda d: d["controller"].update(tracking_poles_per_s=[-0.01, -0.0101, -0.0102]),
    ),
    (
        "eta_5e-8",
        "heat_capacity_ratio - 1 = 5e-8",
        lambda d: d["gas"].update(heat_capacity_ratio=1.0 + 5.0e-8, polytropic_exponent=1.0),
    ),
]


def _reference() -> dict[str, Any]:
    from pamgen.core.resources import reference_params_file

    return tomllib.loads(Path(reference_params_file()).read_text(encoding="utf-8"))


def _toml(data: dict[str, Any]) -> str:
    def val(v: Any) -> str:
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v) if isinstance(v, float) else str(v)

    out = []
    for sec, body in data.items():
        out += [f"[{sec}]", *(f"{k} = {val(v)}" for k, v in body.items()), ""]
    return "\n".join(out)


def _closed_loop(bad: Any) -> dict[str, float]:
    from pamgen.sim.report import metrics
    from pamgen.sim.runs import ScenarioRunner
    from pamgen.sim.scenario import Scenario, load_scenario

    class _BadController(Scenario):
        def controller_params(self) -> Any:  # the bad file's controller, the reference rig
            return bad

    sc = load_scenario("fig5")
    bc = _BadController(**{f.name: getattr(sc, f.name) for f in dataclasses.fields(sc)})
    res = ScenarioRunner(bc).run()
    m = metrics(res, sc.truth_params().controller.sample_period_s, sc.duration_s)
    return {"max_error_mm": 1e3 * m["max_error_m"], "fault_steps": m["fault_steps"]}


def _float_gains(bad: Any) -> str:
    """How many gains the C float build computes non-finite from the bad parameters.

    ``pam_kernel_gains`` of the checked-in ``generated/`` compiled with ``-DPAM_USE_FLOAT``
    (the gains are computed at run time from the parameters it is given).
    """
    import ctypes

    import numpy as np

    from pamgen.codegen.cbuild import compile_c
    from pamgen.core.resources import cache_dir
    from pamgen.model.parameters import flatten

    gen = Path(__file__).resolve().parents[1] / "generated"
    lib = ctypes.CDLL(
        str(compile_c(sorted(gen.glob("*.c")), cache_dir("bench") / "float_gains.so", "float",
                      include=[gen]))
    )  # fmt: skip
    p = np.asarray(flatten(bad), np.float32)
    g = np.zeros(128, np.float32)
    ok = np.zeros(1, np.float32)
    lib.pam_kernel_gains(*(a.ctypes.data_as(ctypes.c_void_p) for a in (p, g, ok)))
    n = 25
    return f"{int(np.sum(~np.isfinite(g[:n])))} of {n} gains non-finite in the C float build"


def run_case(case_id: str) -> dict[str, Any]:
    """One case in this process: the loader's verdict and, if accepted, the closed loop."""
    from pamgen.model.param_io import ParameterError, parse_params

    _, what, mutate = next(c for c in CASES if c[0] == case_id)
    data = copy.deepcopy(_reference())
    mutate(data)
    text = _toml(data)
    row: dict[str, Any] = {"id": case_id, "what": what}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            bad = parse_params(text.encode(), "bad.toml")
        except ParameterError as exc:
            row["verdict"] = "refused"
            row["rules"] = [str(v) for v in exc.violations]
            return row
    row["verdict"] = "accepted"
    row["warnings"] = [str(w.message) for w in caught]
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("PAMGEN_CACHE_DIR", str(Path(tmp) / "cache"))
        try:
            row.update(_closed_loop(bad))
        except Exception as exc:  # noqa: BLE001 - a generation refusal is a result too
            row["closed_loop"] = f"{type(exc).__name__}: {str(exc)[:300]}"
    try:
        row["float_gains"] = _float_gains(bad)
    except Exception as exc:  # noqa: BLE001
        row["float_gains"] = f"{type(exc).__name__}: {exc}"
    return row


#: tracking poles of the --poles study (the observer stays at the reference's -80, -100 1/s)
POLE_SETS: tuple[tuple[float, float, float], ...] = (
    (-1.0, -1.1, -1.2),
    (-3.0, -3.5, -4.0),
    (-8.0, -9.0, -10.0),
    (-20.0, -25.0, -30.0),
)


def poles_study() -> None:
    """fig5's error against the loader's estimate for tracking-pole sets (the reference rig)."""
    from pamgen.core.resources import reference_params_file
    from pamgen.model.param_io import load_params
    from pamgen.model.param_rules.design import state_feedback
    from pamgen.model.param_rules.sampling import expected_error

    ref = load_params(reference_params_file())
    ld, c = ref.load, ref.controller
    for poles in POLE_SETS:
        p = ref.replace(controller__tracking_poles_per_s=poles)
        k1 = float(
            state_feedback(
                ld.mass_kg, ld.viscous_friction_Ns_per_m, c.force_loop_gain_per_s, poles
            )[0]
        )
        sim = _closed_loop(p)["max_error_mm"] * 1e-3
        rate = sim * abs(1.0 + k1) * min(abs(x) for x in poles)
        est = expected_error(p)
        print(
            f"poles {poles}: fig5 max |e| {1e3 * sim:.3g} mm, estimate {1e3 * est:.3g} mm; "
            f"residual rate |e| |1 + K1| |P| = {1e3 * rate:.3g} mm/s",
            flush=True,
        )


def main() -> int:
    """Print one line per case (and JSON with --json)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pythonpath", help="a directory with another pamgen (the 'before')")
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--json", metavar="FILE", help="write the rows as JSON")
    ap.add_argument("--poles", action="store_true", help="the expected-error study instead")
    args = ap.parse_args()
    if args.poles:
        poles_study()
        return 0
    if args.case:
        print(json.dumps(run_case(args.case)), flush=True)
        return 0
    rows = []
    for cid, _, _ in CASES:
        env = dict(os.environ)
        if args.pythonpath:
            env["PYTHONPATH"] = args.pythonpath
        # the script by its path, from a neutral directory: the repository's own pamgen/ would
        # come first on sys.path from its root and hide the --pythonpath one
        with tempfile.TemporaryDirectory() as cwd:
            res = subprocess.run(
                [sys.executable, str(Path(__file__).resolve()), "--case", cid],
                capture_output=True,
                text=True,
                env=env,
                cwd=cwd,
                check=False,
            )
        lines = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
        row = json.loads(lines[-1]) if lines else {"id": cid, "verdict": res.stderr[-300:]}
        rows.append(row)
        if row.get("verdict") == "refused":
            detail = " | ".join(row["rules"])
        else:
            detail = (
                f"max |e| {row.get('max_error_mm', float('nan')):.1f} mm, "
                f"{row.get('fault_steps', '?')} fault samples; {row.get('float_gains', '')}; "
                f"{row.get('closed_loop', '')} warnings: {' | '.join(row.get('warnings', []))}"
            )
        print(f"{cid:22s} {row.get('verdict')}: {detail}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
