"""One process at a time computes a cache entry; the others wait for it and read it.

The caches (:mod:`pamgen.model.derivation_cache`, :mod:`pamgen.codegen.objcache`) write each
entry atomically, so parallel runs were always safe, but two of them that miss the same entry
at once (the test workers at their start, two ``pamgen`` commands on one cache) both computed
it.  :func:`entry_lock` holds an advisory lock (``flock``) on a lock file beside the entry
while it is computed: the second process waits, then finds the entry written.  Each entry has
its own lock file, so the build of one entry may use others (a kernel its derivations) without
waiting on itself; the builds form no cycle, so no two processes wait on each other.  Where
locking is not possible (no ``fcntl``, a read-only cache) the block runs without it, as before.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: entries may be computed twice, as before
    fcntl = None  # type: ignore[assignment]


@contextmanager
def entry_lock(entry: Path) -> Iterator[None]:
    """Hold the exclusive lock of a cache entry for the block.

    Parameters
    ----------
    entry : Path
        The entry's file (its lock is ``<entry>.lock`` beside it, an empty file that stays).

    Yields
    ------
    None
        Inside the block no other process holds the lock; check for the entry again there.
    """
    if fcntl is None:
        yield
        return
    try:
        fd = os.open(f"{entry}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:  # a read-only or full cache: compute without the lock
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock
