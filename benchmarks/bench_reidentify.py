"""Wall and CPU time of ``reidentify`` on the bundled datasets, and what it reports.

Runs :func:`pamgen.identify.reidentify.reidentify` in-process ``--runs`` times per dataset (the
first run fills the build caches; the others are warm, as a user's repeated run) and prints, per
run, the stage times, the wall time and the CPU time (this process and its finished
children: the worker that draws the figures, its analysis child, the compiler), then the
best warm run.  The machine's load average is printed before every run: on a shared machine
the wall time is not the code's.  ``PAMGEN_NO_BACKGROUND=1`` runs every stage in this
process, one after the other (its CPU time is then the serial cost).

``--json FILE`` writes, per dataset, the held-out predictions, the closed-loop check of the old
and the new controller (deterministic: seeded) and the times (tools/docs_sources.py, source
``reidentify``).

Usage: ``.venv/bin/python -m benchmarks.bench_reidentify [--runs N] [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from pamgen.core.resources import example_data_dir
from pamgen.identify.reidentify import ReidentifyResult, reidentify

#: runs per dataset (the first one fills the caches)
RUNS = 4
DATASETS = ("example_rig", "imperfect_rig")


def _cpu() -> float:
    """CPU time of this process and its finished children, s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _summary(res: ReidentifyResult, times: list[tuple[float, float]]) -> dict[str, Any]:
    """What the docs quote of one dataset's runs (the last run's results)."""
    warm = times[1:] or times
    return {
        "holdout": {
            h.name: {"error": h.error, "bound": h.bound, "ok": h.ok, **h.values}
            for h in res.holdout
        },
        "fig5": res.fig5,
        "stages_s": dict(res.stages),
        "best_warm_wall_s": min(w for w, _ in warm),
        "best_warm_cpu_s": min(c for _, c in warm),
    }


def main(argv: list[str] | None = None) -> int:
    """Run, print, and write the summary (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=RUNS, help="runs per dataset (first one cold)")
    ap.add_argument("--json", type=Path, help="write the summary here")
    args = ap.parse_args(argv)
    print(f"{os.cpu_count()} cores")
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in DATASETS:
            times: list[tuple[float, float]] = []
            for k in range(1, args.runs + 1):
                load = os.getloadavg()[0]
                c0, t0 = _cpu(), time.perf_counter()
                res = reidentify(example_data_dir(name), Path(tmp) / f"{name}{k}")
                wall, cpu = time.perf_counter() - t0, _cpu() - c0
                times.append((wall, cpu))
                stages = ", ".join(f"{s} {t:.2f}" for s, t in res.stages)
                print(
                    f"{name} run {k} (load {load:.1f}): wall {wall:.2f} s, CPU {cpu:.2f} s "
                    f"({stages})"
                )
            report[name] = _summary(res, times)
            print(
                f"{name} best warm run: wall {report[name]['best_warm_wall_s']:.2f} s, "
                f"CPU {report[name]['best_warm_cpu_s']:.2f} s"
            )
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
