"""Does a planned move fit the rig's envelope, and how much slower would fit (Python side).

The same sampling and search as the generated ``pam_traj_check`` (codegen/templates): the
plan is sampled at :data:`CHECK_POINTS` uniform times plus its segment starts; the margin of
:func:`pamgen.model.envelope.move_margin` is evaluated at each; if the largest is positive the
time-scale factor s is bisected :data:`CHECK_STEPS` times on (0, 1] for the largest s that
fits, and the slowdown is 1/s (replan with v/lambda, a/lambda^2, j/lambda^3 for lambda = 1/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from pamgen.model.envelope import FLOW_USE, move_margin
from pamgen.model.parameters import SUPPLY_MARGIN_PA, RigParams, flatten
from pamgen.model.symbols import casadi_param_vector
from pamgen.model.trajectory import N_SEG, eval_plan, plan_field

#: uniform sample times of a plan (its segment starts are added)
CHECK_POINTS = 128
#: bisection steps on the time-scale factor (its resolution: 2^-CHECK_STEPS)
CHECK_STEPS = 12
#: results of the check (also the return codes of pam_traj_check)
FITS, SLOWER, NEVER, INVALID = 0, 1, 2, 3
VERDICTS = {FITS: "fits", SLOWER: "fits when slower", NEVER: "never fits", INVALID: "invalid plan"}


@dataclass(frozen=True)
class MoveCheck:
    """Outcome of a move check.

    Attributes
    ----------
    verdict : int
        :data:`FITS`, :data:`SLOWER`, :data:`NEVER` or :data:`INVALID`.
    slowdown : float
        Time-stretch factor that fits (1 if it fits as planned; inf if never), 1.
    margin : float
        Largest margin of the plan as it is (<= 0 fits), 1.
    t_worst_s : float
        Time of that largest margin, s.
    """

    verdict: int
    slowdown: float
    margin: float
    t_worst_s: float

    @property
    def text(self) -> str:
        """Human-readable verdict."""
        return VERDICTS[self.verdict]


@cache
def build_move_margin(flow_use: float = FLOW_USE) -> ca.Function:
    """CasADi function ``move_margin(prm, ref, speed) -> margin`` (printed to C as well).

    ``flow_use`` is the fraction of the valve's full flow a move may use (the printed kernel:
    :data:`pamgen.model.envelope.FLOW_USE`).
    """
    vec, prm = casadi_param_vector()
    ref, s = ca.SX.sym("ref", 4), ca.SX.sym("speed")
    return ca.Function(
        "move_margin",
        [vec, ref, s],
        [move_margin(ref, s, prm, flow_use=flow_use)],
        ["prm", "ref", "speed"],
        ["margin"],
        {"live_variables": False},
    )


def check_times(plan: np.ndarray) -> np.ndarray:
    """The sample times of a plan: CHECK_POINTS uniform ones and the segment starts, s."""
    total = plan_field(plan, "T_total")
    starts = [plan_field(plan, f"s{k}_t") for k in range(N_SEG)]
    t = np.concatenate([np.linspace(0.0, total, CHECK_POINTS), np.clip(starts, 0.0, total)])
    return np.sort(t)


def check_move(params: RigParams, plan: np.ndarray, flow_use: float = FLOW_USE) -> MoveCheck:
    """Check a plan against the envelope of a parameter set.

    Parameters
    ----------
    params : RigParams
        The rig (the controller's model, or a truth to classify it).
    plan : numpy.ndarray
        Plan vector (:data:`pamgen.model.trajectory.PLAN_FIELDS`).
    flow_use : float
        Fraction of the valve's full flow the move may use.

    Returns
    -------
    MoveCheck
        Verdict, slowdown, margin and where it is largest.
    """
    plan = np.asarray(plan, float)
    if plan_field(plan, "valid") != 1.0 or not np.all(np.isfinite(plan)):
        return MoveCheck(INVALID, float("inf"), float("inf"), 0.0)
    t = check_times(plan)
    refs = eval_plan(plan, t)
    f = build_move_margin(flow_use).map(len(t))
    prm = np.asarray(flatten(params), float)

    def margins(s: float) -> np.ndarray:
        return np.asarray(f(prm, refs.T, s), float).ravel()

    m1 = margins(1.0)
    worst = int(np.argmax(m1))
    if m1[worst] <= 0.0:
        return MoveCheck(FITS, 1.0, float(m1[worst]), float(t[worst]))
    if np.max(margins(0.0)) > 0.0:
        return MoveCheck(NEVER, float("inf"), float(m1[worst]), float(t[worst]))
    lo, hi = 0.0, 1.0  # lo fits, hi does not
    for _ in range(CHECK_STEPS):
        mid = 0.5 * (lo + hi)
        if np.max(margins(mid)) <= 0.0:
            lo = mid
        else:
            hi = mid
    slowdown = float("inf") if lo == 0.0 else 1.0 / lo
    return MoveCheck(SLOWER, slowdown, float(m1[worst]), float(t[worst]))


#: the envelope classes of a rig and a move, most severe first (``pamgen robustness``)
BEYOND_SUPPLY = "beyond the supply"
BEYOND_LIMITS = "beyond the controller's limits"
FLOW_MARGIN = "flow margin"
INSIDE = "inside"
ENVELOPE_CLASSES = (INSIDE, FLOW_MARGIN, BEYOND_LIMITS, BEYOND_SUPPLY)


def supply_params(params: RigParams) -> RigParams:
    """The rig with the pressure limits the supply sets: [p0, supply less its margin]."""
    g = params.gas
    return params.replace(
        controller__pressure_min_Pa=g.ambient_pressure_Pa,
        controller__pressure_max_Pa=g.supply_pressure_Pa - SUPPLY_MARGIN_PA,
    )


def envelope_class(params: RigParams, plans: list[np.ndarray]) -> str:
    """Which limit a rig meets along plans: the supply's, the controller's, or the flow margin.

    The checks use the rig and the plans only, never a simulation:

    * :data:`BEYOND_SUPPLY`: a plan does not fit with the supply's pressures ([p0, ps less
      :data:`pamgen.model.parameters.SUPPLY_MARGIN_PA`]) and the valve's whole flow: the plant
      cannot hold or move the load along it;
    * :data:`BEYOND_LIMITS`: the supply could, but ``pressure_min_Pa``/``pressure_max_Pa`` forbid
      it (with the valve's whole flow);
    * :data:`FLOW_MARGIN`: it fits with the controller's limits but uses more than
      :data:`pamgen.model.envelope.FLOW_USE` of the valve's flow;
    * :data:`INSIDE`: it fits as ``pam_traj_check`` checks plans.

    Parameters
    ----------
    params : RigParams
        The rig (a drawn plant in the model's structure).
    plans : list of numpy.ndarray
        The plans of the move.

    Returns
    -------
    str
        One of :data:`ENVELOPE_CLASSES`.
    """

    def fits(rig: RigParams, use: float) -> bool:
        return all(check_move(rig, plan, use).verdict == FITS for plan in plans)

    if fits(params, FLOW_USE):
        return INSIDE
    if not fits(supply_params(params), 1.0):
        return BEYOND_SUPPLY
    return FLOW_MARGIN if fits(params, 1.0) else BEYOND_LIMITS
