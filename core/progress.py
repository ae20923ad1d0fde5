"""Progress of the slow commands on stderr (tqdm), silent when not a terminal or ``--quiet``.

A command creates one :class:`Progress` with the number of steps it will take and passes
its :meth:`Progress.step` (a ``Callable[[str], None]``) to the functions that do the work; they
call it once per step with what they are doing.  Library callers pass nothing and see nothing.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from types import TracebackType
from typing import Any

#: the callback type the working functions accept (``None``: no progress)
StepFn = Callable[[str], None]


def noop(label: str) -> None:
    """A step callback that does nothing (the default of every working function)."""


class Progress:
    """A progress bar of ``total`` steps on stderr.

    Parameters
    ----------
    desc : str
        Name shown before the bar (the command).
    total : int or None
        Number of steps (None: an open count).
    quiet : bool
        Never show anything.  Without it the bar is shown only when stderr is a terminal
        (tqdm's ``disable=None``), so logs and pipes stay clean.
    unit : str, optional
        Count items of this name with :meth:`advance` (``"plant"``) instead of named steps.
    """

    def __init__(
        self, desc: str, total: int | None, quiet: bool = False, unit: str | None = None
    ) -> None:
        self._bar: Any = None
        self._started = False
        if quiet or not _isatty():
            return
        from tqdm import tqdm  # only when shown: keeps the import off the quiet path

        tqdm.monitor_interval = 0  # no monitor thread: commands fork workers after the bar
        fmt = "{desc}: {bar} {n_fmt}/{total_fmt} [{elapsed}] {postfix}"
        if unit is not None:
            fmt = "{desc}: {bar} {n_fmt}/{total_fmt} " + unit + "s [{elapsed}<{remaining}]"
        self._bar = tqdm(
            total=total,
            desc=desc,
            file=sys.stderr,
            leave=False,
            dynamic_ncols=True,
            bar_format=fmt,
        )

    def step(self, label: str) -> None:
        """Mark the previous step done and show the one that starts now."""
        if self._bar is None:
            return
        if self._started:
            self._bar.update(1)
        self._started = True
        self._bar.set_postfix_str(label)

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more items done (a bar made with ``unit``)."""
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        """Finish the bar and remove it from the terminal."""
        if self._bar is not None:
            if self._started:
                self._bar.update(1)
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _isatty() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
