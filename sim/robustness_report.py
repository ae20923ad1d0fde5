"""Outputs of ``pamgen robustness``: summary, per-plant CSV, plots, replayable failing plants."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.model.move_check import ENVELOPE_CLASSES
from pamgen.sim.report import plot_tracking
from pamgen.sim.rig.params import build_rig
from pamgen.sim.rig_loop import pressure_noise
from pamgen.sim.robustness import RobustnessRun, plant_effects, summarise
from pamgen.sim.scenario import Scenario

#: dots per inch of the PNGs (the README shows the histogram)
DPI = 160


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest repr: parses back to the same double
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {v!r}")


def plant_scenario_text(
    sc: Scenario,
    name: str,
    description: str,
    truth: dict[str, Any],
    effects: dict[str, Any],
    outside: bool = False,
) -> str:
    """A complete scenario file: ``pamgen simulate`` on it replays the plant exactly.

    Parameters
    ----------
    sc : Scenario
        The scenario the plant was drawn in (move, duration, controller mismatch).
    name, description : str
        Of the new scenario.
    truth : dict
        Base ``[truth]`` keys (``seed`` is the plant's noise seed).
    effects : dict
        Every effect table, every key (the drawn factors in ``scale``).
    outside : bool
        The plant is outside the rig's envelope: the file says so (``outside_envelope``), so
        that ``pamgen simulate`` replays it instead of refusing it.

    Returns
    -------
    str
        TOML text.
    """
    lines = [
        f"# {description}",
        "# Written by pamgen robustness; `pamgen simulate` on this file replays the plant",
        "# (its run with the seed below is the robustness run, sample for sample).",
        "[scenario]",
        f"name = {_toml_value(name)}",
        f"description = {_toml_value(description)}",
        f"params = {_toml_value(str(sc.params_path))}",
        f"duration_s = {_toml_value(sc.duration_s)}",
        f"runs = {_toml_value(list(sc.runs))}",
        *(["outside_envelope = true"] if outside else []),
        "",
        "[move]",
        *(
            f"{k} = {_toml_value([[float(a), float(b)] for a, b in v])}"
            if k == "retarget"
            else f"{k} = {_toml_value(float(v))}"
            for k, v in sc.move.items()
        ),
        "",
        "[truth]",
        'model = "independent"',
    ]
    for k in ("spool_tau_s", "encoder_resolution_m", "pressure_noise_Pa", "seed"):
        lines.append(f"{k} = {_toml_value(truth[k])}")
    if truth.get("mass_step_time_s") is not None:
        lines.append(f"mass_step_time_s = {_toml_value(float(truth['mass_step_time_s']))}")
        lines.append(f"mass_step_kg = {_toml_value(float(truth['mass_step_kg']))}")
    for table, keys in effects.items():
        lines += ["", f"[truth.{table}]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in keys.items()]
    lines += ["", "[controller_mismatch]"]
    lines += [f"{k} = {_toml_value(float(v))}" for k, v in sc.mismatch.items()]
    return "\n".join(lines) + "\n"


def write_failing(run: RobustnessRun, out: Path) -> list[Path]:
    """One scenario file per plant that did not pass, in ``out/failing/``."""
    paths = []
    d = out / "failing"
    for r in run.rows:
        if r["passed"]:
            continue
        d.mkdir(parents=True, exist_ok=True)
        factors = np.array([r[f"f_{k}"] for k in run.context.effects["scale"]])
        eff = plant_effects(run.context.effects, factors)
        name = f"{run.scenario.name}_plant{r['plant']:04d}"
        why = r["envelope_class"] if r["feasible"] else "inside the envelope"
        why = why if r["feasible"] else f"outside the envelope: {why}"
        desc = (
            f"{run.scenario.name} robustness plant {r['plant']} (draw seed {run.seed}), {why}: "
            f"dynamic {r['dynamic_error_m'] * 1e3:.3g} mm, "
            f"static {r['static_error_m'] * 1e6:.3g} um"
        )
        truth = {**run.context.truth, "seed": r["noise_seed"]}
        p = d / f"{name}.toml"
        p.write_text(plant_scenario_text(run.scenario, name, desc, truth, eff, not r["feasible"]))
        paths.append(p)
    return paths


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """One row per plant."""
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot_histogram(run: RobustnessRun, path: Path) -> None:
    """Histograms of the dynamic and static error, stacked by envelope class."""
    # deferred: importing it at the top would load Matplotlib with this module
    import matplotlib

    matplotlib.use("Agg")
    # deferred: importing it at the top would load Matplotlib with this module
    import matplotlib.pyplot as plt

    rows = [r for r in run.rows if not r["left_domain"]]
    fig, ax = plt.subplots(1, 2, figsize=(9.0, 3.6))
    b = run.context.bounds
    for a, key, f, unit, bound in (
        (ax[0], "dynamic_error_m", 1e3, "mm", b["dynamic_m"]),
        (ax[1], "static_error_m", 1e6, "um", b["static_m"]),
    ):
        vals = [
            np.array([r[key] * f for r in rows if r["envelope_class"] == cls])
            for cls in ENVELOPE_CLASSES
        ]
        hi = max([v.max() for v in vals if v.size] + [bound * f])
        bins = np.linspace(0.0, hi * 1.02, 40)
        a.hist(
            vals,
            bins=bins,
            stacked=True,
            label=list(ENVELOPE_CLASSES),
            color=["tab:blue", "tab:green", "tab:orange", "tab:red"],
        )
        a.axvline(bound * f, color="k", ls="--", lw=1, label=f"bound {bound * f:g} {unit}")
        a.set_xlabel(f"{key.replace('_m', '').replace('_', ' ')} [{unit}]")
        a.set_ylabel("plants")
        a.grid(True, alpha=0.3)
    ax[0].legend(loc="best", fontsize=8)
    s = summarise(run)
    held = s["pass_fraction_supply_holds"]
    fig.suptitle(
        f"{run.scenario.name}: {s['n']} plants, {s['infeasible']} outside the envelope "
        f"({s['envelope_classes'][ENVELOPE_CLASSES[-1]]['plants']} beyond the supply), "
        + (f"pass {100 * held:.1f} % where the supply holds, " if held is not None else "")
        + f"{s['diverged']} diverged, pass {100 * s['pass_fraction']:.1f} %"
        + (
            f" ({100 * s['pass_fraction_feasible']:.1f} % inside)"
            if s["pass_fraction_feasible"] is not None
            else ""
        ),
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_worst(run: RobustnessRun, out: Path) -> list[Path]:
    """Re-run the worst plant by dynamic and by static error and plot them (Fig. 5 layout)."""
    ctx = run.context
    done = [r for r in run.rows if not r["left_domain"]] or run.rows
    paths = []
    for key, tag in (("dynamic_error_m", "dynamic"), ("static_error_m", "static")):
        r = max(done, key=lambda row: row[key] if math.isfinite(row[key]) else math.inf)
        factors = np.array([r[f"f_{k}"] for k in ctx.effects["scale"]])
        rig = build_rig(ctx.rig_file, ctx.truth, plant_effects(ctx.effects, factors))
        res = ctx.runner.run(
            rig, pressure_noise(ctx.runner.n_steps, ctx.truth["pressure_noise_Pa"], r["noise_seed"])
        )
        p = out / f"worst_{tag}.png"
        title = (
            f"{run.scenario.name} plant {r['plant']} (worst {tag}): dynamic "
            f"{r['dynamic_error_m'] * 1e3:.3g} mm, static {r['static_error_m'] * 1e6:.3g} um"
            f"{'' if r['feasible'] else ', outside the envelope'}"
        )
        plot_tracking(res, p, title, ctx.rig_file["gas"]["ambient_pressure_Pa"])
        paths.append(p)
    return paths


def write_outputs(run: RobustnessRun, out_dir: str | Path) -> dict[str, Any]:
    """Write summary.json, plants.csv, histogram.png, worst_*.png and failing/*.toml.

    Returns
    -------
    dict
        The summary (also in ``summary.json``), with ``failing_files`` (count).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(run)
    failing = write_failing(run, out)
    summary["failing_files"] = len(failing)
    write_csv(run.rows, out / "plants.csv")
    plot_histogram(run, out / "histogram.png")
    plot_worst(run, out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return summary
