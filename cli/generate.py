"""Generate the fixed-rate controller C sources for a rig parameter file.

Writes the C sources, the build files (CMake, Make), an example loop and MANIFEST.json into the
output directory (the files are listed below).  The directory is replaced as one transaction
(:mod:`pamgen.codegen.outdir`): on any error (an invalid parameter file included) nothing in it
changes, a file pamgen did not write is never deleted, and the switch to the new output is one
atomic rename.

Before anything is written the linearised loop's margins are checked against the stated bounds
(gain margin >= 6 dB, phase margin >= 30 deg, a stable closed loop, at every operating point of
`pamgen analyze`'s grid; NumPy/SciPy, no python-control needed): a design that breaks one is
refused with exit code 2, naming the bound and where it breaks; `pamgen tune` chooses poles
that meet them, and --warn-margins generates anyway with a warning.
"""

from __future__ import annotations

import argparse

from pamgen.cli.options import add_params, c_prefix
from pamgen.codegen.outputs import help_listing
from pamgen.core.progress import Progress

HELP = "generate the controller C code, build files and an example for a parameter file"
EPILOG = "files written into --out (prefix pam):\n" + help_listing("pam")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen generate``."""
    add_params(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (replaced)")
    p.add_argument(
        "--prefix",
        default="pam",
        type=c_prefix,
        help="prefix of every C symbol and file, a lower-case C identifier (default: pam)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace generated files of --out even if they were edited since (or its "
        "MANIFEST.json was merged by git); files it did not write are still never deleted",
    )
    p.add_argument(
        "--warn-margins",
        action="store_true",
        help="generate a design whose loop breaks the margin bounds, with a warning (default: "
        "refuse it, exit 2)",
    )


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen generate``."""
    # here, not at the top: generation loads CasADi and SymPy, which --help does not need
    from pamgen.codegen.generate import GENERATE_STEPS, generate

    with Progress("generate", GENERATE_STEPS, args.quiet) as bar:
        digests = generate(
            args.params,
            args.out,
            args.prefix,
            bar.step,
            args.force,
            margins="warn" if args.warn_margins else "error",
        )
    print(f"wrote {len(digests) + 1} files to {args.out}")
    return 0
