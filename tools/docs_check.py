"""Docs that stay true: every measured number and every figure of the docs, re-made by commands.

The measured numbers of README.md and docs/*.md stand between markers::

    the whole-run error is <!--n:fig5.max_error_mm-->0.093<!--/n--> mm

and live in one generated place, ``docs/numbers.json`` (value, the command that measured it, its
stated noise).  Each figure of docs/img has the data it was drawn from beside it
(``docs/img/<name>.csv``).  Both are made by the commands that make them for a user
(:mod:`tools.docs_sources`).

* ``python -m tools.docs_check --write`` (``make docs``) runs the commands, writes
  docs/numbers.json, the figures and their data, and the numbers into the docs' markers;
* ``python -m tools.docs_check`` (``make docs-check``, run by CI) runs them again and fails when a
  committed number or a figure's data disagrees with the measurement beyond its stated noise, when
  a marker's text is not its committed number, or when a figure has no data or no source.
  Figures are compared by their data, never by their pixels.

Sources that take minutes (the identification chain over its seeds) are ``slow``: the two
commands above check their numbers' text against docs/numbers.json only, and measure them with
``--slow`` (``make docs-slow``, ``make docs-check-slow``).  ``--only SOURCE`` restricts a run to
one source (e.g. ``fig5``); ``--list`` prints the registry.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tools import docs_sources as src

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = ROOT / "docs" / "numbers.json"
IMG = ROOT / "docs" / "img"
WORK = ROOT / "build" / "docs-check"
#: a number in the docs: <!--n:KEY-->TEXT<!--/n-->
MARKER = re.compile(r"<!--n:([\w.\-]+)-->(.*?)<!--/n-->", re.S)
#: the project's history in a user doc (it belongs in CHANGELOG.md)
HISTORY = re.compile(r"\bissues?\b|\bwhen filed\b|\bbefore \(main\)", re.I)


class DocsCheckError(RuntimeError):
    """The docs disagree with the measurements (the message lists every disagreement)."""


def pages(root: Path = ROOT) -> list[Path]:
    """The user docs: README.md, docs/*.md and the Markdown that ships with the package.

    The data's READMEs (data/*/README.md) and verify/*.md; CHANGELOG.md is history, not
    measured again.
    """
    extra = [*sorted(root.glob("data/*/README.md")), *sorted(root.glob("verify/*.md"))]
    return [root / "README.md", *sorted((root / "docs").glob("*.md")), *extra]


def markers(text: str) -> Iterator[tuple[str, str]]:
    """(key, text) of every number marker in a page."""
    for m in MARKER.finditer(text):
        yield m.group(1), m.group(2)


def fill(text: str, values: dict[str, str]) -> str:
    """The page with every marker's text replaced by its number's formatted value."""

    def sub(m: re.Match[str]) -> str:
        key = m.group(1)
        if key not in values:
            raise DocsCheckError(
                f"marker {key}: no such number (python -m tools.docs_check --list)"
            )
        return f"<!--n:{key}-->{values[key]}<!--/n-->"

    return MARKER.sub(sub, text)


def agrees(measured: float, committed: float, rel: float, abs_: float, factor: float = 0.0) -> bool:
    """Within the stated noise: |measured - committed| <= abs + rel * |committed|.

    With ``factor`` > 1 (wall-clock figures): committed / factor - abs <= measured <=
    committed * factor + abs (for a positive committed value).
    """
    if math.isnan(measured) or math.isnan(committed):
        return math.isnan(measured) and math.isnan(committed)
    if factor > 1.0:
        lo, hi = sorted((committed / factor, committed * factor))
        return lo - abs_ <= measured <= hi + abs_
    return abs(measured - committed) <= abs_ + rel * abs(committed)


@dataclass
class Outcome:
    """What one run found: disagreements, and what was measured."""

    problems: list[str]
    numbers: dict[str, dict[str, object]]


def _measure(sources: Iterable[str], work: Path) -> tuple[dict[str, dict], dict[str, Path]]:
    results, figures = {}, {}
    for name in sources:
        out = work / name
        if out.exists():
            shutil.rmtree(out)
        out.mkdir(parents=True)
        print(f"docs-check: {name}: {src.SOURCES[name].command}", flush=True)
        t0 = time.perf_counter()
        results[name] = src.SOURCES[name].run(out)
        print(f"docs-check: {name}: {time.perf_counter() - t0:.1f} s", flush=True)
        for fig in src.FIGURES.values():
            if fig.source == name:
                figures[fig.name] = out
    return results, figures


def run(
    write: bool,
    only: str | None = None,
    root: Path = ROOT,
    work: Path = WORK,
    slow: bool = False,
) -> Outcome:
    """Measure, then write or check (module docstring).

    Parameters
    ----------
    write : bool
        Write numbers.json, the figures and the docs (else check them).
    only : str, optional
        One source; its numbers and figures only.
    root, work : Path
        The repository, and where the commands write.
    slow : bool
        Also the slow sources (else their numbers keep their committed values).

    Returns
    -------
    Outcome
        The problems found (empty after a write, or when everything agrees).
    """
    names = [only] if only else [n for n, s in src.SOURCES.items() if slow or not s.slow]
    unknown = [n for n in names if n not in src.SOURCES]
    if unknown:
        raise DocsCheckError(f"unknown source {unknown[0]} (known: {', '.join(src.SOURCES)})")
    results, drawn = _measure(names, work)
    numbers_file = root / "docs" / "numbers.json"
    committed = json.loads(numbers_file.read_text()) if numbers_file.is_file() else {}
    problems: list[str] = []
    measured: dict[str, dict[str, object]] = {}
    unread: list[str] = []
    for num in src.NUMBERS:
        if num.source not in results:
            continue
        try:
            value = float(num.get(results[num.source]))
        except (KeyError, IndexError, TypeError, ValueError) as exc:
            unread.append(
                f"{num.key}: `{src.SOURCES[num.source].command}` gave no {num.path} "
                f"({type(exc).__name__}: {exc})"
            )
            continue
        measured[num.key] = {
            "value": value,
            "text": num.text(value),
            "source": num.source,
            "command": src.SOURCES[num.source].command,
            "noise": num.noise(),
        }
        old = committed.get(num.key)
        if not write:
            if old is None:
                problems.append(f"{num.key}: measured {value:.6g}, not in docs/numbers.json")
            elif not agrees(value, float(old["value"]), num.rel, num.abs, num.factor):
                problems.append(
                    f"{num.key}: measured {value:.6g}, docs/numbers.json {old['value']:.6g} "
                    f"(noise {num.noise_text()}; `{src.SOURCES[num.source].command}`)"
                )
    if write and unread:  # nothing is written from an incomplete measurement
        raise DocsCheckError("; ".join(unread))
    problems += unread
    for fig in src.FIGURES.values():
        if fig.name not in drawn:
            continue
        data = fig.data(drawn[fig.name])
        png, csv = (
            root / "docs" / "img" / f"{fig.name}.png",
            root / "docs" / "img" / f"{fig.name}.csv",
        )
        if write:
            shutil.copyfile(drawn[fig.name] / fig.png, png)
            src.write_table(csv, data)
        else:
            problems += _compare_figure(fig, data, csv)
    if write:
        merged = {**committed, **measured}
        known = {n.key for n in src.NUMBERS}
        merged = {k: v for k, v in sorted(merged.items()) if k in known}
        numbers_file.write_text(json.dumps(merged, indent=1, sort_keys=True) + "\n")
        values = {k: str(v["text"]) for k, v in merged.items()}
        for page in pages(root):
            text = page.read_text(encoding="utf-8")
            new = fill(text, values)
            if new != text:
                page.write_text(new, encoding="utf-8")
        return Outcome([], measured)
    return Outcome(problems + static_problems(root), measured)


def _compare_figure(fig: src.Figure, data: dict[str, np.ndarray], csv: Path) -> list[str]:
    if not csv.is_file():
        return [f"docs/img/{fig.name}.png: its data docs/img/{fig.name}.csv is missing"]
    old = src.read_table(csv)
    if sorted(old) != sorted(data):
        return [f"docs/img/{fig.name}.csv: columns {sorted(old)}, measured {sorted(data)}"]
    bad = []
    for col, new in data.items():
        ref = old[col]
        if ref.shape != new.shape:
            bad.append(f"docs/img/{fig.name}.csv {col}: {ref.size} values, measured {new.size}")
            continue
        tol = fig.abs.get(col, 0.0) + fig.rel * np.abs(ref)
        off = np.abs(new - ref) > tol
        off &= ~(np.isnan(new) & np.isnan(ref))
        if off.any():
            i = int(np.argmax(off))
            bad.append(
                f"docs/img/{fig.name}.csv {col}: {int(off.sum())} of {ref.size} values off, "
                f"first at row {i}: measured {new[i]:.6g}, committed {ref[i]:.6g} "
                f"(`{src.SOURCES[fig.source].command}`)"
            )
    return bad


def static_problems(root: Path = ROOT) -> list[str]:
    """What needs no measurement: markers, history, the figures' sources and data.

    Every marker's text is its number in numbers.json, no user doc tells the project's
    history, every PNG of docs/img has a source and its data.
    """
    numbers_file = root / "docs" / "numbers.json"
    committed = json.loads(numbers_file.read_text()) if numbers_file.is_file() else {}
    problems = []
    for page in pages(root):
        for key, text in markers(page.read_text(encoding="utf-8")):
            rel = page.relative_to(root)
            if key not in committed:
                problems.append(f"{rel}: marker {key} has no number in docs/numbers.json")
            elif text != committed[key]["text"]:
                problems.append(
                    f"{rel}: {key} reads {text!r}, docs/numbers.json {committed[key]['text']!r} "
                    "(python -m tools.docs_check --write)"
                )
    for page in pages(root):
        for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            m = HISTORY.search(line)
            if m:
                problems.append(
                    f"{page.relative_to(root)}:{n}: {m.group(0)!r}: a user doc describes the "
                    "product; the project's history belongs in CHANGELOG.md"
                )
    for png in sorted((root / "docs" / "img").glob("*.png")):
        name = png.stem
        if name not in src.FIGURES:
            problems.append(f"docs/img/{png.name}: no source makes it (tools/docs_sources.py)")
        elif not png.with_suffix(".csv").is_file():
            problems.append(f"docs/img/{png.name}: its data {png.stem}.csv is missing")
    return problems


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write numbers, figures and docs")
    ap.add_argument("--only", metavar="SOURCE", help="one source of the registry")
    ap.add_argument("--list", action="store_true", help="print the sources, numbers, figures")
    ap.add_argument("--static", action="store_true", help="only the checks that measure nothing")
    ap.add_argument("--slow", action="store_true", help="also the slow sources (minutes)")
    args = ap.parse_args(argv)
    if args.list:
        for name, s in src.SOURCES.items():
            print(f"{name}: {s.command}" + (" (slow: make docs-slow)" if s.slow else ""))
            for num in src.NUMBERS:
                if num.source == name:
                    print(f"  number {num.key} (noise {num.noise_text()})")
            for fig in src.FIGURES.values():
                if fig.source == name:
                    print(f"  figure docs/img/{fig.name}.png (+ .csv)")
        return 0
    if args.static:
        problems = static_problems()
    else:
        problems = run(args.write, args.only, slow=args.slow).problems
    for p in problems:
        print(f"docs-check: {p}", file=sys.stderr)
    print(f"docs-check: {'wrote' if args.write else 'checked'}; {len(problems)} disagreement(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
