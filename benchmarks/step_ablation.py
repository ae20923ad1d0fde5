"""What each feature of the step costs on the Cortex-M4F: the step measured with it left out.

``python -m benchmarks.step_ablation [--only NAME ...] [--json FILE]`` generates the controller
once as it is and once per *ablation* (one feature replaced by what it costs nothing to compute,
the rest unchanged), builds each under ``make target-report`` in a directory of its own and
prints, per variant, fig5's median and maximum instructions per step, the worst over every
forced path and the step's static stack (``pamgen.firmware_c.tools.target_report``), and the
floor of its every-sample operations (:mod:`benchmarks.step_floor`, with and without the
grouping of reads and stores):

=====================  ====================================================================
ablation               replaced by
=====================  ====================================================================
``governor``           the reference governor passes the caller's reference and its state
                       through (``model.governor.governor_step``)
``state_check``        the law's state counts as plausible (``model.supervision.
                       state_plausible``: 1)
``pressure_check``     the pressure reading is used when it is valid; no prediction, no
                       residual, no CUSUM (``pressure_check``, ``spool_prediction``)
``encoder_check``      the encoder reading is never frozen and every finite, possible one
                       passes the innovation gate (``encoder_frozen``: 0, ``encoder_gate``:
                       1e30, what ``finite`` passes)
``supervision``        the three above together
``law_only``           all of them: what the law costs with none of the supervision and no
                       governor
=====================  ====================================================================

An ablated variant is no controller to run: it only prices a feature (its instructions are
what the full step would save without it; the parts interact little, so the savings about
add up: the benchmark prints their sum beside the full step's count).  Each variant is
generated in a fresh interpreter with the derivation cache off, so a replaced function is
never served from a cache of the full step.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks import step_floor

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params" / "reference_rig.toml"


def _passthrough(
    prm: Any, plaus: Any, gs_in: Any, y: Any, r: Any, flow: Any = None
) -> dict[str, Any]:
    import casadi as ca

    # every sample idle: pam_ctrl_step passes the sample and keeps the state
    return {
        "ref": r,
        "state": gs_in,
        "limited": ca.SX(0.0),
        "lost": ca.SX(0.0),
        "rest": ca.SX(1.0),
        "idle": ca.SX(1.0),
        "at_rest_ref": r,
        "at_rest_state": gs_in,
    }


def _plausible(*_: Any) -> Any:
    import casadi as ca

    return ca.SX(1.0)


def _valid_only(prm: Any, th: Any, p: Any, st: Any, latched: Any, age_max: float) -> Any:
    import casadi as ca

    from pamgen.model.supervision import PressureCheck, pressure_reading_valid

    ok = pressure_reading_valid(prm, p)
    zero = ca.SX(0.0)
    return PressureCheck(ok, ok, ok, zero, zero, zero, zero)


def _no_prediction(prm: Any, th: Any, x: Any) -> tuple[Any, Any]:
    return x["p_pred_Pa"], x["u_spool_V"]


def _never_frozen(*_: Any) -> Any:
    import casadi as ca

    return ca.SX(0.0)


def _open_gate(*_: Any) -> Any:
    import casadi as ca

    from pamgen.model.logic import FINITE_LIMIT

    return ca.SX(FINITE_LIMIT)  # what model.logic.finite passes


#: what each single ablation replaces: (module, function, its replacement)
PATCHES: dict[str, tuple[tuple[str, str, Callable[..., Any]], ...]] = {
    "governor": (("pamgen.model.governor", "governor_step", _passthrough),),
    "state_check": (("pamgen.model.controller_step", "state_plausible", _plausible),),
    "pressure_check": (
        ("pamgen.model.controller_step", "pressure_check", _valid_only),
        ("pamgen.model.controller_step", "spool_prediction", _no_prediction),
    ),
    "encoder_check": (
        ("pamgen.model.position_estimate", "encoder_frozen", _never_frozen),
        ("pamgen.model.position_estimate", "encoder_gate", _open_gate),
    ),
}
#: the single ablations whose savings the report adds up
SINGLE = tuple(PATCHES)
#: every variant: its single ablations
ABLATIONS: dict[str, tuple[str, ...]] = {
    "full": (),
    **{n: (n,) for n in SINGLE},
    "supervision": ("state_check", "pressure_check", "encoder_check"),
    "law_only": SINGLE,
}


def apply(name: str) -> None:
    """Replace what variant ``name`` leaves out, in this process (before anything is built).

    Raises
    ------
    AttributeError
        A replaced function no longer exists where the ablation expects it (an ablation
        that replaced nothing would price nothing).
    """
    import importlib

    for single in ABLATIONS[name]:
        for module, attr, repl in PATCHES[single]:
            mod = importlib.import_module(module)
            getattr(mod, attr)  # it must exist
            setattr(mod, attr, repl)


def _emit(name: str, out: Path) -> int:
    """Apply ``name``'s patches in this process, then ``pamgen generate`` into ``out``."""
    apply(name)
    from pamgen.cli.main import main

    return main(["generate", "--params", str(PARAMS), "--out", str(out), "--force"])


