"""Measurement files of the identification experiments: CSV reading with clear errors.

Format (``docs/identification.md``): UTF-8 text, comma-separated; lines starting with ``#`` and
blank lines are comments; the first other line is the header naming every column (SI units in
the name, e.g. ``p_Pa``); every further line is one row of numbers.  Extra columns are ignored.

Every problem names the file: a missing or misnamed column (with the closest match), a row of
the wrong length or with a non-number (with its line), too few rows.  Rows with an empty,
``nan`` or infinite entry in a required column are dropped with an
:class:`IdentificationWarning` that gives their count and first lines.
"""

from __future__ import annotations

import csv
import difflib
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pamgen.core.reading import MissingFileError, UnreadableFileError, read_bounded

#: values that stand for "no reading" in a cell
_MISSING = {"", "nan", "NaN", "NAN", "na", "NA", "null"}
#: largest measurement file read, bytes: the example's area.csv (100 Hz) is 1.6 MB, the same
#: experiment logged at 5 kHz about 80 MB; a larger file is refused from its size, unread
MAX_DATA_BYTES = 256 << 20


class IdentificationError(ValueError):
    """Data that cannot be identified from; names the file (or directory) and the problem."""

    def __init__(self, source: str | Path, problem: str) -> None:
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")


class IdentificationWarning(UserWarning):
    """Usable but questionable data (rows dropped or excluded, a weak fit)."""


def warn(source: str | Path, message: str) -> str:
    """Issue an :class:`IdentificationWarning` ``"<source>: <message>"`` and return its text.

    Parameters
    ----------
    source : str or Path
        The file the warning is about.
    message : str
        The problem.

    Returns
    -------
    str
        The full warning text (for the report).
    """
    text = f"{source}: {message}"
    warnings.warn(text, IdentificationWarning, stacklevel=3)
    return text


@dataclass(frozen=True)
class Table:
    """The numeric columns of one measurement file.

    Attributes
    ----------
    path : Path
        The file.
    columns : dict of str to numpy.ndarray
        Required columns (rows with a missing value dropped), float.
    line_numbers : numpy.ndarray
        File line (1-based) of every kept row.
    n_dropped : int
        Rows dropped for a missing or non-finite value.
    notes : list of str
        Warnings issued while reading.
    fragments : set of int
        First row index of every piece of a run that :func:`runs` split at a gap (a dropped
        row): a piece too short to smooth may be skipped, a whole run may not.
    """

    path: Path
    columns: dict[str, np.ndarray]
    line_numbers: np.ndarray
    n_dropped: int = 0
    notes: list[str] = field(default_factory=list)
    fragments: set[int] = field(default_factory=set)

    def __getitem__(self, name: str) -> np.ndarray:
        """One column by its header name."""
        return self.columns[name]

    def __len__(self) -> int:
        """Number of kept rows."""
        return int(self.line_numbers.size)


def _header(path: Path, line: str, required: Sequence[str]) -> list[int]:
    names = [h.strip() for h in line.split(",")]
    dup = sorted({n for n in names if names.count(n) > 1 and n})
    if dup:
        raise IdentificationError(path, f"duplicate column name(s) {', '.join(dup)} in the header")
    idx = []
    missing = []
    for col in required:
        if col in names:
            idx.append(names.index(col))
            continue
        close = difflib.get_close_matches(col, names, n=1, cutoff=0.5)
        hint = f" (found '{close[0]}': misnamed? the unit is part of the name)" if close else ""
        missing.append(f"'{col}'{hint}")
    if missing:
        raise IdentificationError(
            path,
            f"missing column {', '.join(missing)}; header has {', '.join(names)}; "
            f"required: {', '.join(required)}",
        )
    return idx


def _parse(path: Path, lineno: int, cell: str, col: str) -> float:
    s = cell.strip()
    if s in _MISSING:
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise IdentificationError(
            path, f"line {lineno}, column '{col}': {s!r} is not a number"
        ) from None


