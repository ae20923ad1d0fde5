"""Simulate a closed-loop scenario: the generated C controller against the truth plant.

SCENARIO is a name under scenarios/ (fig5, fig6, fig5_mismatch, realistic) or a path to a
scenario TOML; its [truth] selects the truth plant (consistent or independent) and its effects.
Every run (control on, and off where the scenario asks for it) is simulated with --seeds noise
seeds and once without pressure noise; the printed errors are the scenario seed's, the median
and the max over the seeds, and the noise-free run's.  Writes a CSV of every signal and PNG
plots laid out like the paper's figures (the scenario seed's run) plus metrics.json into --out.
"""

from __future__ import annotations

import argparse

from pamgen.cli.options import add_build_dir
from pamgen.core.progress import Progress
from pamgen.sim.defaults import DEFAULT_SEEDS
from pamgen.sim.plot_worker import PlotWorker

HELP = "simulate a scenario (fig5, fig6, fig5_mismatch, realistic) with the generated C in the loop"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen simulate``."""
    p.add_argument("scenario", metavar="SCENARIO", help="scenario name or TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_build_dir(p)
    p.add_argument(
        "--seeds",
        type=int,
        default=DEFAULT_SEEDS,
        metavar="N",
        help=f"noise seeds per run: the scenario's seed and the next N-1 (default {DEFAULT_SEEDS})",
    )
    p.add_argument(
        "--no-plots", action="store_true", help="write the CSV files and metrics.json only"
    )


#: (key, label, unit factor, unit) of the printed table
_TABLE = (
    ("max_error_m", "whole-run max |e|", 1e3, "mm"),
    ("max_dynamic_error_m", "dynamic max |e| (moving)", 1e3, "mm"),
    ("static_error_m", "static max |e| (last 1 s)", 1e6, "um"),
    ("rms_error_m", "rms e", 1e3, "mm"),
    ("fdis_final_N", "F_dis final", 1.0, "N"),
)


def format_report(rep: dict[str, object]) -> str:
    """The printed summary: per run, the scenario seed, median and max over seeds, noise-free."""
    lines = [f"{rep['scenario']} (truth: {rep['truth_model']})"]
    runs = rep["runs"]
    assert isinstance(runs, dict)
    for name, m in runs.items():
        seeds = m["seeds"]
        lines.append(
            f"  run {name}: seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), diverged "
            f"{m['over_seeds']['max']['diverged']}, unsettled (static > 1 mm) "
            f"{m['over_seeds']['max']['unsettled']}, supervision alarms "
            f"{m['over_seeds']['max']['alarmed']}, realtime factor {m['realtime_factor']:.0f}"
        )
        lines.append(
            f"    {'':28s}{'seed ' + str(seeds[0]):>12s}{'median':>12s}{'max':>12s}"
            f"{'noise-free':>12s}"
        )
        for key, label, f, unit in _TABLE:
            vals = (m[key], m["over_seeds"]["median"][key], m["over_seeds"]["max"][key])
            vals += (m["noise_free"][key],)
            lines.append(
                f"    {label + ' [' + unit + ']':28s}" + "".join(f"{v * f:12.4g}" for v in vals)
            )
    if "peak_error_ratio_on_off" in rep:
        lines.append(f"  peak error on/off = {rep['peak_error_ratio_on_off']:.4g}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen simulate``."""
    # first: the plotting process's Python start and Matplotlib import are the command's
    # critical path; they run while this process imports NumPy, checks and simulates
    worker = PlotWorker(not args.no_plots)
    # here, after the worker started: NumPy and CasADi load (one OpenBLAS thread, cli.main)
    from pamgen.sim.simulate_scenario import simulate, simulate_steps

    with worker, Progress("simulate", simulate_steps(args.scenario, args.seeds), args.quiet) as bar:
        rep = simulate(
            args.scenario, args.out, args.seeds, bar.step, plots=not args.no_plots, worker=worker
        )
    print(format_report(rep))
    print(f"wrote {args.out}")
    return 0
