"""What a docs source, number and figure are (:mod:`tools.docs_sources` registers them).

A :class:`Source` is one command (``pamgen simulate fig5 --out DIR``, ...), run once per check;
a :class:`Number` is a value read from its output, with the format the docs print it in and the
noise within which a new measurement agrees; a :class:`Figure` is a PNG a source draws and the
arrays it was drawn from (:mod:`tools.docs_check`).  The readers here turn a source's output
(a JSON file, a CSV table, a Markdown table it prints) into what its numbers are read from.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Source:
    """A command whose output the docs quote; ``{out}`` is its output directory.

    ``slow`` sources take minutes: ``make docs-check`` checks their numbers' text only, and
    ``make docs-slow`` / ``make docs-check-slow`` (``--slow``) measure them again.
    """

    command: str
    argv: tuple[str, ...]
    read: Callable[[Path, str], dict[str, Any]]
    slow: bool = False

    def run(self, out: Path) -> dict[str, Any]:
        """Run the command into ``out`` and read what it measured."""
        args = [a.replace("{out}", str(out)) for a in self.argv]
        if args[0] == "pamgen":
            args = [sys.executable, "-m", "pamgen.cli.main", *args[1:]]
        else:
            args = [sys.executable, *args]
        res = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise RuntimeError(f"{self.command}: exit {res.returncode}\n{res.stdout}{res.stderr}")
        return self.read(out, res.stdout)


@dataclass(frozen=True)
class Number:
    """A number of the docs: read by ``path`` (keys joined by ``/``) from a source's output.

    Its noise: a new measurement agrees within ``abs + rel * |committed|``, or, with
    ``factor`` > 1 (wall-clock figures), within a factor of the committed value (either way,
    plus ``abs``).
    """

    key: str
    source: str
    path: str
    scale: float = 1.0
    fmt: str = "{:.3g}"
    rel: float = 1e-6
    abs: float = 0.0
    factor: float = 0.0

    def get(self, result: dict[str, Any]) -> float:
        """The value in SI units (before the docs' scale)."""
        x: Any = result
        for part in self.path.split("/"):
            x = x[int(part)] if isinstance(x, list) else x[part]
        return float(x)

    def text(self, value: float) -> str:
        """How the docs print it."""
        return self.fmt.format(value * self.scale)

    def noise(self) -> dict[str, float]:
        """The stated noise, as docs/numbers.json records it."""
        out = {"rel": self.rel, "abs": self.abs}
        if self.factor:
            out["factor"] = self.factor
        return out

    def noise_text(self) -> str:
        """The stated noise, as the messages print it."""
        if self.factor:
            return f"factor {self.factor:g} + {self.abs:g}"
        return f"{self.rel:g} rel + {self.abs:g}"


@dataclass(frozen=True)
class Figure:
    """A figure of docs/img: the PNG a source writes, and the arrays it draws."""

    name: str
    source: str
    png: str
    data: Callable[[Path], dict[str, np.ndarray]]
    rel: float = 1e-6
    abs: dict[str, float] = field(default_factory=dict)


def json_file(name: str) -> Callable[[Path, str], dict[str, Any]]:
    """A reader: the JSON file ``name`` the command wrote into its output directory."""
    return lambda out, stdout: json.loads((out / name).read_text())


def markdown_tables(text: str) -> list[list[dict[str, str]]]:
    """Every Markdown table of a text: its rows as ``{header: cell}`` (cells stripped).

    A table is a header line, a ``|---|`` line and the lines starting with ``|`` after it.
    """
    lines = text.splitlines()
    tables: list[list[dict[str, str]]] = []
    i = 0
    while i + 1 < len(lines):
        head, rule = lines[i].strip(), lines[i + 1].strip()
        if head.startswith("|") and rule.startswith("|") and set(rule) <= set("|-: "):
            names = [c.strip() for c in head.strip("|").split("|")]
            rows, i = [], i + 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                rows.append(dict(zip(names, cells, strict=False)))
                i += 1
            tables.append(rows)
        else:
            i += 1
    return tables


def read_table(path: Path) -> dict[str, np.ndarray]:
    """The numeric columns of a CSV written by :func:`write_table` (or by pamgen simulate)."""
    with path.open(newline="") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    head, body = rows[0], rows[1:]
    out: dict[str, np.ndarray] = {}
    for i, h in enumerate(head):
        try:  # a figure's data are its numeric columns (a class label is not drawn)
            out[h] = np.array([float(r[i]) for r in body])
        except ValueError:
            continue
    return out


def write_table(path: Path, data: dict[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV (9 significant digits: the figures' data)."""
    cols = list(data)
    n = len(next(iter(data.values())))
    with path.open("w", newline="") as fh:
        fh.write(f"# the data of docs/img/{path.stem}.png (python -m tools.docs_check --write)\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for i in range(n):
            w.writerow([f"{float(data[c][i]):.9g}" for c in cols])


def columns(csv_name: str, cols: tuple[str, ...], prefix: str = "") -> Callable:
    """A figure's data: columns of a CSV of the source's output (``prefix`` before each)."""

    def get(out: Path) -> dict[str, np.ndarray]:
        t = read_table(out / csv_name)
        return {f"{prefix}{c}": t[c] for c in cols}

    return get


def table(csv_name: str) -> Callable[[Path], dict[str, np.ndarray]]:
    """A figure's data: every numeric column of a CSV of the source's output."""
    return lambda out: read_table(out / csv_name)


def merge(*getters: Callable) -> Callable[[Path], dict[str, np.ndarray]]:
    """A figure's data: the columns of several getters together."""

    def get(out: Path) -> dict[str, np.ndarray]:
        data: dict[str, np.ndarray] = {}
        for g in getters:
            data.update(g(out))
        return data

    return get
