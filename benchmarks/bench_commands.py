"""Command times (``make bench``): generate, simulate fig5, reidentify, and the fig5 C loop.

Each command runs ``--reps`` times (default :data:`REPS`) as a user runs it (a fresh ``pamgen``
process, warm caches after one untimed run); printed are the smallest wall time and the
smallest CPU time (user + system of the process and its children: the plotting process, the
compiler, reidentify's worker).  On a shared machine the wall time is not the code's: the load
average is printed with the figures, and for a single-process command on an idle machine the
wall time is about the CPU time.  ``pamgen reidentify data/example_rig`` is what ``make
reidentify`` runs.  The commands run byte-compiled (``PYTHONDONTWRITEBYTECODE`` is removed from
their environment: with it every command compiles pamgen's modules again).

The fig5 C loop: ``pam_sim_run`` (:meth:`pamgen.sim.simulate.SimInputs.run`) over the 6 s
scenario, in this process, ``LOOP_REPS`` times; the real-time factor is 6 s over the best wall
time and over the best CPU time of the calling thread in the C call (the same loop, without the
time other processes took from it).

``--json FILE`` writes the figures (tools/docs_sources.py, source ``commands``).

Usage: ``.venv/bin/python -m benchmarks.bench_commands [--reps N] [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pamgen.sim import simulate as sm
from pamgen.sim.scenario import load_scenario

REPS = 5
LOOP_REPS = 20
ROOT = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _time(cmd: list[str], reps: int = REPS) -> tuple[float, float]:
    """Best wall and CPU time of ``cmd`` over ``reps`` runs (after one untimed run)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT, env=env)
    walls, cpus = [], []
    for _ in range(reps):
        c0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT, env=env)
        walls.append(time.perf_counter() - t0)
        cpus.append(_children_cpu() - c0)
    return min(walls), min(cpus)


def loop_factor() -> tuple[float, float]:
    """Real-time factor of the fig5 C loop: by best wall time and by best thread CPU time.

    Returns
    -------
    tuple of float
        The simulated time over the best wall time and over the best thread CPU time.
    """
    sc = load_scenario("fig5")
    si = sm.sim_inputs(sc)
    walls, cpus = [], []
    for _ in range(LOOP_REPS):
        rec, _ = si.run()
        walls.append(rec.wall_time_s)  # the C call alone
        cpus.append(rec.cpu_time_s)
    return sc.duration_s / min(walls), sc.duration_s / min(cpus)


def main(argv: list[str] | None = None) -> int:
    """Time the commands and the loop; print them, and write them with ``--json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=REPS, help="timed runs per command")
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)
    pamgen = str(Path(sys.executable).with_name("pamgen"))
    load = os.getloadavg()[0]
    print(f"load average {load:.1f} on {os.cpu_count()} cores (best of {args.reps})")
    report: dict[str, object] = {"load_average": load, "cores": os.cpu_count(), "reps": args.reps}
    times: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        rows = [
            ("generate", "pamgen generate", [pamgen, "generate", "--out", f"{tmp}/gen", "--force"],
             1.0),
            ("simulate_no_plots", "pamgen simulate fig5 --no-plots",
             [pamgen, "simulate", "fig5", "--no-plots", "--out", f"{tmp}/s", "-q"], 0.5),
            ("simulate", "pamgen simulate fig5",
             [pamgen, "simulate", "fig5", "--out", f"{tmp}/p", "-q"], 1.5),
            ("reidentify", "pamgen reidentify data/example_rig",
             [pamgen, "reidentify", "data/example_rig", "--out", f"{tmp}/r"], 5.0),
        ]  # fmt: skip
        for key, name, cmd, aim in rows:
            wall, cpu = _time(cmd, args.reps)
            times[key] = {"wall_s": wall, "cpu_s": cpu}
            print(f"{name:34s} wall {wall:5.2f} s  CPU {cpu:5.2f} s  (aim {aim} s)")
        shutil.rmtree(tmp, ignore_errors=True)
    by_wall, by_cpu = loop_factor()
    print(
        f"fig5 C loop real-time factor       {by_wall:5.0f} (best wall)  {by_cpu:5.0f} "
        "(best thread CPU)  (aim 1000)"
    )
    report["commands"] = times
    report["loop"] = {
        "realtime_factor_wall": by_wall,
        "realtime_factor_cpu": by_cpu,
        "wall_s": load_scenario("fig5").duration_s / by_wall,
    }
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
