"""Loop analysis: margins and poles of the generated controller's closed loop.

Linearises the sampled closed loop (controller graphs, truth plant with the valve-spool lag,
zero-order hold, one sample of computation delay) at operating points across the stroke and
the velocities, breaks it at the valve command, and writes margins.json (gain, phase and
delay margins with their crossover frequencies per point, the worst case and where, the
closed-loop poles next to the designed ones, the dead-zone check at rest) and Bode, Nyquist
and pole PNGs into --out.  The margins are computed with NumPy and SciPy (the same computation
as the margin check of `pamgen generate`); python-control (the analyze extra) is not needed.
Exit code 0, also when a bound breaks (the summary says which); with --strict 1 when a stated
bound (gain margin >= 6 dB, phase margin >= 30 deg, a stable closed loop at every point) breaks.
docs/analysis.md.
"""

from __future__ import annotations

import argparse
import sys

from pamgen.cli.options import add_params
from pamgen.core.progress import Progress

HELP = "margins and poles of the closed loop at operating points"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen analyze``."""
    add_params(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when a stated bound breaks (the files are written all the same)",
    )


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen analyze``."""
    # the command's library loads here, in run(), not at import: `pamgen --help` imports
    # every subcommand module and must not load NumPy, CasADi or Matplotlib
    from pamgen.sim.analysis.report import ANALYZE_STEPS, analyze, summary_lines

    with Progress("analyze", ANALYZE_STEPS, args.quiet) as bar:
        report = analyze(args.params, args.out, bar.step)
    print("\n".join(summary_lines(report)))
    print(f"wrote {args.out}/margins.json, bode.png, nyquist.png, poles.png")
    if args.strict and report["bounds_broken"]:
        print(
            "error: --strict: the loop breaks a stated bound: "
            + "; ".join(report["bounds_broken"]),
            file=sys.stderr,
        )
        return 1
    return 0
