"""The bundled inputs, copied out for a user: ``pamgen data --out DIR``.

An installed pamgen carries its example datasets, closed-loop scenarios and the reference
parameter file as package data, out of a user's reach but through pamgen.  This copies them
into one directory laid out as in the repository (``params/``, ``scenarios/``, ``data/``), so
the scenarios' relative ``params`` paths and the datasets' ``true_params.toml`` work from the
copy.  The directory is written as a transaction (:mod:`pamgen.codegen.outdir`): complete or
not at all, and a directory not written by ``pamgen data`` is never replaced.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from pamgen.codegen.outdir import (
    OutputError,
    check_replaceable,
    discard_staging,
    os_error,
    publish,
    staging_dir,
    write_manifest,
)
from pamgen.core.resources import DATA_FOLDERS, folder

#: the ``generator`` of the copy's MANIFEST.json
GENERATOR = "pamgen data"


def bundled_files() -> dict[str, Path]:
    """Every bundled input file: its repository-layout path -> where it is installed."""
    out = {}
    for name in DATA_FOLDERS:
        base = folder(name)
        for f in sorted(base.rglob("*")):
            rel = f.relative_to(base)
            if f.is_file() and f.suffix not in (".py", ".pyc") and "__pycache__" not in rel.parts:
                out[f"{name}/{rel.as_posix()}"] = f
    return out


def export_data(out: str | Path) -> list[str]:
    """Copy the bundled inputs into ``out`` (created, or replaced if ``pamgen data`` wrote it).

    Parameters
    ----------
    out : str or Path
        The directory.

    Returns
    -------
    list of str
        The files written, relative to ``out``.

    Raises
    ------
    OutputError
        If ``out`` holds files ``pamgen data`` did not write, or cannot be written (exit 2).
    """
    dest = Path(out).resolve()
    check_replaceable(dest, (GENERATOR,), GENERATOR)
    stage = staging_dir(dest, GENERATOR)
    try:
        try:
            for rel, src in bundled_files().items():
                (stage / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, stage / rel)
        except OSError as exc:
            raise os_error(dest, exc, "write the copy next to it") from exc
        files = write_manifest(stage, GENERATOR)
        publish(stage, dest, (GENERATOR,), GENERATOR)
    finally:
        discard_staging(stage)
    return sorted(files)


__all__ = ["GENERATOR", "OutputError", "bundled_files", "export_data"]
