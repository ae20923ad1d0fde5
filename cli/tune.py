"""Choose the poles of a rig so that its loop meets the margin bounds at every operating point.

The tracking, observer and velocity-estimator poles are chosen so that the gain margin is
>= 6 dB and the phase margin >= 30 deg, aiming for >= 45 deg.  The loop is the one `pamgen
analyze` linearises (the sample time, one sample of computation delay, the valve spool's lag
and the zero-order hold are in it).  The file's pole shapes are kept and scaled: the velocity
estimator as fast as the sensors' noise allows (the encoder's quantisation may drive the valve
no more than the pressure noise does, or --max-valve-noise), then per phase-margin rung (45,
42.5, ... 30 deg) the fastest tracking loop that reaches it, with the observer that gives it
the most margin.  Every candidate, and the file's own poles, is checked on the whole analysis
grid, for its noise-driven valve activity and in the generated C loop (fig5 on the model and
on the independent plant, fig6's load step on the model, against 1 mm / 10 um).  The chosen
candidate is that of the highest rung that passes every check: the most phase margin, up to
the aim, that the closed-loop requirements allow, and at it the fastest tracking loop.  A
table of the candidates explains the choice.

--out writes the parameter file with the three pole lines changed (comments and layout kept),
validated like any other and through generate's margin check, atomically; --out may name
the input itself.  Without --out nothing is written.  Exit code 0 when a design was found,
1 when none passes (the table says why), 2 for an invalid file.  python-control is not needed
(NumPy and SciPy compute the margins).  docs/analysis.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from pamgen.core.progress import Progress

HELP = "choose the poles so that the loop meets the margin bounds (table of candidates)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen tune``."""
    p.add_argument("params", metavar="PARAMS", help="rig parameter file (TOML) to tune")
    p.add_argument(
        "--out",
        metavar="FILE",
        help="write the tuned parameter file here (may be PARAMS; default: write nothing)",
    )
    p.add_argument(
        "--spool-tau",
        type=_positive,
        default=3.0e-3,
        metavar="S",
        help="valve-spool time constant of the linearised loop, s (default 0.003)",
    )
    p.add_argument(
        "--delay-samples",
        type=int,
        choices=(0, 1),
        default=1,
        help="samples of computation delay between controller and valve (default 1)",
    )
    p.add_argument(
        "--max-valve-noise",
        type=_positive,
        default=None,
        metavar="MV",
        help="largest RMS of the noise-driven valve command, mV (default: the encoder's "
        "share no larger than the pressure noise's)",
    )


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be finite and > 0, got {text!r}")
    return v


def _poles(d: Any) -> str:
    return (
        "["
        + ", ".join(f"{p:g}" for p in d.tracking)
        + "] ["
        + ", ".join(f"{p:g}" for p in d.observer)
        + f"] {d.velocity:g}"
    )


def _err(e: Any) -> str:
    if not math.isfinite(e.dynamic_m):
        return "diverged"
    return f"{e.dynamic_m * 1e3:.3f}/{e.static_m * 1e6:.1f}"


def table_lines(result: Any) -> list[str]:
    """The table of the candidates (printing only: the values are from the tune result)."""
    rows = [
        (
            "candidate",
            "poles: tracking, observer, velocity [1/s]",
            "PM",
            "GM",
            "BW",
            "noise",
            "fig5 model",
            "fig5 indep.",
            "fig6 model",
            "verdict",
        ),
        ("", "", "[deg]", "[dB]", "[rad/s]", "[mV]", "[mm/um]", "[mm/um]", "[mm/um]", ""),
    ]
    for k in result.candidates:
        verdict = "CHOSEN" if k is result.chosen else ("passes" if not k.failures else "fails")
        rows.append(
            (
                k.label,
                _poles(k.design),
                f"{k.margin('phase_margin_deg'):.1f}",
                f"{k.margin('gain_margin_dB'):.1f}",
                f"{k.bandwidth_rad_per_s:.1f}",
                f"{k.noise.total_V * 1e3:.0f}",
                _err(k.fig5_model),
                _err(k.fig5_independent),
                _err(k.fig6_model),
                verdict,
            )
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    for k in result.candidates:
        if k.failures:
            lines.append(f"{k.label} fails: " + "; ".join(k.failures))
    return lines


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen tune``."""
    # here, not at the top: the search loads NumPy, SciPy and CasADi, which --help does not need
    from pamgen.model.loop_linear import LoopSettings
    from pamgen.sim.tune import TUNE_STEPS, TuneError, tune, write_tuned

    settings = LoopSettings(spool_tau_s=args.spool_tau, delay_samples=args.delay_samples)
    budget = None if args.max_valve_noise is None else args.max_valve_noise * 1e-3
    try:
        with Progress("tune", TUNE_STEPS, args.quiet) as bar:
            result = tune(args.params, settings, budget, bar.step)
    except TuneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print("\n".join(table_lines(result)))
    c = result.chosen
    print(
        f"chosen: {c.label}: phase margin {c.margin('phase_margin_deg'):.1f} deg, gain margin "
        f"{c.margin('gain_margin_dB'):.1f} dB at every operating point, tracking bandwidth "
        f"{c.bandwidth_rad_per_s:.1f} rad/s"
        + ("" if result.aim_reached else " (the 45 deg aim is not reached: see the table)")
    )
    if args.out is None:
        print("not written (no --out)")
        return 0
    before = Path(args.params).read_bytes()
    kept = write_tuned(args.params, args.out, result)
    if kept and Path(args.out).read_bytes() == before:
        how = "the input's poles: nothing changed"
    else:
        how = "the pole lines changed" if kept else "written anew (a pole key spans lines)"
    print(f"wrote {args.out} ({how})")
    return 0
