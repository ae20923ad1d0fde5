"""The ``pamgen`` command line.

Exit codes: 0 success, 2 invalid input (parameter file, arguments), 1 any other failure.
Each subcommand lives in its own module and registers itself through :data:`SUBCOMMANDS`.
Registering imports only those modules, which keep CasADi, SymPy, SciPy, NumPy and
Matplotlib out of their top level: ``pamgen --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

try:  # POSIX only
    import resource
except ImportError:  # pragma: no cover - Windows
    resource = None  # type: ignore[assignment]


from pamgen.cli.options import add_quiet
from pamgen.core.errors import InputError
from pamgen.core.extras import MissingExtraError
from pamgen.core.resources import use_cache_dir

#: subcommand name -> module that provides ``HELP``, ``add_arguments(parser)``, ``run(args)``
#: and optionally ``EPILOG``
SUBCOMMANDS: dict[str, str] = {
    "gains": "pamgen.cli.gains",
    "generate": "pamgen.cli.generate",
    "simulate": "pamgen.cli.simulate",
    "identify": "pamgen.cli.identify",
    "reidentify": "pamgen.cli.reidentify",
    "robustness": "pamgen.cli.robustness",
    "verify": "pamgen.cli.verify",
    "vectors": "pamgen.cli.vectors",
    "fmu": "pamgen.cli.fmu",
    "firmware": "pamgen.cli.firmware",
    "analyze": "pamgen.cli.analyze",
    "tune": "pamgen.cli.tune",
    "data": "pamgen.cli.data",
}

EXIT_OK, EXIT_FAILURE, EXIT_INVALID = 0, 1, 2


def version_text() -> str:
    """``pamgen X.Y.Z (generated C API M.N)``."""
    from importlib import metadata  # here: 40 ms that only --version needs

    from pamgen.codegen.api_version import api_version_string

    return f"pamgen {metadata.version('pamgen')} (generated C API {api_version_string()})"


class _VersionAction(argparse.Action):
    """``--version``: the versions are looked up only when asked for (keeps ``--help`` fast)."""

    def __init__(self, option_strings: Sequence[str], dest: str = argparse.SUPPRESS) -> None:
        super().__init__(
            option_strings,
            dest,
            nargs=0,
            default=argparse.SUPPRESS,
            help="print the versions of pamgen and of the generated C API and exit",
        )

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        print(version_text())
        parser.exit()


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Create the argument parser with every subcommand.

    Parameters
    ----------
    only : str, optional
        Register just this subcommand (its module alone is imported): what :func:`main` does
        when the first argument names one, so a command does not pay for the others' imports.

    Returns
    -------
    argparse.ArgumentParser
        The ``pamgen`` parser.
    """
    parser = argparse.ArgumentParser(
        prog="pamgen",
        description="Pneumatic-muscle controller toolchain: derive gains from a rig parameter "
        "file, generate verified C, simulate the closed loop, identify a rig from measurements.",
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, modname in SUBCOMMANDS.items():
        if only is not None and name != only:
            continue
        mod = importlib.import_module(modname)
        p = sub.add_parser(
            name,
            help=mod.HELP,
            description=mod.__doc__,
            epilog=getattr(mod, "EPILOG", None),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod.add_arguments(p)
        add_quiet(p)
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
        Process exit code (also for ``--help``, ``--version`` and usage errors, which argparse
        reports by raising ``SystemExit``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    # before NumPy is imported: one OpenBLAS thread.  No command has BLAS-sized work, the
    # threads' start-up and spinning cost CPU that reidentify's and simulate's other
    # processes need (reidentify: 1 s of its 9.5 s), and a sum split over threads rounds by
    # the machine's core count (the last digit of an identified standard error)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    # the first argument naming a subcommand selects it (options of the top level come first)
    parser = build_parser(argv[0] if argv and argv[0] in SUBCOMMANDS else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_INVALID
    too_small = _address_space_too_small()
    if too_small:  # before the libraries load: below ~230 MiB SciPy's BLAS never finishes
        print(f"error: {too_small}", file=sys.stderr)
        return EXIT_FAILURE
    # after parsing, not at the top: the error classes' modules load NumPy, which --help and
    # a usage error do not need
    from pamgen.model.param_io import ParameterError, ParameterWarning
    from pamgen.sim.scenario import ScenarioError

    with warnings.catch_warnings():
        warnings.simplefilter("default", ParameterWarning)
        warnings.showwarning = lambda msg, *a, **k: print(f"warning: {msg}", file=sys.stderr)
        try:
            with use_cache_dir(getattr(args, "build_dir", None)):
                return int(args._module.run(args))
        except (ParameterError, InputError, ScenarioError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_INVALID
        except MissingExtraError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_FAILURE
        except OSError as exc:
            # a path the user gave cannot be read or written (a file where a directory must
            # be, no permission, a full disk): their input, named, never a traceback
            print(f"error: {_os_error_text(exc)}", file=sys.stderr)
            return EXIT_INVALID
        except ImportError as exc:
            # a library that does not load: under a memory limit its shared object cannot be
            # mapped ("failed to map segment"), else the installation is broken
            print(
                f"error: cannot load {exc.name or 'a library'}: {exc} (out of memory, or a "
                "broken installation: reinstall pamgen)",
                file=sys.stderr,
            )
            return EXIT_FAILURE
        except MemoryError as exc:
            # the process's memory or address-space limit (ulimit -v): no traceback
            why = f" ({exc})" if str(exc) else ""
            print(f"error: out of memory{why}: the command needs more memory", file=sys.stderr)
            return EXIT_FAILURE


#: smallest address space (``ulimit -v``) a command is started with, MiB: loading NumPy, SciPy,
#: CasADi and Matplotlib takes 340-400 MiB (a MemoryError below), and below about 230 MiB the
#: loading of SciPy's BLAS does not return at all (measured on Linux x86_64, Python 3.11)
MIN_ADDRESS_SPACE_MIB = 384


def _address_space_too_small() -> str:
    """The refusal's text when the process's address-space limit is below the minimum, or ''."""
    if resource is None:  # not on this platform (Windows)
        return ""
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY or soft >= MIN_ADDRESS_SPACE_MIB << 20:
        return ""
    return (
        f"the address-space limit (ulimit -v) is {soft >> 20} MiB, below the "
        f"{MIN_ADDRESS_SPACE_MIB} MiB pamgen's libraries need to load; raise it"
    )


def _os_error_text(exc: OSError) -> str:
    """``strerror: filename`` of an OSError (its text when it names no file)."""
    what = exc.strerror or str(exc)
    names = [n for n in (exc.filename, exc.filename2) if n is not None]
    return f"{what}: {' -> '.join(str(n) for n in names)}" if names else what


if __name__ == "__main__":
    sys.exit(main())