def read_csv(path: str | Path, required: Sequence[str], min_rows: int) -> Table:
    """Read the required columns of a measurement file.

    Parameters
    ----------
    path : str or Path
        CSV file.
    required : sequence of str
        Column names that must be present (in any order).
    min_rows : int
        Fewest usable rows (after dropping rows with missing values).

    Returns
    -------
    Table
        The columns as float arrays.

    Raises
    ------
    IdentificationError
        Missing file, missing/misnamed/duplicate column, malformed row, too few rows.
    """
    p = Path(path)
    try:
        raw = read_bounded(p, MAX_DATA_BYTES, "a measurement file")
    except MissingFileError:
        raise IdentificationError(
            p, f"no such file (expected columns {', '.join(required)})"
        ) from None
    except UnreadableFileError as exc:
        raise IdentificationError(p, exc.reason) from None
    try:
        text = raw.decode("utf-8-sig")  # a BOM (spreadsheet export) is dropped
    except UnicodeDecodeError as exc:
        raise IdentificationError(
            p, f"cannot be read as UTF-8 text (byte {exc.start}: {exc.reason})"
        ) from None
    del raw
    lines = text.splitlines()
    body = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#")]
    if not body:
        raise IdentificationError(p, "is empty: no header line naming the columns")
    (_, head), rows = body[0], body[1:]
    idx = _header(p, head, required)
    width = len(head.split(","))
    for lineno, ln in rows:
        if ln.count(",") != width - 1:
            raise IdentificationError(
                p, f"line {lineno} has {ln.count(',') + 1} fields, the header {width}"
            )
    try:  # fast path: numpy's C reader parses the cells; the slow path finds the offending one
        vals = np.loadtxt(
            [ln for _, ln in rows], delimiter=",", usecols=idx, comments=None, ndmin=2
        )
    except ValueError:
        split = [ln.split(",") for _, ln in rows]
        vals = np.array(
            [
                [_parse(p, lineno, cells[j], c) for j, c in zip(idx, required, strict=True)]
                for (lineno, _), cells in zip(rows, split, strict=True)
            ]
        )
    vals = vals.reshape(len(rows), len(required))
    linenos = np.array([ln for ln, _ in rows], dtype=int)
    bad = ~np.all(np.isfinite(vals), axis=1)
    notes: list[str] = []
    if bad.any():
        first = ", ".join(str(x) for x in linenos[bad][:5])
        notes.append(
            warn(
                p,
                f"{int(bad.sum())} row(s) with a missing, NaN or infinite value "
                f"dropped (lines {first}{', ...' if bad.sum() > 5 else ''})",
            )
        )
    vals, linenos = vals[~bad], linenos[~bad]
    if len(vals) < min_rows:
        raise IdentificationError(
            p, f"too few points: {len(vals)} usable row(s), at least {min_rows} needed"
        )
    cols = {c: vals[:, k].copy() for k, c in enumerate(required)}
    return Table(p, cols, linenos, int(bad.sum()), notes)


