"""``pamgen robustness``: the nominal controller against many drawn truth plants.

Plant ``i`` is the scenario's independent plant (its ``[truth]`` effects, plus those of a
``--spread`` file) with the factors of :data:`FACTORS` multiplied by ``1 + U(-s, s)`` draws
(``s`` = 10 % by default; ``numpy.random.default_rng(seed)``, one row of draws per plant, so
the draws do not depend on the number of workers) and the pressure-noise seed
``truth.seed + i``.  The controller stays the scenario's.  Each plant runs the generated C loop
(:class:`pamgen.sim.rig_loop.LoopRunner`) in a process pool and is checked against the rig's
envelope, the one definition of :mod:`pamgen.model.envelope` (:func:`plant_envelope`).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.errors import InputError
from pamgen.core.progress import Progress
from pamgen.core.resources import cache_dir
from pamgen.core.toml_values import check_value
from pamgen.model.parameters import RigParams
from pamgen.sim.defaults import DEFAULT_BOUNDS  # re-exported
from pamgen.sim.report import metrics
from pamgen.sim.rig.effects import EffectError, validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig_loop import LoopRunner, pressure_noise
from pamgen.sim.scenario import Scenario, load_scenario

#: the drawn factors (keys of ``[truth.scale]``)
FACTORS: tuple[str, ...] = (
    "mass",
    "area",
    "volume",
    "valve_gain",
    "coulomb",
    "viscous",
    "deadzone",
)
DEFAULT_SPREAD = 0.10


class SpreadError(InputError):
    """A bad ``--spread`` file; the message names every offending key."""


@dataclass(frozen=True)
class Spread:
    """Half-widths of the relative draws and extra structural effects.

    Attributes
    ----------
    half_width : dict
        Factor name -> s, draws ``1 + U(-s, s)``.
    effects : dict
        Raw ``[truth.<table>]`` tables that override the scenario's effects on every plant.
    """

    half_width: dict[str, float] = field(default_factory=lambda: dict.fromkeys(FACTORS, 0.1))
    effects: dict[str, dict[str, Any]] = field(default_factory=dict)


def load_spread(path: str | Path) -> Spread:
    """Read a spread file: ``[spread]`` half-widths and optional ``[truth.<table>]`` effects.

    Raises
    ------
    SpreadError
        Naming every unknown or bad key.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise SpreadError(f"spread file {p}: cannot be read as TOML: {exc}") from exc
    errs: list[str] = []
    for sec in data:
        if sec not in ("spread", "truth"):
            errs.append(f"{sec}: unknown section (known: spread, truth)")
    half = dict.fromkeys(FACTORS, DEFAULT_SPREAD)
    raw = data.get("spread", {})
    if not isinstance(raw, dict):
        errs.append("spread: must be a table")
        raw = {}
    for key, val in raw.items():
        if key not in FACTORS:
            errs.append(f"spread.{key}: unknown factor (known: {', '.join(FACTORS)})")
            continue
        half[key], why = check_value(val, "[0,1)")
        if why is not None:
            errs.append(f"spread.{key}: {why}")
    eff = data.get("truth", {})
    if not isinstance(eff, dict) or any(not isinstance(v, dict) for v in eff.values()):
        errs.append("truth: only effect tables ([truth.<table>]) are allowed here")
        eff = {}
    try:
        validate_effects(eff)
    except EffectError as exc:
        errs.extend(f"{n}: {r}" for n, r in exc.problems)
    if errs:
        raise SpreadError(f"invalid spread file {p}:\n" + "\n".join(f"  - {e}" for e in errs))
    return Spread(half, eff)


def merged_effects(sc: Scenario, spread: Spread) -> dict[str, dict[str, Any]]:
    """The scenario's effect tables with the spread file's overrides."""
    base = sc.truth.get("effects") or validate_effects({})
    raw = copy.deepcopy(base)
    for table, keys in spread.effects.items():
        raw[table].update(keys)
    return validate_effects(raw)


def draw_factors(n: int, spread: Spread, seed: int) -> np.ndarray:
    """(n, len(FACTORS)) relative factors ``1 + U(-s, s)``, one row per plant."""
    u = np.random.default_rng(seed).uniform(-1.0, 1.0, (n, len(FACTORS)))
    s = np.array([spread.half_width[f] for f in FACTORS])
    return 1.0 + u * s


@dataclass
class _Context:
    """Everything a worker needs (picklable; no CasADi in the workers)."""

    runner: LoopRunner
    rig_file: dict[str, Any]
    truth: dict[str, Any]
    effects: dict[str, dict[str, Any]]
    base_params: RigParams
    plans: list[np.ndarray]
    masses: tuple[float, ...]
    scale: np.ndarray
    duration_s: float
    bounds: dict[str, float]
    library_blob: bytes = b""


