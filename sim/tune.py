"""``pamgen tune``: poles chosen for the rig, so that its loop meets the margin bounds.

The design of the paper picks the tracking poles (eq. 27) and the observer poles (eq. 33) by
hand, for a continuous loop; the sampled loop adds the zero-order hold, one sample of
computation delay and the valve spool's lag, which cost phase at the loop's crossover (about
130 rad/s on the reference rig, set by the force loop Kp), and the sensors' noise limits how
fast the velocity estimator may be.  :func:`tune`:

1. searches the family of the file's pole shapes (:mod:`pamgen.sim.tune_search`): the fastest
   velocity estimator within the noise budget, then the front of the fastest tracking loop
   per worst phase margin, each with its best observer;
2. takes one candidate per rung of the phase-margin ladder (:data:`LADDER_DEG`: the 45 deg
   aim down to the 30 deg bound): the fastest front design that reaches the rung, its poles
   rounded to three significant digits;
3. checks every candidate, and the file's own poles, on the whole grid of ``pamgen analyze``
   (margins, stability), for its noise-driven valve activity and in the generated C loop
   (:mod:`pamgen.sim.tune_loops`: fig5 on the model and on the independent plant, fig6 on the
   model, against :data:`pamgen.sim.tune_loops.LOOP_BOUNDS`);
4. chooses the candidate of the highest rung that passes every check: the most phase margin,
   up to the aim, that the rig's closed-loop requirements allow, and at that margin the
   fastest tracking loop (the trade-off: docs/analysis.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from pamgen.core.files import write_atomic
from pamgen.core.progress import StepFn, noop
from pamgen.model.loop_bounds import BOUNDS
from pamgen.model.loop_linear import LoopSettings
from pamgen.model.loop_margins import analyze_params
from pamgen.model.loop_noise import ValveNoise
from pamgen.model.margin_gate import check_margins, verdict_of
from pamgen.model.param_io import load_params, parse_params, read_limited
from pamgen.model.param_write import EditError, dump_params, with_values
from pamgen.model.parameters import RigParams
from pamgen.sim.tune_loops import ClosedLoops, LoopError
from pamgen.sim.tune_search import Design, DesignSpace, TuneError, file_scales

__all__ = [
    "LADDER_DEG",
    "Candidate",
    "TuneError",
    "TuneResult",
    "tune",
    "tuned_text",
    "write_tuned",
]

#: the phase-margin rungs, deg: the aim first, the stated bound last
LADDER_DEG = (45.0, 42.5, 40.0, 37.5, 35.0, 32.5, BOUNDS["phase_margin_deg"])
#: the front's tracking scales: the file's slowest tracking pole times powers of this ratio
FRONT_RATIO = 2.0**0.25
#: at most this many ratios either way (a factor 16)
FRONT_MAX_STEPS = 16
#: progress steps of :func:`tune`
TUNE_STEPS = 5
#: significant digits of a tuned pole
POLE_DIGITS = 3
#: alternations of velocity pole and observer that settle a design (:func:`_settle`)
SETTLE_ROUNDS = 4


@dataclass(frozen=True)
class Candidate:
    """One pole set and everything it was checked for.

    Attributes
    ----------
    label : str
        ``file`` (the parameter file's own poles) or the rung, e.g. ``PM >= 35``.
    design : Design
        The poles.
    worst : dict
        Worst margins over the grid (:func:`pamgen.model.loop_bounds.worst_case`).
    bandwidth_rad_per_s : float
        Tracking bandwidth (:func:`pamgen.model.loop_noise.tracking_bandwidth`).
    noise : ValveNoise
        Noise-driven valve activity at the search's noise point.
    noise_ok : bool
        Within the noise budget.
    fig5_model, fig5_independent, fig6_model : LoopError
        The closed-loop errors.
    failures : list of str
        The checks it fails (empty: it passes).
    """

    label: str
    design: Design
    worst: dict
    bandwidth_rad_per_s: float
    noise: ValveNoise
    noise_ok: bool
    fig5_model: LoopError
    fig5_independent: LoopError
    fig6_model: LoopError
    failures: list[str] = field(default_factory=list)

    def margin(self, key: str) -> float:
        """The worst value of a margin over the grid (-inf when none)."""
        w = self.worst.get(key)
        return -math.inf if w is None else float(w["value"])


@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found.

    Attributes
    ----------
    params : RigParams
        The chosen design applied to the rig.
    chosen : Candidate
        The chosen candidate.
    candidates : list of Candidate
        Every candidate checked, the file's own poles first.
    aim_reached : bool
        The chosen phase margin reaches the aim (the ladder's first rung).
    """

    params: RigParams
    chosen: Candidate
    candidates: list[Candidate]
    aim_reached: bool


def rounded(d: Design, digits: int = POLE_DIGITS) -> Design:
    """The design with every pole rounded to ``digits`` significant digits."""

    def r(x: float) -> float:
        return float(f"{x:.{digits}g}")

    return Design(tuple(map(r, d.tracking)), tuple(map(r, d.observer)), r(d.velocity))


def _rungs(space: DesignSpace, c: float, gm_min: float) -> list[tuple[str, Design]]:
    """One design per rung: the fastest of the front that reaches it (duplicates once)."""
    a0 = file_scales(space.params)[0]
    front = space.front(
        c,
        a0,
        FRONT_RATIO,
        (LADDER_DEG[-1], LADDER_DEG[0] + 1.0),
        (
            a0 * FRONT_RATIO**-FRONT_MAX_STEPS,
            min(a0 * FRONT_RATIO**FRONT_MAX_STEPS, space.scale_limits()[0]),
        ),
    )
    out: list[tuple[str, Design]] = []
    seen: set[Design] = set()
    for rung in LADDER_DEG:
        ok = [
            (a, b)
            for a, b, s in front
            if s.stable and s.phase_margin_deg >= rung and s.gain_margin_dB >= gm_min
        ]
        for a, b in sorted(ok, reverse=True):
            d = space.design(a, b, c)
            if not space.noise_ok(d):  # a faster loop raises the noise: slower ones first
                continue
            d = rounded(d)
            if d not in seen:
                seen.add(d)
                out.append((f"PM >= {rung:g}", d))
            break
    return out


def _settle(space: DesignSpace, d: Design) -> Design:
    """The design at d's tracking scale with its own velocity pole and observer, rounded.

    The front uses one velocity pole, set by the noise budget at the file's poles; the budget
    allows a slightly different one with the candidate's observer, and the best observer
    depends on the velocity pole: a few alternations settle both (to the rounding), so that
    tuning a tuned file gives it back.
    """
    a, b, c = -d.tracking[0] / space.r_track[0], -d.observer[0] / space.r_obs[0], -d.velocity
    for _ in range(SETTLE_ROUNDS):
        c = space.velocity_scale(a, b, guess=c)
        b = space.best_observer(a, c, guess=b)[0]
        new = rounded(space.design(a, b, c))
        if new == d:
            break
        d = new
    return d


def _check(
    label: str, d: Design, space: DesignSpace, loops: ClosedLoops, settings: LoopSettings
) -> Candidate:
    """Every check of one design (module docstring, step 3)."""
    ctrl = d.apply(space.params)
    verdict = verdict_of(analyze_params(ctrl, settings, linearizer=space.linearizer(d)))
    worst, failures = verdict["worst"], list(verdict["broken"])
    noise, noise_ok = space.noise(d), space.noise_ok(d)
    if not noise_ok:
        failures.append(f"valve noise {noise.total_V * 1e3:.0f} mV RMS over the budget")
    errors = {
        "fig5 model": loops.fig5_model(ctrl),
        "fig5 independent plant": loops.fig5_independent(ctrl),
        "fig6 model": loops.fig6_model(ctrl),
    }
    for name, e in errors.items():
        failures += [f"{name}: {b}" for b in e.breaks()]
    return Candidate(
        label,
        d,
        worst,
        d.bandwidth(),
        noise,
        noise_ok,
        *errors.values(),
        failures=failures,
    )


def tune(
    params_path: str | Path,
    settings: LoopSettings | None = None,
    noise_budget_V: float | None = None,
    step: StepFn = noop,
    generated: str | Path | None = None,
) -> TuneResult:
    """Choose the poles of a rig (module docstring).

    Parameters
    ----------
    params_path : str or Path
        The rig's parameter file (validated; its poles give the shapes and the comparison).
    settings : LoopSettings, optional
        Spool lag, computation delay of the linearised loop (default: 3 ms, one sample).
    noise_budget_V : float, optional
        Largest RMS of the noise-driven valve command; default: the encoder's share may not
        exceed the pressure noise's.
    step : callable, optional
        Progress callback, called :data:`TUNE_STEPS` times.
    generated : str or Path, optional
        Sources already generated from ``params_path`` (``pamgen reidentify``'s).

    Returns
    -------
    TuneResult
        The chosen design and every candidate.

    Raises
    ------
    ParameterError
        The file is invalid.
    TuneError
        No candidate passes every check (the message lists what each fails).
    """
    params_path = Path(params_path)
    settings = settings or LoopSettings()
    step("read the parameter file")
    params = load_params(params_path)
    step("generate and compile the closed loops")
    loops = ClosedLoops(params_path, params, None if generated is None else Path(generated))
    try:
        step("search the poles (velocity estimator, then tracking and observer)")
        space = DesignSpace(params, settings, noise_budget_V)
        a0, b0, _ = file_scales(params)
        c = space.velocity_scale(a0, b0)
        rungs = _rungs(space, c, BOUNDS["gain_margin_dB"])
        step("check the candidates (whole grid, noise, closed loops)")
        own = _check("file", Design.of(params), space, loops, settings)
        cands = [own] + [_check(label, d, space, loops, settings) for label, d in rungs]
        step("choose (and settle the chosen design's velocity pole and observer)")
        passing = [k for k in cands[1:] if not k.failures]
        if not passing:
            raise TuneError(
                f"{params_path}: no pole set meets the bounds and the closed-loop requirements: "
                + "; ".join(f"{k.label} fails {', '.join(k.failures)}" for k in cands)
            )
        chosen = passing[0]
        settled = _settle(space, chosen.design)
        if settled != chosen.design:
            again = _check(chosen.label, settled, space, loops, settings)
            if not again.failures:  # else the unsettled one, which passes
                cands[cands.index(chosen)] = chosen = again
    finally:
        loops.close()
    aim = chosen.margin("phase_margin_deg") >= LADDER_DEG[0]
    return TuneResult(chosen.design.apply(params), chosen, cands, aim)


def tuned_text(params_path: str | Path, result: TuneResult) -> tuple[str, bool]:
    """The text of the tuned file: the original with the pole values replaced.

    Returns
    -------
    str
        The text.
    bool
        True: the original's comments and layout are kept (only the three pole lines changed);
        False: a pole key is not a one-line assignment, the file is written anew
        (:func:`pamgen.model.param_write.dump_params`).
    """
    d = result.chosen.design
    changes = {
        "controller.tracking_poles_per_s": d.tracking,
        "controller.observer_poles_per_s": d.observer,
        "controller.velocity_observer_pole_per_s": d.velocity,
    }
    text = read_limited(Path(params_path)).decode("utf-8")
    try:
        return with_values(text, changes), True
    except EditError:
        header = f"{Path(params_path).name} with the poles chosen by pamgen tune"
        return dump_params(result.params, header), False


def write_tuned(params_path: str | Path, out: str | Path, result: TuneResult) -> bool:
    """Write the tuned file atomically, validated like any other and through the margin gate.

    Parameters
    ----------
    params_path : str or Path
        The parameter file that was tuned.
    out : str or Path
        Where to write (may be ``params_path`` itself); replaced only when complete.
    result : TuneResult
        :func:`tune`'s result.

    Returns
    -------
    bool
        As :func:`tuned_text`: the original's comments and layout were kept.

    Raises
    ------
    ParameterError
        The written text does not validate (nothing is written).
    MarginError
        Its margins break a bound (nothing is written; tune checked them: a defect).
    """
    text, kept = tuned_text(params_path, result)
    params = parse_params(text.encode("utf-8"), str(out))
    check_margins(params, str(out))
    write_atomic(out, text)
    return kept
