"""The ``pamgen`` command line.

Exit codes: 0 success, 2 invalid input (parameter file, arguments), 1 any other failure.
Each subcommand lives in its own module and registers itself through :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from pamgen.errors import InputError
from pamgen.model.param_io import ParameterError, ParameterWarning
from pamgen.scenario import ScenarioError

#: subcommand name -> module that provides ``add_arguments(parser)`` and ``run(args) -> int``
SUBCOMMANDS: dict[str, str] = {
    "gains": "pamgen.cmd_gains",
    "generate": "pamgen.cmd_generate",
    "simulate": "pamgen.cmd_simulate",
    "identify": "pamgen.cmd_identify",
    "robustness": "pamgen.cmd_robustness",
}

EXIT_OK, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    """Create the argument parser with every subcommand.

    Returns
    -------
    argparse.ArgumentParser
        The ``pamgen`` parser.
    """
    parser = argparse.ArgumentParser(
        prog="pamgen",
        description="Pneumatic-muscle controller toolchain: derive gains from a rig parameter "
        "file, generate verified C, simulate the closed loop.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, modname in SUBCOMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=mod.HELP, description=mod.__doc__)
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``pamgen``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns
    -------
    int
        Process exit code.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.simplefilter("default", ParameterWarning)
    warnings.showwarning = lambda msg, *a, **k: print(f"warning: {msg}", file=sys.stderr)
    try:
        return int(args._module.run(args))
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except (InputError, ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID


if __name__ == "__main__":
    sys.exit(main())
