"""Simulate a scenario and write its outputs: CSV per run, paper-style PNGs, metrics.json.

``pamgen simulate``'s library (:func:`simulate`): every run of the scenario (outer loop on, and
off where the scenario asks for it) with several noise seeds and once without pressure noise,
through :class:`pamgen.sim.runs.ScenarioRunner`; the figures are drawn by a
:class:`~pamgen.sim.plot_worker.PlotWorker` process while the runs go on.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pamgen.core.errors import InputError
from pamgen.core.progress import StepFn, noop
from pamgen.model.parameters import RigParams
from pamgen.sim.defaults import DEFAULT_SEEDS
from pamgen.sim.plot_worker import PlotWorker
from pamgen.sim.plots import DPI
from pamgen.sim.report import metrics, seed_summary, write_csv
from pamgen.sim.runs import ScenarioRunner
from pamgen.sim.scenario import Scenario, ScenarioError, load_scenario
from pamgen.sim.scenario_envelope import envelope_violations, simulated_rig


def simulate(
    scenario: str,
    out_dir: str | Path,
    n_seeds: int = DEFAULT_SEEDS,
    step: StepFn = noop,
    plots: bool = True,
    worker: PlotWorker | None = None,
) -> dict[str, object]:
    """Run every run of a scenario and write CSV, PNG and metrics.json.

    Each run (outer loop on, and off where the scenario asks) is simulated with ``n_seeds``
    noise seeds (the scenario's ``truth.seed`` and the following ones) and once without
    pressure noise.  The CSV and plots show the scenario's own seed, which ``truth.seed``
    reproduces exactly.

    Parameters
    ----------
    scenario : str
        Name or path.
    out_dir : str or Path
        Output directory (created).
    n_seeds : int
        Noise seeds per run (>= 1).
    step : callable, optional
        Progress callback, called :func:`simulate_steps` times.
    plots : bool
        Write the PNG figures (the slowest part: Matplotlib).
    worker : PlotWorker, optional
        The plotting process to draw them, started by the caller (:func:`run` starts it
        before anything else, so that it imports Matplotlib while the parent imports and
        simulates); by default one is started here.  ``simulate`` gives it its jobs or
        stops it.

    Returns
    -------
    dict
        The metrics written to ``metrics.json``: those of the "on" run with the scenario's
        seed at the top level; ``over_seeds`` (median and max over the seeds) and
        ``noise_free``; each run's under ``runs``; for on/off scenarios
        ``peak_error_ratio_on_off``.

    Raises
    ------
    InputError
        For ``n_seeds`` < 1.
    """
    if n_seeds < 1:
        raise InputError(f"--seeds must be >= 1, got {n_seeds}")
    # the plotting process imports Matplotlib while the scenario is checked and simulated
    with worker if worker is not None else PlotWorker(plots) as worker:
        sc = load_scenario(scenario)
        bad = envelope_violations(sc.move, simulated_rig(sc))
        if bad and not sc.outside_envelope:
            raise ScenarioError(scenario, bad)
        for v in bad:  # allowed by the scenario: say so
            print(f"warning: {v} (scenario.outside_envelope = true)", file=sys.stderr)
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        report = _run_and_report(sc, out, n_seeds, step, plots, worker)
    (out / "metrics.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    return report


def _run_and_report(
    sc: Scenario, out: Path, n_seeds: int, step: StepFn, plots: bool, worker: PlotWorker
) -> dict[str, object]:
    """The runs, CSVs and figures of :func:`simulate`; returns its metrics."""
    truth = sc.truth_params()
    ts = truth.controller.sample_period_s
    runner = ScenarioRunner(sc)
    seeds = [sc.truth["seed"] + i for i in range(n_seeds)]
    results, all_metrics = {}, {}
    for run in sc.runs:
        on = run == "on"
        per_seed = []
        for s in seeds:
            step(f"control {run}, seed {s}")
            res = runner.run(control_on=on, seed=s)
            per_seed.append(metrics(res, ts, sc.duration_s))
            if s == seeds[0]:
                results[run] = res
                write_csv(res, out / f"{sc.name}_{run}.csv")
        step(f"control {run}, noise-free")
        quiet = metrics(runner.run(control_on=on, noise=False), ts, sc.duration_s)
        all_metrics[run] = {
            **per_seed[0],
            "seeds": seeds,
            "over_seeds": seed_summary(per_seed),
            "noise_free": quiet,
        }
    report: dict[str, object] = dict(all_metrics.get("on", next(iter(all_metrics.values()))))
    report.update(
        {
            "scenario": sc.name,
            "description": sc.description,
            "truth_model": sc.truth["model"],
            "runs": all_metrics,
        }
    )
    step("plots")
    jobs: list[tuple[str, tuple[object, ...]]] = []
    title = f"{sc.name}: {sc.description} (noise seed {seeds[0]} of {seeds[0]}..{seeds[-1]})"
    if plots and "on" in results:
        jobs.append(
            (
                "plot_tracking",
                (results["on"], out / f"{sc.name}.png", title, truth.gas.ambient_pressure_Pa),
            )
        )
    if {"on", "off"} <= set(results):
        if plots:
            jobs.append(
                (
                    "plot_disturbance",
                    (
                        results["off"],
                        results["on"],
                        out / f"{sc.name}_disturbance.png",
                        title,
                        DPI,
                        _true_disturbance_N(sc, truth),
                    ),
                )
            )
        report["peak_error_ratio_on_off"] = (
            all_metrics["on"]["max_error_m"] / all_metrics["off"]["max_error_m"]
        )
    if plots:
        worker.draw(jobs)
    return report


def _true_disturbance_N(sc: Scenario, truth: RigParams) -> float | None:
    """The force error a load step causes the controller: -(m_after - m_model) g, N."""
    m_after = sc.truth.get("mass_step_kg")
    if m_after is None:
        return None
    return -(float(m_after) - sc.controller_params().load.mass_kg) * truth.load.gravity_m_per_s2


def simulate_steps(scenario: str, n_seeds: int = DEFAULT_SEEDS) -> int:
    """Progress steps of :func:`simulate`: per run, each seed and the noise-free run; the plots."""
    return len(load_scenario(scenario).runs) * (max(n_seeds, 1) + 1) + 1
