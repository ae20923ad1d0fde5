"""A content-addressed cache of compiled C objects (``pamgen.resources.cache_dir("obj")``).

The simulation harness, the SIL bindings and the tests compile the same generated sources
again and again (the planner alone is ~6,000 lines); an object is reused when everything that
can change it is the same: the compiler and its version, the flags, the source and every header
of the include directories and of the source's own directory.  Writes are atomic (a unique
temporary file and ``os.replace``), so parallel runs and threads share the cache safely.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from collections.abc import Sequence
from functools import cache
from pathlib import Path

from pamgen.resources import cache_dir


class CompileError(RuntimeError):
    """The C compiler failed; the message holds its command line and output."""


@cache
def _compiler_id(cc: str) -> bytes:
    res = subprocess.run([cc, "--version"], capture_output=True, check=False)
    return cc.encode() + b"\0" + res.stdout


def _key(cc: str, flags: Sequence[str], source: Path, include: Sequence[Path]) -> str:
    h = hashlib.sha256(_compiler_id(cc))
    h.update("\0".join(flags).encode() + b"\0")
    h.update(source.read_bytes())
    for d in sorted({Path(p).resolve() for p in (*include, source.parent)}):
        for hdr in sorted(d.glob("*.h")):
            h.update(hdr.name.encode() + b"\0" + hdr.read_bytes())
    return h.hexdigest()[:32]


def cached_object(
    cc: str, flags: Sequence[str], source: Path, include: Sequence[Path] = ()
) -> Path:
    """The object file of ``source`` compiled with ``flags`` (compiled once, then reused).

    Parameters
    ----------
    cc : str
        Compiler.
    flags : sequence of str
        Compile flags (without ``-c``, ``-o`` and the include directories).
    source : Path
        ``.c`` file.
    include : sequence of Path
        Include directories.

    Returns
    -------
    Path
        The object in the cache.

    Raises
    ------
    CompileError
        With the compiler's command line and diagnostics.
    """
    obj = cache_dir("obj") / f"{source.stem}-{_key(cc, flags, source, include)}.o"
    if obj.is_file():
        return obj
    fd, name = tempfile.mkstemp(prefix=f".{obj.stem}.", suffix=".o", dir=obj.parent)
    os.close(fd)  # unique per process and thread: concurrent builds of one source never collide
    tmp = Path(name)
    cmd = [cc, *flags, *(f"-I{d}" for d in include), "-c", str(source), "-o", str(tmp)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise CompileError(f"{' '.join(cmd)}\n{res.stdout}{res.stderr}")
    os.replace(tmp, obj)
    return obj
