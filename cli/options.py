"""Options shared by several ``pamgen`` subcommands (argparse registration only: light)."""

from __future__ import annotations

import argparse

from pamgen.core.resources import reference_params_file


def add_quiet(p: argparse.ArgumentParser) -> None:
    """``-q/--quiet``: no progress bar (it is shown only on a terminal anyway)."""
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no progress bar (shown on a terminal only, on stderr)",
    )


def add_build_dir(p: argparse.ArgumentParser) -> None:
    """``--build-dir``: where compiled libraries and generated sources are cached."""
    p.add_argument(
        "--build-dir",
        metavar="DIR",
        default=None,
        help="cache for compiled libraries and generated sources (default: $PAMGEN_CACHE_DIR, "
        "else $XDG_CACHE_HOME/pamgen or ~/.cache/pamgen; never the install directory)",
    )


def add_params(
    p: argparse.ArgumentParser,
    flag: str = "--params",
    what: str = "rig parameter file (TOML; ",
    metavar: str = "FILE",
) -> None:
    """A parameter-file option (``--params`` by default) defaulting to the bundled reference rig.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The subcommand's parser.
    flag : str
        The option's name (``--base`` for identify and reidentify).
    what : str
        Start of the help text; ``default: the bundled params/reference_rig.toml)`` follows.
    metavar : str
        Placeholder in the usage line.
    """
    p.add_argument(
        flag,
        default=str(reference_params_file()),
        metavar=metavar,
        help=f"{what}default: the bundled params/reference_rig.toml)",
    )


def add_generated(p: argparse.ArgumentParser) -> None:
    """``--generated DIR`` (required) and ``--params`` defaulting to what its manifest names."""
    p.add_argument(
        "--generated", required=True, metavar="DIR", help="directory written by pamgen generate"
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="its parameter file (default: the file its MANIFEST.json names)",
    )


def c_prefix(text: str) -> str:
    """Validate ``--prefix``: a lower-case C identifier (the generated C's prefix)."""
    if not (text.isidentifier() and text.isascii() and text == text.lower()):
        raise argparse.ArgumentTypeError(
            f"must be a lower-case C identifier (letters, digits, _; not starting with a digit), "
            f"got {text!r}"
        )
    return text
