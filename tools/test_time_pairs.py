"""The test suite's time at two commits, measured on the same tests, file by file and interleaved.

``make test``'s wall time on a shared 2-core machine varies between runs by far more than a
few per cent (48 s to 97 s for one commit in one afternoon), so two medians of three taken
minutes apart cannot resolve a 5 % difference.  This tool compares two checkouts (each a
worktree with its own ``.venv``) on the tests both have, matched by file name and test id
(tests move between folders), and cancels slow drifts by interleaving: for each test file it
runs that file's matched tests at one commit and then at the other, serially
(``-p no:xdist``), alternating which commit goes first, and takes each run's wall time and
CPU time (user + system, of the pytest process and its children).  A round's figure is the sum
over the files; the result is the median over the rounds.

Usage::

    .venv/bin/python -m tools.test_time_pairs /tmp/before /tmp/after --rounds 3

Exit code 0; it prints per round the totals and the ratios after/before, then the medians.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

#: a pytest plugin that keeps only the test ids listed in the file $PAMGEN_SELECT_FILE (ids may
#: hold spaces, which the command line would split)
PLUGIN = """
import os
def pytest_collection_modifyitems(config, items):
    keep = set(open(os.environ["PAMGEN_SELECT_FILE"]).read().splitlines())
    chosen = [i for i in items if i.nodeid in keep]
    dropped = [i for i in items if i.nodeid not in keep]
    items[:] = chosen
    config.hook.pytest_deselected(items=dropped)
"""


@dataclass(frozen=True)
class Run:
    """One file's matched tests at one commit."""

    wall_s: float
    cpu_s: float
    summary: str


def collect(tree: Path) -> dict[str, str]:
    """Test ids of the checkout ``tree``, keyed by file name and id (the folder dropped)."""
    res = subprocess.run(
        [str(tree / ".venv/bin/python"), "-m", "pytest", "--collect-only", "-q"]
        + ["-p", "no:cacheprovider"],
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
    )
    ids = [ln.strip() for ln in res.stdout.splitlines() if "::" in ln]
    return {f"{Path(i.split('::')[0]).name}::{i.split('::', 1)[1]}": i for i in ids}


def run_file(tree: Path, ids: list[str], plugin_dir: Path) -> Run:
    """Run ``ids`` (one test file's) in ``tree`` serially; its wall and CPU time."""
    select = plugin_dir / "select.txt"
    select.write_text("\n".join(ids) + "\n")
    env = dict(os.environ, PYTHONPATH=str(plugin_dir), PAMGEN_SELECT_FILE=str(select))
    files = sorted({i.split("::")[0] for i in ids})
    before, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    res = subprocess.run(
        [str(tree / ".venv/bin/python"), "-m", "pytest", "-q", "-p", "no:xdist"]
        + ["-p", "no:cacheprovider", "-p", "pamgen_select", *files],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall, after = time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    lines = res.stdout.strip().splitlines()
    return Run(wall, cpu, lines[-1] if lines else res.stderr[-300:])


def main(argv: list[str] | None = None) -> int:
    """Command line: two checkouts, the number of rounds."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path, help="worktree (with .venv) of the earlier commit")
    ap.add_argument("after", type=Path, help="checkout of the later commit")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    ids = {k: collect(t) for k, t in trees.items()}
    common = sorted(set(ids["before"]) & set(ids["after"]))
    by_file: dict[str, list[str]] = collections.defaultdict(list)
    for k in common:
        by_file[k.split("::")[0]].append(k)
    print(
        f"{len(common)} tests in both ({len(ids['before'])} before, {len(ids['after'])} after), "
        f"{len(by_file)} files"
    )
    ratios: dict[str, list[float]] = {"wall": [], "cpu": []}
    with tempfile.TemporaryDirectory() as d:
        plugin_dir = Path(d)
        (plugin_dir / "pamgen_select.py").write_text(PLUGIN)
        for r in range(args.rounds):
            total: collections.Counter[str] = collections.Counter()
            for n, (name, keys) in enumerate(sorted(by_file.items())):
                order = ["before", "after"] if (n + r) % 2 == 0 else ["after", "before"]
                for side in order:
                    run = run_file(trees[side], [ids[side][k] for k in keys], plugin_dir)
                    if "failed" in run.summary or "error" in run.summary:
                        print(f"  {name} ({side}): {run.summary}", file=sys.stderr)
                    total[f"{side}.wall"] += run.wall_s
                    total[f"{side}.cpu"] += run.cpu_s
            for what in ("wall", "cpu"):
                ratios[what].append(total[f"after.{what}"] / total[f"before.{what}"])
            print(
                f"round {r + 1}: before wall {total['before.wall']:.1f} s cpu "
                f"{total['before.cpu']:.1f} s, after wall {total['after.wall']:.1f} s cpu "
                f"{total['after.cpu']:.1f} s; ratio wall {ratios['wall'][-1]:.3f} "
                f"cpu {ratios['cpu'][-1]:.3f}"
            )
    print(
        f"median over {args.rounds} rounds: wall ratio {statistics.median(ratios['wall']):.3f}, "
        f"cpu ratio {statistics.median(ratios['cpu']):.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
