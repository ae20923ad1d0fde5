"""Run one function in a forked child process while the caller goes on (two cores).

``pamgen reidentify``'s margins stage needs only the identified parameters, yet took a third
of the command (loop analysis and its plots); :class:`Background` runs such a stage in a
child forked from the caller, so it shares every module already imported and every object
already computed, and hands back its return value (pickled over a pipe) or its exception.
Without ``fork`` (not on POSIX), on a single core, or with ``PAMGEN_NO_BACKGROUND`` set,
the function runs in the caller when :meth:`Background.result` is called: the same result,
one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

#: set (non-empty) to run background stages in the calling process
DISABLE_ENV = "PAMGEN_NO_BACKGROUND"


class BackgroundError(RuntimeError):
    """The child failed without an exception it could send (killed, or unpicklable)."""


def _two_cores() -> bool:
    try:
        return len(os.sched_getaffinity(0)) > 1
    except AttributeError:
        return (os.cpu_count() or 1) > 1


def _child(fn: Callable[[], Any], conn: Connection) -> None:
    try:
        out: tuple[str, Any] = ("ok", fn())
    except BaseException as exc:  # noqa: BLE001 - every failure goes to the parent
        out = ("error", exc)
    try:
        conn.send(out)
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or exception
        conn.send(("error", BackgroundError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()


class Background:
    """``fn()`` computed in a forked child, started at construction.

    Parameters
    ----------
    fn : callable
        No arguments; its return value must be picklable.
    """

    def __init__(self, fn: Callable[[], Any]) -> None:
        self._fn: Callable[[], Any] | None = fn
        self._proc: Any = None
        self._conn: Connection | None = None
        if os.environ.get(DISABLE_ENV) or not _two_cores():
            return
        try:
            ctx = mp.get_context("fork")
        except ValueError:  # no fork on this platform
            return
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(fn, child_end), daemon=True)
        self._proc.start()
        child_end.close()
        self._fn = None

    @property
    def forked(self) -> bool:
        """True when ``fn`` runs in a child process."""
        return self._proc is not None

    def result(self) -> Any:
        """Wait for ``fn()`` and return its value (or raise its exception).

        Raises
        ------
        BaseException
            What ``fn`` raised.
        BackgroundError
            If the child died without sending a result.
        """
        if self._fn is not None:
            fn, self._fn = self._fn, None
            return fn()
        if self._conn is None:
            raise BackgroundError("result() was already taken")
        conn, self._conn = self._conn, None
        try:
            kind, value = conn.recv()
        except EOFError:
            kind, value = "error", None
        finally:
            conn.close()
            self._proc.join()
        if kind == "error":
            if value is None:
                raise BackgroundError(
                    f"the child process ended with exit code {self._proc.exitcode}"
                )
            raise value
        return value

    def cancel(self) -> None:
        """Stop the child if it is still running (no result is taken)."""
        self._fn = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
        if self._proc is not None:
            self._proc.join()
