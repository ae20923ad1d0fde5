"""Write a whole output directory as one transaction (:mod:`pamgen.codegen.outdir`).

``pamgen generate``, ``pamgen experiments`` and ``pamgen log2data`` render their files in
memory, then call :func:`write_output`: the files go into a private staging directory next to
``--out`` (the manifest first, so that after a crash the next run knows what is pamgen's), which
replaces ``--out`` in one atomic step only when it is complete; on any error nothing of
``--out`` changes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from pamgen.codegen.outdir import discard_staging, os_error, publish, staging_dir
from pamgen.core.errors import InputError

MANIFEST = "MANIFEST.json"


def output_path(out_dir: str | Path, flag: str = "--out") -> Path:
    """Absolute ``--out`` (symbolic links resolved), refusing names the OS cannot hold.

    Raises
    ------
    InputError
        If it cannot be resolved or names no directory below an existing one.
    """
    try:
        out = Path(out_dir).resolve()
    except (OSError, RuntimeError) as exc:
        raise InputError(f"{flag} {out_dir}: cannot be resolved: {exc}") from exc
    if not out.name or out == out.parent:
        raise InputError(f"{flag} {out_dir}: must name a directory below an existing one")
    return out


def write_output(
    out: Path,
    manifest_text: str,
    files: dict[str, str],
    generator: str,
    what: str,
    force: bool = False,
) -> None:
    """Stage ``files`` and ``MANIFEST.json`` next to ``out`` and switch them in atomically.

    Parameters
    ----------
    out : Path
        The output directory (absolute: :func:`output_path`).
    manifest_text : str
        ``MANIFEST.json``: names ``generator`` and lists every file with its SHA-256.
    files : dict of str to str
        Relative path to text of every other file.
    generator : str
        The manifest's generator (the outputs it may replace).
    what : str
        The command, for messages.
    force : bool
        Replace listed files even if edited since.

    Raises
    ------
    OutputError
        A foreign or protected ``out``, or an operating-system error (nothing replaced).
    """
    tmp = staging_dir(out, generator)
    try:
        try:
            (tmp / MANIFEST).write_text(manifest_text, encoding="utf-8", newline="\n")
            for name, text in files.items():
                dest = tmp / name
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_text(text, encoding="utf-8", newline="\n")
        except OSError as exc:
            raise os_error(out, exc, "write the new output next to it") from exc
        for note in publish(tmp, out, (generator,), what, force):
            print(f"note: {note}", file=sys.stderr)
    finally:
        discard_staging(tmp)