def measure(name: str, work: Path) -> dict[str, Any]:
    """Generate and measure one variant in ``work``; its figures."""
    gen, build = work / "generated", work / "build"
    env = {**os.environ, "PAMGEN_NO_DERIVATION_CACHE": "1"}
    emit = [sys.executable, "-m", "benchmarks.step_ablation", "--emit", name, str(gen)]
    subprocess.run(emit, cwd=ROOT, env=env, check=True, capture_output=True)
    report = build / "report.json"
    make = [
        "make", "-s", "target-report", f"GEN={gen}", f"FW_BUILD={build}",
        f"REPORT_ARGS=--json {report} --no-trace --plan-cases 10",  # the planner is not priced
    ]  # fmt: skip
    subprocess.run(make, cwd=ROOT, check=True, capture_output=True)
    r = json.loads(report.read_text())
    ins = r["instructions"]
    fl = step_floor.report(gen)
    return {
        "floor": fl["floor_step"],
        "floor_memory_ideal": fl["memory_ideal"]["step"],
        "median": ins["median"],
        "max": ins["max"],
        "every_path_max": r["paths"]["worst"]["instructions"],
        "worst_path": r["paths"]["worst"]["path"],
        "stack_B": r["stack"]["pam_ctrl_step"]["total"],
    }


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=list(ABLATIONS), default=list(ABLATIONS))
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to FILE")
    ap.add_argument("--emit", nargs=2, metavar=("NAME", "DIR"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.emit:
        return _emit(a.emit[0], Path(a.emit[1]))
    names = ["full", *(n for n in a.only if n != "full")]
    res: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="pam-ablation-") as tmp:
        for n in names:
            res[n] = measure(n, Path(tmp) / n)
    full = res["full"]
    for f in res.values():
        f["saves"] = full["median"] - f["median"]
    print("| variant | fig5 median | saves | fig5 max | worst path | stack | floor (ideal) |")
    print("|---|---|---|---|---|---|---|")
    for n, f in res.items():
        saves = "" if n == "full" else f"{f['saves']:.0f}"
        print(
            f"| {n} | {f['median']:.0f} | {saves} | {f['max']:.0f} | "
            f"{f['every_path_max']:.0f} ({f['worst_path']}) | {f['stack_B']} B | "
            f"{f['floor']} ({f['floor_memory_ideal']}) |"
        )
    if all(n in res for n in SINGLE):
        total = sum(full["median"] - res[n]["median"] for n in SINGLE)
        print(
            f"\nsum of the single savings: {total:.0f} of the full step's {full['median']:.0f}"
            f" (what is left: {full['median'] - total:.0f})"
        )
    if a.json:
        a.json.write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
