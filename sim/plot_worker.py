"""Draw the figures of a command in a second process, started before the work they show.

Importing Matplotlib costs about 0.7 s of CPU (its artists build their ``set()`` docstrings
when their classes are created), more than the simulation of ``pamgen simulate fig5``
itself.  :class:`PlotWorker` starts ``python -m pamgen.sim.plot_worker`` at the beginning of a
command: the child imports Matplotlib on the second core while the parent simulates, then
receives the finished runs (pickled over its stdin) and draws them with
:mod:`pamgen.sim.plots`.  The figures are the same as drawn in-process (same functions, same
data); an error in the child is raised in the parent with the child's message.  On a single
core, or with ``PAMGEN_PLOT_IN_PROCESS`` set, the figures are drawn in-process.
"""

from __future__ import annotations

import os
import pickle
import sys
from types import TracebackType
from typing import Any

#: set (non-empty) to draw in the calling process
IN_PROCESS_ENV = "PAMGEN_PLOT_IN_PROCESS"
#: the child's environment on top of the parent's: NumPy's OpenBLAS starts a thread per core
#: at import (0.1-0.15 s of CPU on this machine, taken from the parent on a 2-core machine);
#: drawing does no linear algebra
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1"}
#: modules the child never needs, kept from being imported: Matplotlib's projection registry
#: imports the 3-D toolkit (70 ms) and warns, harmlessly, when it cannot
BLOCKED_MODULES = ("mpl_toolkits.mplot3d",)
#: the drawing functions of :mod:`pamgen.sim.plots` a job may name
JOBS = ("plot_tracking", "plot_disturbance")


class PlotError(RuntimeError):
    """The plotting process failed (its message is included)."""


def _run_jobs(jobs: list[tuple[str, tuple[Any, ...]]]) -> None:
    # here, not at the top: pamgen simulate imports this module before NumPy (its first act is
    # to start the plotting process); the plots (NumPy, Matplotlib) load in the child only
    from pamgen.sim import plots as sim_plots

    for name, args in jobs:
        if name not in JOBS:
            raise PlotError(f"unknown plot job {name!r} (known: {', '.join(JOBS)})")
        getattr(sim_plots, name)(*args)


def _two_cores() -> bool:
    try:
        return len(os.sched_getaffinity(0)) > 1
    except AttributeError:  # not on Linux
        return (os.cpu_count() or 1) > 1


class PlotWorker:
    """A plotting child process (a context manager: an unused child is stopped on exit).

    Parameters
    ----------
    enabled : bool
        False: no child; :meth:`draw` draws in the calling process.
    """

    def __init__(self, enabled: bool = True) -> None:
        self._proc: Any = None  # subprocess.Popen
        if enabled and _two_cores() and not os.environ.get(IN_PROCESS_ENV):
            import subprocess  # here: 20 ms of import that --no-plots does not need

            self._proc = subprocess.Popen(
                [sys.executable, "-m", "pamgen.sim.plot_worker"],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env={**os.environ, **WORKER_ENV},
            )

    def draw(self, jobs: list[tuple[str, tuple[Any, ...]]]) -> None:
        """Draw ``jobs`` (``(function name in pamgen.sim.plots, arguments)``) and wait.

        Parameters
        ----------
        jobs : list of (str, tuple)
            The figures, drawn in order.

        Raises
        ------
        PlotError
            If the child fails (its last lines of stderr are the message).
        """
        proc, self._proc = self._proc, None
        if proc is None:
            _run_jobs(jobs)
            return
        try:
            _, err = proc.communicate(pickle.dumps(jobs, protocol=pickle.HIGHEST_PROTOCOL))
        except BrokenPipeError:  # the child died before reading: its stderr says why
            err = proc.stderr.read() if proc.stderr else b""
            proc.wait()
        if proc.returncode != 0:
            tail = "\n".join(err.decode(errors="replace").strip().splitlines()[-5:])
            raise PlotError(f"drawing the figures failed (exit {proc.returncode}): {tail}")

    def __enter__(self) -> PlotWorker:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        proc, self._proc = self._proc, None
        if proc is not None:  # never given its jobs: stop it
            proc.kill()
            proc.communicate()


def main() -> int:
    """The child: import Matplotlib at once, then draw the jobs read from stdin."""
    import warnings

    for name in BLOCKED_MODULES:
        sys.modules.setdefault(name, None)  # type: ignore[assignment]  # import raises
    warnings.filterwarnings("ignore", message="Unable to import Axes3D")
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401 - the point
    from matplotlib.figure import Figure  # noqa: F401

    import pamgen.sim.plots  # noqa: F401

    data = sys.stdin.buffer.read()
    if not data:  # the parent stopped before it had figures for us
        return 0
    _run_jobs(pickle.loads(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
