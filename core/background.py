"""Run functions in forked child processes while the caller goes on (two cores).

``pamgen reidentify``'s margins stage needs only the identified parameters, yet took a third
of the command (loop analysis and its plots); :class:`Background` runs such a stage in a
child forked from the caller, so it shares every module already imported and every object
already computed, and hands back its return value (pickled over a pipe) or its exception.
:class:`Worker` is a child forked *before* its inputs exist: it prepares (imports Matplotlib,
say) while the caller computes them, then runs the tasks the caller sends it, in order.
Without ``fork`` (not on POSIX), on a single core, or with ``PAMGEN_NO_BACKGROUND`` set,
the functions run in the caller when their result is asked for: the same results, one after
the other.
"""

from __future__ import annotations

import atexit
import multiprocessing as mp
import os
import signal
import threading
from collections import deque
from collections.abc import Callable
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler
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


def _fork_context() -> Any:
    """The ``fork`` context when work may go to a child, else None (then it runs in turn).

    None with :data:`DISABLE_ENV` set, on one core, or where the platform cannot fork.
    """
    if os.environ.get(DISABLE_ENV) or not _two_cores():
        return None
    try:
        return mp.get_context("fork")
    except ValueError:  # no fork on this platform
        return None


def _run_and_send(conn: Connection, fn: Callable[..., Any], *args: Any) -> None:
    """Send ``("ok", fn(*args))``, or ``("error", exception)`` when it raises or cannot be sent."""
    try:
        out: tuple[str, Any] = ("ok", fn(*args))
    except BaseException as exc:  # noqa: BLE001 - every failure goes to the caller
        out = ("error", exc)
    try:
        conn.send(out)
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or exception
        conn.send(("error", BackgroundError(f"{type(exc).__name__}: {exc}")))


def _child(fn: Callable[[], Any], conn: Connection) -> None:
    try:
        _run_and_send(conn, fn)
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
        ctx = _fork_context()
        if ctx is None:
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


#: what a forked worker stops when it is told to stop (its own Background children)
_CHILDREN: list[Background] = []
#: whether this process is a forked :class:`Worker`
_IN_WORKER = False


def stop_with_worker(bg: Background) -> Background:
    """Register ``bg`` (started inside a :class:`Worker` task) to be stopped with the worker.

    In the caller's process (nothing forked) there is nothing to register.
    """
    if _IN_WORKER:
        _CHILDREN.append(bg)
    return bg


def _serve(prepare: Callable[[], None], conn: Connection) -> None:
    global _IN_WORKER
    _IN_WORKER = True
    _CHILDREN.clear()

    def stop(_sig: int, _frame: Any) -> None:
        for bg in _CHILDREN:
            bg.cancel()
        os._exit(1)

    signal.signal(signal.SIGTERM, stop)
    ready: BaseException | None = None
    try:
        prepare()
    except BaseException as exc:  # noqa: BLE001 - reported with the first task
        ready = exc
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):  # the caller went away
            break
        if task is None:
            break
        fn, args = task
        if ready is not None:  # the preparation failed: every task reports it
            _run_and_send(conn, _raise, ready)
        else:
            _run_and_send(conn, fn, *args)
    for bg in _CHILDREN:
        bg.cancel()
    conn.close()


def _raise(exc: BaseException) -> None:
    raise exc


def _pickle_dumps(obj: Any) -> bytes:
    return bytes(ForkingPickler.dumps(obj))


class Worker:
    """A child forked at construction that runs ``prepare()``, then the tasks it is sent.

    Tasks are module-level functions and picklable arguments (both are pickled to the
    child); their results come back in the order they were submitted.

    Parameters
    ----------
    prepare : callable
        No arguments; run in the child at once (imports, caches), while the caller goes on.
    """

    def __init__(self, prepare: Callable[[], None]) -> None:
        self._prepare: Callable[[], None] | None = prepare
        self._pending: deque[tuple[Callable[..., Any], tuple[Any, ...]]] = deque()
        self._proc: Any = None
        self._conn: Connection | None = None
        self._sender: threading.Thread | None = None
        ctx = _fork_context()
        if ctx is None:
            return
        self._conn, child_end = ctx.Pipe()
        # not a daemon: its tasks may fork Background children of their own; it ends when
        # the caller closes the pipe (close, cancel, or the caller's exit)
        self._proc = ctx.Process(target=_serve, args=(prepare, child_end), daemon=False)
        self._proc.start()
        child_end.close()
        self._prepare = None
        # before multiprocessing's own exit handler joins the child: tell it to end
        atexit.register(self.cancel)

    @property
    def forked(self) -> bool:
        """True when the tasks run in a child process."""
        return self._proc is not None

    def submit(self, fn: Callable[..., Any], *args: Any) -> None:
        """Send ``fn(*args)`` to the child (in the caller: keep it for :meth:`result`)."""
        if self._conn is None:
            if self._proc is not None:
                raise BackgroundError("the worker was stopped")
            self._pending.append((fn, args))
            return
        # sent from a thread: a large argument fills the pipe, and the child reads it only
        # once it has prepared; the caller goes on meanwhile
        data = _pickle_dumps((fn, args))
        self._sender = threading.Thread(target=self._send, args=(data, self._sender), daemon=True)
        self._sender.start()

    def _send(self, data: bytes, before: threading.Thread | None) -> None:
        if before is not None:  # in the order submitted
            before.join()
        conn = self._conn
        if conn is None:
            return
        try:
            conn.send_bytes(data)
        except (OSError, ValueError, TypeError):
            # the worker was stopped meanwhile: its end of the pipe is gone (OSError), or
            # this end was closed under the write (ValueError; TypeError from the closed
            # handle inside multiprocessing's write); the task is not needed any more
            pass

    def result(self) -> Any:
        """Wait for the oldest submitted task and return its value (or raise its exception).

        Raises
        ------
        BaseException
            What the task raised.
        BackgroundError
            If the child died without sending a result.
        """
        if self._proc is None:
            if self._prepare is not None:
                prep, self._prepare = self._prepare, None
                prep()
            fn, args = self._pending.popleft()
            return fn(*args)
        if self._conn is None:
            raise BackgroundError("the worker was stopped")
        try:
            kind, value = self._conn.recv()  # (every task was sent before its result arrives)
        except EOFError:
            self.close()
            raise BackgroundError(
                f"the worker process ended with exit code {self._proc.exitcode}"
            ) from None
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        """Let the child finish its tasks and end (no more tasks are taken)."""
        atexit.unregister(self.cancel)
        if self._sender is not None:
            self._sender.join()
        if self._conn is not None:
            try:
                self._conn.send(None)
            except OSError:
                pass
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            self._proc.join()

    def cancel(self) -> None:
        """Stop the child and what it started (no results are taken).

        The child first: a task still being sent then fails on the closed pipe (and its
        sending thread ends) before this end of the pipe is closed under it.
        """
        atexit.unregister(self.cancel)
        self._pending.clear()
        self._prepare = None
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()  # SIGTERM: the child stops its own children first
            self._proc.join(5.0)
            if self._proc.is_alive():
                self._proc.kill()
        if self._proc is not None:
            self._proc.join()
        if self._sender is not None:
            self._sender.join(5.0)  # a write to the dead child's pipe fails at once
            self._sender = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
