"""The identification chain end to end, in simulation: from a wrong parameter file to fig5.

:func:`run_chain` starts from a parameter file drawn 10-30 % off the true rig
(:func:`draw_start_params`), and runs what a commissioning engineer runs on a real rig:

1. ``pamgen generate`` and ``pamgen experiments`` of that file;
2. the experiment C built for the host, driving the independent plant (``sim/rig``) with the
   effects of a scenario (``realistic`` by default) through the simulated board
   (:mod:`pamgen.sim.experiments_run`): the log;
3. ``pamgen log2data``: the data directory; ``pamgen identify`` (the start file as base);
4. ``pamgen generate`` of the identified file and fig5 against the same plant.

The result holds the identified values against the plant's true ones, the fig5 metrics and the
time of every stage.  ``tests/identify/test_experiments_chain.py`` runs a short schedule,
``benchmarks/bench_experiments.py`` the full one over several draws.
"""

from __future__ import annotations

import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.codegen.experiments import write_experiments
from pamgen.codegen.generate import generate
from pamgen.identify.io import IdentificationWarning
from pamgen.identify.log2data import log_to_data
from pamgen.identify.reidentify_checks import FIG5_BOUNDS
from pamgen.identify.reidentify_scenario import two_rig_scenario
from pamgen.identify.write import identify_to_file
from pamgen.model.muscle import polynomial
from pamgen.model.param_io import load_params, params_from_dict, params_to_dict
from pamgen.model.param_write import dump_params
from pamgen.sim.experiments_run import ExperimentRun, build_host, run_experiments
from pamgen.sim.report import metrics
from pamgen.sim.rig_loop import rig_vector, run_closed_loop

#: the identified quantities the start file gets wrong, and how (a factor on each)
DRAWN = (
    ("muscle", "area_coeffs"),
    ("muscle", "volume_coeffs"),
    ("valve", "area_gain_m2_per_V"),
    ("valve", "zero_shift_V"),
    ("valve", "deadzone_halfwidth_V"),
    ("load", "coulomb_friction_N"),
    ("load", "viscous_friction_Ns_per_m"),
)


def draw_start_params(
    truth_path: str | Path, seed: int, lo: float = 0.10, hi: float = 0.30
) -> tuple[str, dict[str, float]]:
    """A parameter file whose identified quantities are 10-30 % off the truth (seeded).

    Each quantity of :data:`DRAWN` is multiplied by 1 + s u, u uniform in [lo, hi], s a random
    sign (a polynomial as a whole); the safe voltage follows the zero.  Everything else (gas,
    load, controller design) is the truth's: those are not what the experiments identify.

    Returns
    -------
    tuple
        (TOML text, ``{"section.key": factor}``).
    """
    rng = np.random.default_rng(seed)
    d = params_to_dict(load_params(truth_path))
    factors = {}
    for sec, key in DRAWN:
        f = 1.0 + float(rng.choice([-1.0, 1.0]) * rng.uniform(lo, hi))
        factors[f"{sec}.{key}"] = f
        v = d[sec][key]
        d[sec][key] = [x * f for x in v] if isinstance(v, list | tuple) else v * f
    d["valve"]["safe_voltage_V"] = d["valve"]["zero_shift_V"]
    text = dump_params(
        params_from_dict(d, "drawn"),
        f"start parameter file: {truth_path} with "
        f"the identified quantities drawn 10-30 % off (seed {seed})",
    )
    return text, factors


@dataclass
class ChainResult:
    """What the chain measured.

    Attributes
    ----------
    factors : dict
        The start file's errors (factors on the truth).
    run : ExperimentRun
        The simulated experiments (log, summary).
    errors : dict
        Identified against true: relative errors (A, V over the range, c, f_c, alpha, the
        valve's leakage) and absolute ones (u_0, h in V, offset in Pa, f_v in N s/m, b, the
        sensor's lag in s).
    fig5 : dict
        Metrics of the identified controller against the plant (:func:`pamgen.sim.report.metrics`).
    times : dict
        Wall time of each stage, s.
    notes : list of str
        Warnings of log2data and identify.
    """

    factors: dict[str, float]
    run: ExperimentRun
    errors: dict[str, float] = field(default_factory=dict)
    fig5: dict[str, float] = field(default_factory=dict)
    times: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    identified: dict[str, Any] = field(default_factory=dict)

    def fig5_ok(self) -> bool:
        """fig5 within the bounds of the re-identification check (1 mm, 10 um, no fault)."""
        return (
            all(self.fig5[k] <= b for k, b in FIG5_BOUNDS.items()) and not self.fig5["fault_steps"]
        )


def _rel_poly(a: list[float], b: list[float], lo: float, hi: float) -> float:
    z = np.linspace(lo, hi, 60)
    pa, pb = polynomial(a, z), polynomial(b, z)
    return float(np.max(np.abs(pa / pb - 1.0)))