_CTX: _Context | None = None


def _init_worker(ctx: _Context) -> None:
    global _CTX  # noqa: PLW0603 - one context per worker process
    _CTX = ctx


def plant_effects(effects: dict[str, dict[str, Any]], factors: np.ndarray) -> dict[str, Any]:
    """Effect tables of one plant: ``[truth.scale]`` times the drawn factors."""
    eff = {k: dict(v) for k, v in effects.items()}
    for name, f in zip(FACTORS, factors, strict=True):
        eff["scale"][name] = eff["scale"][name] * float(f)
    return eff


def drawn_params(base: RigParams, factors: np.ndarray) -> RigParams:
    """The drawn plant as a parameter set of the model's structure (for the envelope)."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.scenario_envelope import scaled_rig

    return scaled_rig(base, dict(zip(FACTORS, (float(x) for x in factors), strict=True)))


def plant_envelope(ctx: _Context, factors: np.ndarray) -> tuple[str, float, float]:
    """Check the scenario's move against the drawn plant's envelope, without simulating it.

    Every plan of the move (:func:`pamgen.sim.scenario_envelope.scenario_plans`) is checked with
    :func:`pamgen.model.move_check.check_move` for every mass the plant carries, and classed
    by :func:`pamgen.model.move_check.envelope_class` (the most severe class over the masses).

    Returns
    -------
    envelope_class : str
        One of :data:`pamgen.model.move_check.ENVELOPE_CLASSES`.
    margin : float
        The largest margin with the controller's limits (<= 0 inside), 1.
    slowdown : float
        The largest time stretch that would fit (inf: none does), 1.
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.move_check import ENVELOPE_CLASSES, check_move, envelope_class

    base = drawn_params(ctx.base_params, factors * ctx.scale)
    scale = base.load.mass_kg / ctx.base_params.load.mass_kg
    rigs = [base.replace(load__mass_kg=m * scale) for m in ctx.masses]
    results = [check_move(rig, plan) for rig in rigs for plan in ctx.plans]
    classes = [envelope_class(rig, ctx.plans) for rig in rigs]
    return (
        max(classes, key=ENVELOPE_CLASSES.index),
        max(r.margin for r in results),
        max(r.slowdown for r in results),
    )


