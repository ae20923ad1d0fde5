"""Wall and CPU time of ``reidentify`` on the bundled datasets (issue 16: <= 10 s imperfect).

Runs :func:`pamgen.reidentify.reidentify` in-process twice per dataset (the second run has warm
build caches, as a user's repeated run) and prints the stage times, the total wall time and
the CPU time (this process and its children: the compiler).  The machine's load average is
printed too: on a shared machine the wall time is not the code's.

Usage: ``.venv/bin/python -m benchmarks.bench_reidentify``
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from pamgen.reidentify import reidentify
from pamgen.resources import example_data_dir


def _cpu() -> float:
    """CPU time of this process and its finished children (the compiler), s."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def main() -> int:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("example_rig", "imperfect_rig"):
            for k in (1, 2):
                c0, t0 = _cpu(), time.perf_counter()
                res = reidentify(example_data_dir(name), Path(tmp) / f"{name}{k}")
                wall, cpu = time.perf_counter() - t0, _cpu() - c0
                stages = ", ".join(f"{s} {t:.2f}" for s, t in res.stages)
                print(f"{name} run {k}: wall {wall:.2f} s, CPU {cpu:.2f} s ({stages})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
