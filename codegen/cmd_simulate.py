"""Simulate a closed-loop scenario: the generated C controller against the truth plant.

SCENARIO is a name under scenarios/ (fig5, fig6, fig5_mismatch) or a path to a scenario TOML.
Writes, per run (control on, and off where the scenario asks for it), a CSV of every signal,
and PNG plots laid out like the paper's figures plus metrics.json into --out.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pamgen.cli_options import add_build_dir
from pamgen.progress import Progress, StepFn, noop
from pamgen.scenario import load_scenario

HELP = "simulate a scenario (fig5, fig6, fig5_mismatch) with the generated C in the loop"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen simulate``."""
    p.add_argument("scenario", metavar="SCENARIO", help="scenario name or TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_build_dir(p)


def simulate(scenario: str, out_dir: str | Path, step: StepFn = noop) -> dict[str, object]:
    """Run every run of a scenario and write CSV, PNG and metrics.json.

    Parameters
    ----------
    scenario : str
        Name or path.
    out_dir : str or Path
        Output directory (created).
    step : callable, optional
        Progress callback, called once per run and once for the plots.

    Returns
    -------
    dict
        The metrics written to ``metrics.json``: those of the "on" run at the top level, each
        run's under its name, and for on/off scenarios ``peak_error_ratio_on_off``.
    """
    from pamgen.sim_report import metrics, plot_disturbance, plot_tracking, write_csv
    from pamgen.simulate import run_c

    sc = load_scenario(scenario)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    truth = sc.truth_params()
    ts = truth.controller.sample_period_s
    results, all_metrics = {}, {}
    for run in sc.runs:
        step(f"closed loop, control {run}")
        res = run_c(sc, control_on=(run == "on"))
        results[run] = res
        all_metrics[run] = metrics(res, ts, sc.duration_s)
        write_csv(res, out / f"{sc.name}_{run}.csv")
    report: dict[str, object] = dict(all_metrics.get("on", next(iter(all_metrics.values()))))
    report.update({"scenario": sc.name, "description": sc.description, "runs": all_metrics})
    step("plots")
    if "on" in results:
        plot_tracking(
            results["on"],
            out / f"{sc.name}.png",
            f"{sc.name}: {sc.description}",
            truth.gas.ambient_pressure_Pa,
        )
    if {"on", "off"} <= set(results):
        plot_disturbance(
            results["off"],
            results["on"],
            out / f"{sc.name}_disturbance.png",
            f"{sc.name}: {sc.description}",
        )
        report["peak_error_ratio_on_off"] = (
            all_metrics["on"]["max_error_m"] / all_metrics["off"]["max_error_m"]
        )
    (out / "metrics.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    return report


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen simulate``."""
    with Progress("simulate", len(load_scenario(args.scenario).runs) + 1, args.quiet) as bar:
        rep = simulate(args.scenario, args.out, bar.step)
    keys = (
        "max_dynamic_error_m",
        "static_error_m",
        "rms_error_m",
        "fdis_final_N",
        "valve_saturated_fraction",
        "realtime_factor",
    )
    print(f"{rep['scenario']}: " + ", ".join(f"{k} = {rep[k]:.4g}" for k in keys))
    if "peak_error_ratio_on_off" in rep:
        print(f"peak error on/off = {rep['peak_error_ratio_on_off']:.4g}")
    print(f"wrote {args.out}")
    return 0