def run_plant(ctx: _Context, i: int, factors: np.ndarray, noise_seed: int) -> dict[str, Any]:
    """Simulate plant ``i`` and check its envelope; one CSV row."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.move_check import INSIDE

    cpu0 = time.process_time()
    eff = plant_effects(ctx.effects, factors)
    rig = build_rig(ctx.rig_file, ctx.truth, eff)
    sigma = ctx.truth["pressure_noise_Pa"]
    res = ctx.runner.run(rig, pressure_noise(ctx.runner.n_steps, sigma, noise_seed))
    m = metrics(res, ctx.runner.sample_period_s, ctx.duration_s)
    env_class, margin, slowdown = plant_envelope(ctx, factors)
    left = bool(m["diverged"])
    diverged = left or not m["settled"]
    ok = (
        not diverged
        and m["max_dynamic_error_m"] <= ctx.bounds["dynamic_m"]
        and m["static_error_m"] <= ctx.bounds["static_m"]
    )
    return {
        "plant": i,
        **{f"f_{n}": float(f) for n, f in zip(FACTORS, factors, strict=True)},
        "noise_seed": noise_seed,
        "feasible": int(env_class == INSIDE),
        "envelope_class": env_class,
        "envelope_margin": margin,
        "slowdown": slowdown,
        "dynamic_error_m": m["max_dynamic_error_m"],
        "whole_run_error_m": m["max_error_m"],
        "static_error_m": m["static_error_m"],
        "rms_error_m": m["rms_error_m"],
        "fdis_final_N": m["fdis_final_N"],
        "valve_saturated_fraction": m["valve_saturated_fraction"],
        "fault_steps": m["fault_steps"],
        "alarm_steps": m["alarm_steps"],
        "left_domain": int(left),
        "diverged": int(diverged),
        "passed": int(ok),
        "loop_wall_s": res.wall_time_s,
        "cpu_s": time.process_time() - cpu0,
    }


def _run_chunk(jobs: list[tuple[int, np.ndarray, int]]) -> list[dict[str, Any]]:
    assert _CTX is not None
    return [run_plant(_CTX, i, f, s) for i, f, s in jobs]


def _run_chunk_remote(ctx: _Context, jobs: list[tuple[int, np.ndarray, int]]) -> list[dict]:
    """Run a chunk as a dask task.

    The loop library travels with the context: a worker on another host of the same platform
    writes it to its own cache.
    """
    lib = Path(ctx.runner.library)
    if not lib.exists():
        lib = cache_dir("rig") / lib.name
        if not lib.exists():
            tmp = lib.with_name(f".{lib.name}.{os.getpid()}")
            tmp.write_bytes(ctx.library_blob)
            os.replace(tmp, lib)
        ctx = dataclasses.replace(ctx, runner=dataclasses.replace(ctx.runner, library=str(lib)))
    return [run_plant(ctx, i, f, s) for i, f, s in jobs]


def _run_dask(
    address: str, ctx: _Context, chunks: list[list[tuple[int, np.ndarray, int]]], bar: Progress
) -> list[dict[str, Any]]:
    """Run the chunks on a dask.distributed scheduler (optional extra ``pamgen[dist]``)."""
    try:
        # deferred: importing it at the top would load Jinja2, dask.distributed with this module
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as exc:
        raise InputError("--scheduler needs dask.distributed: pip install 'pamgen[dist]'") from exc
    blob = dataclasses.replace(ctx, library_blob=Path(ctx.runner.library).read_bytes())
    rows: list[dict[str, Any]] = []
    try:
        client = Client(address, timeout=30)
    except OSError as exc:
        raise InputError(f"--scheduler {address}: cannot connect ({exc})") from exc
    with client:
        remote_ctx = client.scatter(blob, broadcast=True)
        futures = [client.submit(_run_chunk_remote, remote_ctx, c, pure=False) for c in chunks]
        for fut in dask_completed(futures):
            got = fut.result()
            rows.extend(got)
            bar.advance(len(got))
    return rows


def reference_samples(sc: Scenario, t: np.ndarray) -> np.ndarray:
    """The reference (z, zdot, zddot, zdddot) the loop feeds the controller at times ``t``.

    The scenario's move, re-planned from the reference's state at every re-target, as in
    ``rig_loop.c`` and :func:`pamgen.sim.simulate.run_python`.
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.trajectory import KinematicLimits, eval_plan, plan_move, replan_move

    mv = sc.move
    lim = KinematicLimits(mv["v_max_m_per_s"], mv["a_max_m_per_s2"], mv["j_max_m_per_s3"])
    plan, t_plan = plan_move(mv["z0_m"], mv["z1_m"], lim), mv["t_start_s"]
    ref = eval_plan(plan, t - t_plan)
    for t_rt, z_rt in mv.get("retarget", ()):
        k = int(np.searchsorted(t, t_rt - 1e-9))
        if k >= t.size:
            break
        now = ref[k]
        plan, t_plan = replan_move(now[0], now[1], now[2], z_rt, lim), t[k]
        ref[k:] = eval_plan(plan, t[k:] - t_plan)
    return ref


def make_context(sc: Scenario, spread: Spread, bounds: dict[str, float]) -> _Context:
    """Prepare the loop, the plant file and the envelope plan of a scenario."""
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.sim.scenario_envelope import scenario_plans

    runner = LoopRunner.for_scenario(sc)
    base = sc.truth_params()
    masses = [base.load.mass_kg]
    if sc.truth.get("mass_step_time_s") is not None:
        masses.append(float(sc.truth["mass_step_kg"]))
    return _Context(
        runner,
        read_rig_file(sc.params_path),
        dict(sc.truth),
        merged_effects(sc, spread),
        base,
        [plan for _, plan in scenario_plans(sc.move)],
        tuple(masses),
        np.array([float(merged_effects(sc, spread)["scale"][k]) for k in FACTORS]),
        sc.duration_s,
        dict(bounds),
    )


@dataclass
class RobustnessRun:
    """Rows of every plant and the context they ran in."""

    scenario: Scenario
    spread: Spread
    seed: int
    rows: list[dict[str, Any]]
    wall_s: float
    workers: int
    context: _Context


