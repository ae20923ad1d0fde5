"""Reading a user's input file with a size limit, without blocking on what is not a file.

One reader for every input file pamgen parses (parameter files, scenarios, measurement files):
the file is opened non-blocking (a FIFO without a writer does not hang the open) and checked
with ``fstat`` before a byte is read, so a FIFO, a device (``/dev/zero``), a socket or a
directory is refused at once, and so is a file larger than the limit (also one that grows while
it is read): a 16 GiB sparse file is refused from its size, never read.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


class UnreadableFileError(OSError):
    """A file that is not read: ``reason`` says why (``is a FIFO ...``, ``is N bytes, ...``)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class MissingFileError(UnreadableFileError):
    """The file does not exist."""


def read_bounded(path: str | Path, limit: int, kind: str) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int
        Largest size accepted, bytes.
    kind : str
        What the file is, for the message (``"a parameter file"``, ``"a measurement file"``).

    Returns
    -------
    bytes
        Its contents.

    Raises
    ------
    UnreadableFileError
        Unreadable, not a regular file, or larger than ``limit``; ``reason`` is the rule in
        words (``cannot be read: ...``, ``is N bytes, larger than ...``).
    MissingFileError
        The file does not exist (an :class:`UnreadableFileError` too).
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError as exc:
        raise MissingFileError(path, f"cannot be read: {exc.strerror or exc}") from exc
    except OSError as exc:
        raise UnreadableFileError(path, f"cannot be read: {exc.strerror or exc}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise UnreadableFileError(
                path, f"cannot be read: is {file_kind(st.st_mode)}, not a regular file"
            )
        if st.st_size > limit:
            raise UnreadableFileError(
                path, f"is {st.st_size} bytes, larger than the {limit} bytes {kind} may be"
            )
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise UnreadableFileError(path, f"grew beyond {limit} bytes while it was read")
        return b"".join(chunks)
    except UnreadableFileError:
        raise
    except OSError as exc:
        raise UnreadableFileError(path, f"cannot be read: {exc.strerror or exc}") from exc
    finally:
        os.close(fd)


def file_kind(mode: int) -> str:
    """``a directory``, ``a FIFO (named pipe)``, ... for a ``st_mode``."""
    kinds = (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")
