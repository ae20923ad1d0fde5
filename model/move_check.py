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

from pamgen.model.envelope import move_margin
from pamgen.model.parameters import RigParams, flatten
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
def build_move_margin() -> ca.Function:
    """CasADi function ``move_margin(prm, ref, speed) -> margin`` (printed to C as well)."""
    vec, prm = casadi_param_vector()
    ref, s = ca.SX.sym("ref", 4), ca.SX.sym("speed")
    return ca.Function(
        "move_margin",
        [vec, ref, s],
        [move_margin(ref, s, prm)],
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


def check_move(params: RigParams, plan: np.ndarray) -> MoveCheck:
    """Check a plan against the envelope of a parameter set.

    Parameters
    ----------
    params : RigParams
        The rig (the controller's model, or a truth to classify it).
    plan : numpy.ndarray
        Plan vector (:data:`pamgen.model.trajectory.PLAN_FIELDS`).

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
    f = build_move_margin().map(len(t))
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
