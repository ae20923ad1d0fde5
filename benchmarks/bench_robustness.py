"""make bench-robustness: pamgen robustness timing and the issue's robustness summaries.

1. 500 plants of fig5 on 2 workers (aim: <= 60 s), +-10 % on every factor, 3 % hysteresis
   (benchmarks/spread_fig5_hysteresis.toml); aims inside the envelope: >= 99 % within 2 mm
   dynamic / 20 um static, none diverged (outside ones included).
2. 500 plants of `realistic`, +-10 %; aims: p95 <= 0.3 mm dynamic, <= 5 um static.
3. Real-time factor of the C loop against the independent plant (effects off / realistic).

Writes each run's outputs (summary.json, plants.csv, PNGs) under build/bench/robustness/.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from pamgen.cli.robustness import format_summary
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, rig_vector
from pamgen.sim.robustness import load_spread, run_robustness
from pamgen.sim.robustness_report import write_outputs
from pamgen.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "build" / "bench" / "robustness"


def _case(name: str, scenario: str, spread: Path | None, n: int, workers: int) -> dict:
    t0 = time.perf_counter()
    run = run_robustness(
        scenario,
        n,
        spread=load_spread(spread) if spread else None,
        workers=workers,
        progress=sys.stderr.isatty(),
    )
    s = write_outputs(run, OUT / name)
    print(format_summary(s))
    print(f"  command total {time.perf_counter() - t0:.1f} s (incl. set-up and outputs)\n")
    return s


def realtime_factors() -> None:
    """Best of 5 runs of the 6 s fig5 loop against the independent plant."""
    for name in ("fig5", "realistic"):
        sc = load_scenario(name)
        runner, rig = LoopRunner.for_scenario(sc), rig_vector(sc)
        noise = pressure_noise(sc.n_steps, 200.0, 1)
        res = [runner.run(rig, noise) for _ in range(5)]
        best = min(r.wall_time_s for r in res)
        evals = res[0].col("rhs_evaluations")[-1] / sc.n_steps
        print(
            f"C loop vs independent plant, {name} ({sc.duration_s:g} s): {best * 1e3:.1f} ms, "
            f"real-time factor {sc.duration_s / best:.0f}, {evals:.1f} rhs evaluations/sample"
        )


def main(n: int = 500, workers: int = 2) -> None:
    """Run the cases and print their summaries."""
    realtime_factors()
    print()
    _case(
        "fig5_hysteresis", "fig5", ROOT / "benchmarks" / "spread_fig5_hysteresis.toml", n, workers
    )
    _case("realistic", "realistic", None, n, workers)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:]))
