"""Copy the bundled inputs into a directory: parameter file, scenarios, example datasets.

The reference parameter file, the closed-loop scenarios and the identification datasets that
ship with pamgen are copied out, laid out as in the repository (params/, scenarios/, data/), so
that the scenarios find their parameter file and every command of the documentation runs on
the copy, e.g.:

    pamgen data --out pamgen-data
    pamgen identify pamgen-data/data/example_rig --out my_rig.toml
    pamgen simulate pamgen-data/scenarios/fig5.toml --out out/fig5

The directory is replaced as a whole (a directory pamgen data did not write is refused).
"""

from __future__ import annotations

import argparse

HELP = "copy the bundled parameter file, scenarios and example datasets into a directory"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen data``."""
    p.add_argument("--out", required=True, metavar="DIR", help="directory to write (replaced)")


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen data``."""
    from pamgen.identify.bundle import export_data  # here: --help needs none of the layers

    files = export_data(args.out)
    tops = sorted({f.split("/")[0] for f in files if "/" in f})
    print(f"wrote {len(files) + 1} files to {args.out} ({', '.join(t + '/' for t in tops)})")
    return 0