def write_csv(
    path: str | Path,
    header: Sequence[str],
    rows: Iterable[Sequence[float]],
    comments: Sequence[str] = (),
    fmt: Sequence[str] | None = None,
) -> None:
    """Write a measurement file in the format :func:`read_csv` reads.

    Parameters
    ----------
    path : str or Path
        File to write (replaced).
    header : sequence of str
        Column names (the header line).
    rows : iterable of sequences of float
        One sequence per row, in header order.
    comments : sequence of str
        Lines written first, each as ``# <line>`` (the rig, the date, the experiment).
    fmt : sequence of str, optional
        ``%``-format of each column (default ``%.9g``).
    """
    fmts = list(fmt) if fmt is not None else ["%.9g"] * len(header)
    with Path(path).open("w", newline="", encoding="utf-8") as fh:
        for c in comments:
            fh.write(f"# {c}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        for r in rows:
            w.writerow([f % v for f, v in zip(fmts, r, strict=True)])


def check_range(table: Table, col: str, lo: float, hi: float, hint: str) -> None:
    """Raise if a column has values outside a plausible range (a unit mistake).

    Parameters
    ----------
    table : Table
        The file's columns.
    col : str
        Column name.
    lo, hi : float
        Plausible bounds in the column's SI unit.
    hint : str
        What a violation probably means, e.g. ``"pressures must be absolute, in Pa"``.

    Raises
    ------
    IdentificationError
        Naming the file, column, the offending value and its line.
    """
    v = table[col]
    bad = (v < lo) | (v > hi)
    if bad.any():
        i = int(np.argmax(bad))
        raise IdentificationError(
            table.path,
            f"column '{col}' = {v[i]:.6g} at line {table.line_numbers[i]} lies "
            f"outside [{lo:.6g}, {hi:.6g}]: {hint}",
        )


def runs(table: Table, col: str = "run") -> list[np.ndarray]:
    """Row indices of each run (rows sharing a ``run`` value), in order of appearance.

    Parameters
    ----------
    table : Table
        The file's columns.
    col : str
        The run-number column.

    Returns
    -------
    list of numpy.ndarray
        Index arrays, each sorted by time when a ``t_s`` column exists.  A run with a gap in
        time where rows were dropped (a missing or NaN cell, as the format allows) is split
        into its uniformly sampled pieces, with a warning; the pieces are recorded in
        ``table.fragments``.

    Raises
    ------
    IdentificationError
        If time does not increase strictly within a run.
    """
    r = table[col]
    _, first = np.unique(r, return_index=True)
    out = []
    for k in sorted(first):
        ix = np.flatnonzero(r == r[k])
        if "t_s" not in table.columns:
            out.append(ix)
            continue
        t = table["t_s"][ix]
        if np.any(np.diff(t) <= 0):
            j = ix[int(np.argmax(np.diff(t) <= 0)) + 1]
            raise IdentificationError(
                table.path,
                f"run {r[k]:g}: time t_s does not increase at line {table.line_numbers[j]}",
            )
        pieces = _split_at_gaps(table, ix) if table.n_dropped and ix.size > 2 else [ix]
        if len(pieces) > 1:
            lines = ", ".join(str(table.line_numbers[p[0]]) for p in pieces[1:4])
            more = ", ..." if len(pieces) > 4 else ""
            table.notes.append(
                warn(
                    table.path,
                    f"run {r[k]:g} split into {len(pieces)} pieces where dropped rows leave a "
                    f"gap in time (pieces start at lines {lines}{more})",
                )
            )
            table.fragments.update(int(p[0]) for p in pieces)
        out += pieces
    return out


#: fewest samples a smoothing window must span (a quadratic local fit needs more than 3)
MIN_WINDOW_SAMPLES = 5


def _run_periods(table: Table, col: str = "run") -> list[tuple[float, float, int]]:
    """``(run, median sample period, first row)`` of every run with at least two rows."""
    r, t = table[col], table["t_s"]
    out = []
    for k in np.unique(r, return_index=True)[1]:
        ix = np.flatnonzero(r == r[k])
        if ix.size >= 2:
            out.append((float(r[k]), float(np.median(np.diff(t[ix]))), int(ix[0])))
    return out


def sample_period(table: Table, col: str = "run") -> float:
    """Sample period of a measurement file: the median over its runs of each run's, s.

    Runs may be interleaved in the file (rows of several runs alternating): each run's period
    comes from its own rows.

    Parameters
    ----------
    table : Table
        Columns ``run`` and ``t_s``.
    col : str
        The run-number column.

    Returns
    -------
    float
        The period, s.

    Raises
    ------
    IdentificationError
        If no run has two rows.
    """
    periods = [dt for _, dt, _ in _run_periods(table, col)]
    if not periods:
        raise IdentificationError(table.path, "too few points: no run has two rows")
    return float(np.median(periods))


def check_sampling(table: Table, window_s: float, col: str = "run") -> None:
    """Raise if a run is sampled too coarsely for the smoothing window (or t_s is not in s).

    Parameters
    ----------
    table : Table
        Columns ``run`` and ``t_s``.
    window_s : float
        The experiment's smoothing window, s.
    col : str
        The run-number column.

    Raises
    ------
    IdentificationError
        Naming the file, the run, its line and the period: the window must span at least
        :data:`MIN_WINDOW_SAMPLES` samples (a time in ms instead of s is 1000 times too long).
    """
    limit = window_s / MIN_WINDOW_SAMPLES
    for run, dt, first in _run_periods(table, col):
        if not dt <= limit:
            raise IdentificationError(
                table.path,
                f"column 't_s': run {run:g} (line {table.line_numbers[first]}) is sampled every "
                f"{dt:.6g} s, more than {limit:.3g} s, 1/{MIN_WINDOW_SAMPLES} of the {window_s:g} "
                "s smoothing window: times must be in seconds (a time in ms is 1000 times too "
                f"large), or log at {1.0 / limit:.3g} Hz or faster",
            )


def _split_at_gaps(table: Table, ix: np.ndarray) -> list[np.ndarray]:
    """Pieces of one run between gaps of more than 1.5 sampling intervals."""
    dt = np.diff(table["t_s"][ix])
    step = float(np.median(dt))
    cut = np.flatnonzero(dt > 1.5 * step) + 1
    return [p for p in np.split(ix, cut) if p.size]


def constant_per_run(table: Table, ix: np.ndarray, col: str, rel: float = 1e-9) -> float:
    """The value of a column that must be constant over one run.

    Parameters
    ----------
    table : Table
        The file's columns.
    ix : numpy.ndarray
        Row indices of the run.
    col : str
        Column (e.g. ``load_kg``).
    rel : float
        Allowed relative spread.

    Returns
    -------
    float
        The value.

    Raises
    ------
    IdentificationError
        If it changes within the run.
    """
    v = table[col][ix]
    if np.ptp(v) > rel * max(1.0, float(np.max(np.abs(v)))):
        run = table["run"][ix[0]] if "run" in table.columns else "?"
        raise IdentificationError(
            table.path,
            f"run {run:g}: '{col}' must be constant within a "
            f"run, ranges {v.min():.6g} .. {v.max():.6g}",
        )
    return float(v[0])