def run_robustness(
    scenario: str | Path | Scenario,
    n: int,
    spread: Spread | None = None,
    workers: int | None = None,
    seed: int = 0,
    bounds: dict[str, float] | None = None,
    progress: bool = True,
    scheduler: str | None = None,
) -> RobustnessRun:
    """Draw and simulate ``n`` plants.

    Parameters
    ----------
    scenario : str, Path or Scenario
        Scenario name, file, or loaded scenario.
    n : int
        Number of plants (>= 1).
    spread : Spread, optional
        Half-widths and extra effects (default: 10 % on every factor, no extra effects).
    workers : int, optional
        Processes (default: ``os.cpu_count()``); 1 runs in this process.
    seed : int
        Seed of the draws.
    bounds : dict, optional
        ``dynamic_m`` and ``static_m`` pass bounds (default :data:`DEFAULT_BOUNDS`).
    progress : bool
        Show a progress bar (:class:`pamgen.core.progress.Progress`: on stderr, and only when
        it is a terminal).
    scheduler : str, optional
        Address of a dask.distributed scheduler: run the plants there instead of in a local
        process pool (``workers`` is then ignored).

    Returns
    -------
    RobustnessRun
        One row per plant (sorted by plant index).

    Raises
    ------
    InputError
        For ``n`` < 1 or ``workers`` < 1.
    """
    if n < 1:
        raise InputError(f"--n must be >= 1, got {n}")
    w = os.cpu_count() or 1 if workers is None else workers
    if w < 1:
        raise InputError(f"--workers must be >= 1, got {w}")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    spread = spread or Spread()
    ctx = make_context(sc, spread, bounds or DEFAULT_BOUNDS)
    factors = draw_factors(n, spread, seed)
    jobs = [(i, factors[i], int(sc.truth["seed"]) + i) for i in range(n)]
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    # the project's one progress path: on a terminal only, nothing into a redirected stderr
    bar = Progress(sc.name, n, quiet=not progress, unit="plant")
    if scheduler is not None:
        chunk = max(1, min(25, math.ceil(n / 32)))
        chunks = [jobs[k : k + chunk] for k in range(0, n, chunk)]
        rows = _run_dask(scheduler, ctx, chunks, bar)
    elif w == 1:
        for job in jobs:
            rows.append(run_plant(ctx, *job))
            bar.advance(1)
    else:
        chunk = max(1, min(25, math.ceil(n / (8 * w))))
        chunks = [jobs[k : k + chunk] for k in range(0, n, chunk)]
        with ProcessPoolExecutor(max_workers=w, initializer=_init_worker, initargs=(ctx,)) as ex:
            futures = [ex.submit(_run_chunk, c) for c in chunks]
            for fut in as_completed(futures):
                got = fut.result()
                rows.extend(got)
                bar.advance(len(got))
    bar.close()
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: r["plant"])
    return RobustnessRun(sc, spread, seed, rows, wall, w, ctx)


def _stats(v: np.ndarray) -> dict[str, float | None]:
    if v.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "max": float(np.max(v)),
    }


def summarise(run: RobustnessRun) -> dict[str, Any]:
    """The ``summary.json`` content.

    Error statistics are over the plants whose run completed (``left_domain`` plants are
    counted, not averaged), for all plants and for those inside the envelope.
    ``envelope_classes`` has the plants and the pass fraction of each class of
    :data:`pamgen.model.move_check.ENVELOPE_CLASSES` (classed without the run's result);
    ``pass_fraction_supply_holds`` is over every plant but those beyond the supply.  ``wall_s`` is
    the pool's wall time; ``cpu_s`` the CPU time the plants took in the workers (simulation,
    metrics, envelope), independent of the machine's load.
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.move_check import ENVELOPE_CLASSES

    rows = run.rows
    n = len(rows)

    def col(name: str, sel: list[dict[str, Any]]) -> np.ndarray:
        return np.array([r[name] for r in sel if not r["left_domain"]], float)

    feas = [r for r in rows if r["feasible"]]
    errors = {}
    for label, sel in (("all", rows), ("feasible", feas)):
        errors[label] = {
            k: _stats(col(c, sel))
            for k, c in (
                ("dynamic_m", "dynamic_error_m"),
                ("whole_run_m", "whole_run_error_m"),
                ("static_m", "static_error_m"),
            )
        }
    classes = {}
    for cls in ENVELOPE_CLASSES:
        sel = [r for r in rows if r["envelope_class"] == cls]
        classes[cls] = {
            "plants": len(sel),
            "passed": sum(r["passed"] for r in sel),
            "pass_fraction": (sum(r["passed"] for r in sel) / len(sel)) if sel else None,
        }
    held = [r for r in rows if r["envelope_class"] != ENVELOPE_CLASSES[-1]]
    return {
        "scenario": run.scenario.name,
        "n": n,
        "envelope_classes": classes,
        "pass_fraction_supply_holds": (sum(r["passed"] for r in held) / len(held))
        if held
        else None,
        "seed": run.seed,
        "spread": run.spread.half_width,
        "effects": run.context.effects,
        "bounds": run.context.bounds,
        "pass_fraction": sum(r["passed"] for r in rows) / n,
        "pass_fraction_feasible": (sum(r["passed"] for r in feas) / len(feas)) if feas else None,
        "feasible": len(feas),
        "infeasible": n - len(feas),
        "diverged": sum(r["diverged"] for r in rows),
        "diverged_feasible": sum(r["diverged"] for r in feas),
        "left_domain": sum(r["left_domain"] for r in rows),
        "alarmed": sum(int(r["alarm_steps"] > 0) for r in rows),
        "errors": errors,
        "workers": run.workers,
        "wall_s": run.wall_s,
        "plants_per_s": n / run.wall_s if run.wall_s > 0 else None,
        "cpu_s": sum(r["cpu_s"] for r in rows),
    }