def compare(identified: Path, truth: Path, effects: dict[str, Any]) -> dict[str, float]:
    """Errors of an identified file against the truth file and the plant's effects."""
    idf = tomllib.loads(identified.read_text(encoding="utf-8"))
    tru = tomllib.loads(truth.read_text(encoding="utf-8"))
    c = tru["controller"]
    lo, hi = c["z_min_m"], c["z_max_m"]
    e = {
        "area_rel": _rel_poly(idf["muscle"]["area_coeffs"], tru["muscle"]["area_coeffs"], lo, hi),
        "volume_rel": _rel_poly(
            idf["muscle"]["volume_coeffs"], tru["muscle"]["volume_coeffs"], lo, hi
        ),
        "zero_shift_V": idf["valve"]["zero_shift_V"] - tru["valve"]["zero_shift_V"],
        "deadzone_halfwidth_V": idf["valve"]["deadzone_halfwidth_V"]
        - tru["valve"]["deadzone_halfwidth_V"],
        "area_gain_rel": idf["valve"]["area_gain_m2_per_V"] / tru["valve"]["area_gain_m2_per_V"]
        - 1.0,
        "coulomb_rel": idf["load"]["coulomb_friction_N"] / tru["load"]["coulomb_friction_N"] - 1.0,
        "viscous_Ns_per_m": idf["load"]["viscous_friction_Ns_per_m"]
        - tru["load"]["viscous_friction_Ns_per_m"],
        "pressure_offset_Pa": idf["sensors"]["pressure_offset_Pa"] - effects["offset_Pa"],
        "hysteresis_rel": (idf["muscle"]["hysteresis_fraction"] / effects["hysteresis"] - 1.0)
        if effects["hysteresis"]
        else idf["muscle"]["hysteresis_fraction"],
    }
    if effects["flow"] == "iso6358":
        e["critical_ratio"] = idf["valve"]["critical_ratio"] - effects["critical_ratio"]
    return e


def run_chain(
    work: str | Path,
    truth_path: str | Path,
    seed: int,
    experiments_file: str | Path | None = None,
    scenario: str = "realistic",
    log_only: bool = False,
) -> ChainResult:
    """The whole chain (module docstring) in ``work``; see :class:`ChainResult`.

    Parameters
    ----------
    work : str or Path
        Working directory (created): every file of the chain stays there.
    truth_path : str or Path
        Parameter file of the plant.
    seed : int
        Seed of the start file's draw and of the experiments' noise.
    experiments_file : str or Path, optional
        Experiment file (default: every default).
    scenario : str
        Scenario whose ``[truth]`` effects the plant has.
    log_only : bool
        Stop after the experiments (their log and times: no identification, no fig5).
    """
    work, truth_path = Path(work), Path(truth_path)
    work.mkdir(parents=True, exist_ok=True)
    t: dict[str, float] = {}
    t0 = time.perf_counter()
    text, factors = draw_start_params(truth_path, seed)
    start = work / "start_params.toml"
    start.write_text(text, encoding="utf-8")
    generate(start, work / "generated_start", force=True)
    write_experiments(start, experiments_file, work / "experiments", force=True)
    exe = build_host(work / "generated_start", work / "experiments")
    t["generate, experiments, build"] = time.perf_counter() - t0
    sc = two_rig_scenario(scenario, truth_path, start)
    rig = rig_vector(sc)
    t0 = time.perf_counter()
    run = run_experiments(
        exe, rig, work / "log.bin", seed=seed, noise_Pa=sc.truth["pressure_noise_Pa"]
    )
    t["experiments (simulated)"] = time.perf_counter() - t0
    res = ChainResult(factors, run, times=t)
    if run.returncode != 0 or log_only:
        return res
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentificationWarning)
        log_to_data([run.log], work / "data", start, force=True)
        t["log2data"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        ident = identify_to_file(work / "data", work / "identified.toml", start)
        t["identify"] = time.perf_counter() - t0
    res.notes = [str(w.message) for w in caught]
    res.identified = {**ident.identified_values(), **ident.effect_values()}
    t0 = time.perf_counter()
    generate(work / "identified.toml", work / "generated", force=True)
    new = two_rig_scenario(scenario, truth_path, work / "identified.toml", name="fig5_identified")
    sim = run_closed_loop(new, generated_dir=work / "generated")
    res.fig5 = metrics(sim, new.controller_params().controller.sample_period_s, new.duration_s)
    t["generate, fig5"] = time.perf_counter() - t0
    eff = sc.truth.get("effects") or {}
    res.errors = compare(
        work / "identified.toml",
        truth_path,
        {
            "offset_Pa": eff.get("pressure_sensor", {}).get("offset_Pa", 0.0),
            "hysteresis": eff.get("hysteresis", {}).get("fraction", 0.0),
            "flow": eff.get("valve", {}).get("flow", "saint-venant"),
            "critical_ratio": eff.get("valve", {}).get("critical_ratio", 0.0),
        },
    )
    leak = eff.get("valve", {}).get("leak_area_m2", 0.0)
    if leak:
        res.errors["leak_rel"] = res.identified.get("effects.valve_leak_area_m2", 0.0) / leak - 1
    lag = eff.get("pressure_sensor", {}).get("tau_s", 0.0)
    if lag:
        res.errors["sensor_lag_s"] = res.identified.get("effects.pressure_sensor_lag_s", 0.0) - lag
    return res
