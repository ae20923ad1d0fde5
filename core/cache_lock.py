"""One process at a time computes a cache entry; the others wait for it and read it.

The caches (:mod:`pamgen.model.derivation_cache`, :mod:`pamgen.codegen.objcache`) write each
entry atomically, so parallel runs were always safe, but two of them that miss the same entry
at once (the test workers at their start, two ``pamgen`` commands on one cache) both computed
it.  :func:`entry_lock` holds an advisory lock (``flock``) on a lock file beside the entry
while it is computed: the second process waits, then finds the entry written.  Each entry has
its own lock file, so the build of one entry may use others (a kernel its derivations) without
waiting on itself; the builds form no cycle, so no two processes wait on each other.

Each call opens the lock file anew, so threads of one process wait for each other as processes
do.  A child forked while a lock is held closes its copy at once (``os.register_at_fork``): a
lock lasts as long as the block that took it, never as long as a child.  Where locking is not
possible (no ``fcntl``, a lock file that cannot be created, ``flock`` refused, e.g. on an NFS
mount without locks) the block runs without it, as before; so does a process that has waited
:data:`WAIT_LIMIT_S` (a holder stopped in a debugger or by Ctrl-Z).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: entries may be computed twice, as before
    fcntl = None  # type: ignore[assignment]

T = TypeVar("T")

#: a process waits at most this long for another to compute an entry, then computes it too, s
WAIT_LIMIT_S = 600.0
#: between two tries for a lock another process holds, s
POLL_S = 0.02

#: lock files this process holds (their descriptors): a forked child closes its copies
_HELD: set[int] = set()


def _close_inherited() -> None:
    for fd in list(_HELD):
        _HELD.discard(fd)
        try:
            os.close(fd)
        except OSError:
            pass


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_inherited)


def _acquire(fd: int, wait_limit_s: float) -> bool:
    """Take the exclusive lock of ``fd``; False when it cannot be had (refused, or too long)."""
    deadline = time.monotonic() + wait_limit_s
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(POLL_S)
        except OSError:  # no locks on this file system
            return False


@contextmanager
def entry_lock(entry: Path, wait_limit_s: float = WAIT_LIMIT_S) -> Iterator[None]:
    """Hold the exclusive lock of a cache entry for the block.

    Parameters
    ----------
    entry : Path
        The entry's file (its lock is ``<entry>.lock`` beside it, an empty file that stays).
    wait_limit_s : float, optional
        Longest wait for another holder, s; then the block runs without the lock.

    Yields
    ------
    None
        Inside the block no other process holds the lock (unless locking was not possible);
        check for the entry again there.
    """
    fd = _locked_fd(entry, wait_limit_s)
    if fd >= 0:
        _HELD.add(fd)
    try:
        yield
    finally:
        if fd in _HELD:  # not closed by a fork's child handler (this is the child, then)
            _HELD.discard(fd)
            os.close(fd)  # releases the lock


def _locked_fd(entry: Path, wait_limit_s: float) -> int:
    """The lock file's descriptor, locked; -1 where no lock can be had (module docstring)."""
    if fcntl is None:
        return -1
    try:  # read-only suffices for flock: users sharing a cache share its locks
        fd = os.open(f"{entry}.lock", os.O_RDONLY | os.O_CREAT, 0o666)
    except OSError:  # a read-only or full cache: compute without the lock
        return -1
    if _acquire(fd, wait_limit_s):
        return fd
    os.close(fd)
    return -1


def once(entry: Path, lookup: Callable[[], tuple[bool, T]], build: Callable[[], T]) -> T:
    """The cache entry from ``lookup``, or ``build()`` under its lock when it is missing.

    Parameters
    ----------
    entry : Path
        The entry's file (see :func:`entry_lock`).
    lookup : callable
        ``(found, value)``; asked again once the lock is held (another process may have
        written the entry meanwhile).
    build : callable
        Computes and writes the entry; its result is returned.

    Returns
    -------
    object
        The entry's value.
    """
    found, value = lookup()
    if found:
        return value
    with entry_lock(entry):
        found, value = lookup()
        return value if found else build()
