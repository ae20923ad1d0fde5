"""Time-optimal jerk-limited reference planner: plan vector layout, C-facing functions, helpers.

A plan is a piecewise-cubic position with piecewise-constant jerk: up to two *brake* segments
(Ruckig's brake, for a start state outside the limits) and the seven segments of the main
profile (:mod:`pamgen.model.traj_profile`).  Segment ``k`` starts at time ``t_k`` (since the
plan's start) in the state ``(z_k, v_k, a_k)`` and has constant jerk ``j_k``.

CasADi SX functions (``live_variables`` off, printable by ``pamgen.codegen.printer``):

* :func:`build_traj_replan`: ``traj_replan(z0, v0, a0, z1, v_max, a_max, j_max) -> plan``;
* :func:`build_traj_plan`: ``traj_plan(z0, z1, v_max, a_max, j_max) -> plan`` (from rest);
* :func:`build_traj_eval`: ``traj_eval(plan, t) -> [z, zdot, zddot, zdddot]``.

Numeric helpers (:func:`plan_move`, :func:`replan_move`, :func:`eval_plan`,
:func:`sample_move`) validate their inputs and raise :class:`TrajectoryError`.  Derivation:
``docs/trajectory.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model import traj_profile as tp
from pamgen.model.derivation_cache import disk_cached

#: segments of a plan: two brake segments, then the seven of the main profile
N_SEG = 9
SEG_NAMES = ("brake_jerk", "brake_flat") + tuple(f"main{k}" for k in range(1, 8))
_SEG_FIELDS = (("t", "s", "start time"), ("z", "m", "start position"),
               ("v", "m/s", "start velocity"), ("a", "m/s^2", "start acceleration"),
               ("j", "m/s^3", "jerk"))  # fmt: skip

#: layout of the plan vector (name, unit, meaning)
PLAN_FIELDS: tuple[tuple[str, str, str], ...] = tuple(
    (f"s{k}_{f}", unit, f"segment {k} ({SEG_NAMES[k]}): {doc}")
    for k in range(N_SEG)
    for f, unit, doc in _SEG_FIELDS
) + (
    ("z1", "m", "end position (the held position when the plan is invalid)"),
    ("T_total", "s", "duration of the plan; at rest at z1 from then on"),
    (
        "valid",
        "1",
        "1 if the inputs were finite, the limits in range and the brake ends in range, "
        "else 0 (hold)",
    ),
)
PLAN_SIZE = len(PLAN_FIELDS)
_IDX = {name: i for i, (name, _, _) in enumerate(PLAN_FIELDS)}

#: |x| above this counts as non-finite (positions, velocities, accelerations)
FINITE_LIMIT = 1.0e4
#: accepted range of every limit (m/s, m/s^2, m/s^3): outside it (denormal, absurd) the plan
#: is invalid and holds; chosen so that no float plan overflows (with BRAKE_LIMIT)
LIMIT_RANGE = (1.0e-4, 1.0e4)
#: a start outside the limits is braked first; the brake must end within |z| <= this (m), or
#: the plan is invalid and holds: beyond it a plan no longer fits a float (a start at 10 km/s
#: braked at 1e-4 m/s^2 runs 5e11 m).  100 times the position range: brakes of km-scale
#: (the largest in the planner's test cases: 17 km) stay valid
BRAKE_LIMIT = 1.0e6


class TrajectoryError(ValueError):
    """Invalid planner input (non-positive or non-finite limit, bad sample period...)."""


@dataclass(frozen=True)
class KinematicLimits:
    """Bounds on |velocity|, |acceleration| and |jerk| of the reference.

    Parameters
    ----------
    v_max : float
        Velocity limit, m/s.
    a_max : float
        Acceleration limit, m/s^2.
    j_max : float
        Jerk limit, m/s^3.

    Raises
    ------
    TrajectoryError
        Naming the first limit that is not finite and within :data:`LIMIT_RANGE`.

    """

    v_max: float
    a_max: float
    j_max: float

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "j_max"):
            _check_limit(name, getattr(self, name))


def _check_limit(name: str, value: Any) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be a number, got {value!r}") from exc
    lo, hi = LIMIT_RANGE
    if not (math.isfinite(v) and v > 0.0):
        raise TrajectoryError(f"{name} must be finite and > 0, got {value!r}")
    if not lo <= v <= hi:
        raise TrajectoryError(f"{name} must lie in [{lo:g}, {hi:g}], got {value!r}")


def _check_positive(name: str, value: Any) -> None:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be a number, got {value!r}") from exc
    if not (math.isfinite(v) and v > 0.0):
        raise TrajectoryError(f"{name} must be finite and > 0, got {value!r}")


def check_finite(name: str, value: Any) -> float:
    """``value`` as a float; :class:`TrajectoryError` unless finite within :data:`FINITE_LIMIT`."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be a number, got {value!r}") from exc
    if not (math.isfinite(v) and abs(v) <= FINITE_LIMIT):
        raise TrajectoryError(
            f"{name} must be finite with |{name}| <= {FINITE_LIMIT:g}, got {value!r}"
        )
    return v


def as_limits(limits: KinematicLimits | tuple[float, float, float]) -> KinematicLimits:
    """``limits`` as :class:`KinematicLimits` (validated); a triple is ``(v_max, a_max, j_max)``."""
    if isinstance(limits, KinematicLimits):
        return limits
    try:
        v, a, j = limits
    except (TypeError, ValueError) as exc:
        raise TrajectoryError("limits must be KinematicLimits or (v_max, a_max, j_max)") from exc
    return KinematicLimits(v, a, j)


def _brake(v0: Any, a0: Any, vmax: Any, amax: Any, j: Any) -> tuple[Any, Any, Any]:
    """Ruckig's position brake (``BrakeProfile::get_position_brake_trajectory``).

    Returns ``(s, t_jerk, t_flat)``: jerk ``-s j`` for ``t_jerk``, then constant acceleration
    for ``t_flat`` (``s = 0``: no brake).
    """

    def va0(v: Any, a: Any, jj: Any) -> Any:  # velocity once a is driven to 0 at jerk -jj
        return v + a * a / (2.0 * jj)

    c1 = a0 > amax
    c2 = a0 < -amax
    c3 = ca.logic_or(
        ca.logic_and(v0 > vmax, va0(v0, a0, -j) > -vmax),
        ca.logic_and(a0 > 0.0, va0(v0, a0, j) > vmax),
    )
    c4 = ca.logic_or(
        ca.logic_and(v0 < -vmax, va0(v0, a0, j) < vmax),
        ca.logic_and(a0 < 0.0, va0(v0, a0, -j) < -vmax),
    )
    pos = ca.logic_or(c1, ca.logic_and(ca.logic_not(c2), c3))
    neg = ca.logic_and(ca.logic_not(pos), ca.logic_or(c2, c4))
    s = ca.if_else(pos, 1.0, ca.if_else(neg, -1.0, 0.0))
    sv, sa = ca.if_else(neg, -v0, v0), ca.if_else(neg, -a0, a0)  # positive-violation frame

    def v_at(t: Any) -> Any:  # velocity after t at jerk -j
        return sv + t * (sa - 0.5 * j * t)

    # velocity brake: jerk -j to -A (then hold -A) or until v is back at the limit
    t_to_a_min = (sa + amax) / j
    t_to_v_max = sa / j + ca.sqrt(tp._pos(sa * sa + 2.0 * j * (sv - vmax))) / j
    t_to_v_min = sa / j + ca.sqrt(tp._pos(0.5 * sa * sa + j * (sv + vmax))) / j
    t_min_v = ca.fmin(t_to_v_max, t_to_v_min)
    v_amin = v_at(t_to_a_min)
    hold = t_to_a_min < t_min_v
    vb_t0 = ca.if_else(hold, t_to_a_min, tp._pos(t_min_v))
    vb_t1 = ca.if_else(
        hold,
        tp._pos(ca.fmin((v_amin - vmax) / amax, -amax / (2.0 * j) + (v_amin + vmax) / amax)),
        0.0,
    )
    # acceleration brake: jerk -j down to A; hold A while the velocity is below -V
    t_to_a_max = (sa - amax) / j
    v_amax = v_at(t_to_a_max)
    to_vel = v_at(sa / j) > vmax
    low = v_amax < -vmax
    ab_t1 = ca.if_else(
        low,
        tp._pos(ca.fmin(-(v_amax + vmax) / amax, -amax / (2.0 * j) - (v_amax - vmax) / amax)),
        0.0,
    )
    # acceleration brake in the mirrored frame (Ruckig: a0 > A, or a0 < -A mirrored), unless
    # the velocity would exceed V on the way to a = 0 (then the velocity brake)
    acc_case = ca.logic_and(sa > amax, ca.logic_not(to_vel))
    t_jerk = ca.if_else(acc_case, t_to_a_max, vb_t0)
    t_flat = ca.if_else(acc_case, ab_t1, vb_t1)
    active = s != 0.0
    return s, ca.if_else(active, t_jerk, 0.0), ca.if_else(active, t_flat, 0.0)


def _advance(z: Any, v: Any, a: Any, jerk: Any, t: Any) -> tuple[Any, Any, Any]:
    return (
        z + t * (v + t * (0.5 * a + t * jerk / 6.0)),
        v + t * (a + 0.5 * jerk * t),
        a + jerk * t,
    )


def replan_expressions(
    z0: Any, v0: Any, a0: Any, z1: Any, v_max: Any, a_max: Any, j_max: Any
) -> list[Any]:
    """The plan (:data:`PLAN_FIELDS`) from the state ``(z0, v0, a0)`` to rest at ``z1``.

    Parameters
    ----------
    z0, v0, a0 : casadi.SX
        Current position (m), velocity (m/s) and acceleration (m/s^2).
    z1 : casadi.SX
        Target position, m.
    v_max, a_max, j_max : casadi.SX
        Limits (m/s, m/s^2, m/s^3).

    Returns
    -------
    list of casadi.SX
        One expression per :data:`PLAN_FIELDS` entry.  Invalid inputs give ``valid = 0`` and a
        plan that holds ``z0`` at rest (0 if ``z0`` itself is not finite).

    """

    def finite(x: Any) -> Any:
        return ca.fabs(x) <= FINITE_LIMIT

    def in_range(x: Any) -> Any:
        return ca.logic_and(x >= LIMIT_RANGE[0], x <= LIMIT_RANGE[1])

    valid = finite(z0)
    for c in (finite(v0), finite(a0), finite(z1), in_range(v_max), in_range(a_max),
              in_range(j_max)):  # fmt: skip
        valid = ca.logic_and(valid, c)
    zs = ca.if_else(finite(z0), z0, 0.0)
    z1s = ca.if_else(valid, z1, zs)
    vs, as_ = ca.if_else(valid, v0, 0.0), ca.if_else(valid, a0, 0.0)
    vm = ca.if_else(valid, v_max, 1.0)
    am = ca.if_else(valid, a_max, 1.0)
    jm = ca.if_else(valid, j_max, 1.0)

    s_b, tb1, tb2 = _brake(vs, as_, vm, am, jm)
    jb = -s_b * jm
    z_b1, v_b1, a_b1 = _advance(zs, vs, as_, jb, tb1)
    z_b, v_b, a_b = _advance(z_b1, v_b1, a_b1, 0.0, tb2)
    # the brake's exact end acceleration (+-A when it holds a limit) and the clamp to the limits
    a_b = ca.fmin(ca.fmax(a_b, -am), am)
    # a brake that ends beyond BRAKE_LIMIT (a start far outside small limits: 10 km/s braked
    # at 1e-4 m/s^2 runs for 1e8 s over 5e11 m) makes a plan that float cannot hold: invalid,
    # hold z0 at rest.  Every input in range brakes without overflow (its largest value is
    # about 1e28; an inf or NaN fails the test too), and with the brake inside the limit no
    # later value of the plan exceeds about 1e14 (docs/trajectory.md, "Validity")
    reach = ca.fabs(z_b) <= BRAKE_LIMIT
    valid = ca.logic_and(valid, reach)

    def hold(x: Any, held: Any) -> Any:
        return ca.if_else(reach, x, held)

    tb1, tb2, jb = hold(tb1, 0.0), hold(tb2, 0.0), hold(jb, 0.0)
    z_b, v_b, a_b, z1s = hold(z_b, zs), hold(v_b, 0.0), hold(a_b, 0.0), hold(z1s, zs)
    vs, as_ = hold(vs, 0.0), hold(as_, 0.0)
    dist = z1s - z_b
    d_stop = tp.signed_stop_distance(v_b, a_b, jm, am)
    sigma = ca.if_else(dist >= d_stop, 1.0, -1.0)
    main = tp.solve_family(sigma * v_b, sigma * a_b, sigma * dist, jm, am, vm)

    durations = [tb1, tb2, *main.t]
    jerks = [jb, 0.0, *(sigma * jm * js for js in main.jerk_sign)]
    out: list[Any] = []
    t, z, v, a = 0.0, zs, vs, as_
    cruise = main.t[3] > 0.0
    for k in range(N_SEG):
        if k == 2:  # the main profile starts from the clamped brake end
            z, v, a = z_b, v_b, a_b
        if k == 5:  # a cruise runs at exactly +-V with no acceleration: the round-off of the
            # jerk stretch before it, integrated over a long cruise (1e9 s at V = 1e-4 m/s)
            # would otherwise move every later segment's start by a * t^2 / 2
            v, a = ca.if_else(cruise, sigma * vm, v), ca.if_else(cruise, 0.0, a)
        out += [t, z, v, a, jerks[k]]
        z, v, a = _advance(z, v, a, jerks[k], durations[k])
        t = t + durations[k]
    return out + [z1s, t, ca.if_else(valid, 1.0, 0.0)]


def eval_expressions(plan: Any, t: Any) -> list[Any]:
    """``[z, zdot, zddot, zdddot]`` of a plan at time ``t`` since its start.

    Before ``t = 0`` the plan's start state with zero jerk, from ``T_total`` on rest at ``z1``;
    a NaN or infinite ``t`` gives NaN in all four (the controller then reports
    ``FAULT_REF``).

    Parameters
    ----------
    plan : casadi.SX
        Plan vector (:data:`PLAN_FIELDS`).
    t : casadi.SX
        Time since the plan's start, s.

    Returns
    -------
    list of casadi.SX
        Position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).

    """

    def seg(k: int) -> list[Any]:
        return [plan[_IDX[f"s{k}_{f}"]] for f, _, _ in _SEG_FIELDS]

    sel = seg(0)[:4] + [0.0]  # before the start: the start state, no jerk
    sel[0] = 0.0
    for k in range(N_SEG):
        c = t >= plan[_IDX[f"s{k}_t"]]
        sel = [ca.if_else(c, x, y) for x, y in zip(seg(k), sel, strict=True)]
    c = t >= plan[_IDX["T_total"]]
    sel = [
        ca.if_else(c, x, y)
        for x, y in zip([plan[_IDX["T_total"]], plan[_IDX["z1"]], 0.0, 0.0, 0.0], sel, strict=True)
    ]
    t_k, z, v, a, jerk = sel
    tau = ca.fmax(t - t_k, 0.0)
    poison = (t - 0.5 * t) - 0.5 * t  # 0 for a finite t, NaN otherwise
    zz, vv, aa = _advance(z, v, a, jerk, tau)
    return [zz + poison, vv + poison, aa + poison, jerk + poison]


@disk_cached
def build_traj_replan() -> ca.Function:
    """CasADi function ``traj_replan(now, z1, v_max, a_max, j_max) -> plan``.

    ``now = [z, zdot, zddot, zdddot]`` is a reference sample (``signals.REF`` layout; the jerk
    is not used): the plan starts from its position, velocity and acceleration.
    """
    now = ca.SX.sym("now", 4)
    names = ["z1", "v_max", "a_max", "j_max"]
    z1, v, a, j = (ca.SX.sym(n) for n in names)
    plan = ca.vertcat(*replan_expressions(now[0], now[1], now[2], z1, v, a, j))
    return ca.Function(
        "traj_replan",
        [now, z1, v, a, j],
        [plan],
        ["now", *names],
        ["plan"],
        {"live_variables": False},
    )


@disk_cached
def build_traj_plan() -> ca.Function:
    """CasADi function ``traj_plan(z0, z1, v_max, a_max, j_max) -> plan`` (from rest)."""
    names = ["z0", "z1", "v_max", "a_max", "j_max"]
    z0, z1, v, a, j = (ca.SX.sym(n) for n in names)
    plan = ca.vertcat(*replan_expressions(z0, 0.0, 0.0, z1, v, a, j))
    return ca.Function(
        "traj_plan", [z0, z1, v, a, j], [plan], names, ["plan"], {"live_variables": False}
    )


@disk_cached
def build_traj_eval() -> ca.Function:
    """CasADi function ``traj_eval(plan, t) -> ref`` with ``ref = [z, zdot, zddot, zdddot]``."""
    return traj_eval_function(eval_expressions, PLAN_SIZE)


def traj_eval_function(expressions: Callable[[Any, Any], list[Any]], plan_size: int) -> ca.Function:
    """``traj_eval(plan, t) -> ref`` of a planner's evaluation ``expressions(plan, t)``.

    Parameters
    ----------
    expressions : callable
        ``(plan, t) -> [z, zdot, zddot, zdddot]`` on CasADi SX.
    plan_size : int
        Length of the planner's plan vector.

    Returns
    -------
    casadi.Function
        SX function, ``live_variables`` off, valid for any ``t`` (relative to the move start).
    """
    plan = ca.SX.sym("plan", plan_size)
    t = ca.SX.sym("t")
    ref = ca.vertcat(*expressions(plan, t))
    return ca.Function(
        "traj_eval", [plan, t], [ref], ["plan", "t"], ["ref"], {"live_variables": False}
    )


def replan_move(
    z0: float,
    v0: float,
    a0: float,
    z1: float,
    limits: KinematicLimits | tuple[float, float, float],
) -> np.ndarray:
    """Plan from the state ``(z0, v0, a0)`` to rest at ``z1`` (validated ``traj_replan``).

    Parameters
    ----------
    z0, v0, a0 : float
        Current position (m), velocity (m/s) and acceleration (m/s^2); any values (a state
        outside the limits is braked first).
    z1 : float
        Target position, m.
    limits : KinematicLimits or (v_max, a_max, j_max)
        Kinematic limits.

    Returns
    -------
    numpy.ndarray
        Plan vector, :data:`PLAN_FIELDS` layout.

    Raises
    ------
    TrajectoryError
        For a non-finite state or target, or a limit outside :data:`LIMIT_RANGE`.

    """
    st = [check_finite(n, x) for n, x in (("z0", z0), ("v0", v0), ("a0", a0), ("z1", z1))]
    lim = as_limits(limits)
    now = np.array([st[0], st[1], st[2], 0.0])
    out = build_traj_replan()(now, st[3], lim.v_max, lim.a_max, lim.j_max)
    return np.asarray(out, float).ravel()


def plan_move(
    z0: float, z1: float, limits: KinematicLimits | tuple[float, float, float]
) -> np.ndarray:
    """Plan a rest-to-rest move ``z0 -> z1`` (validated ``traj_plan``).

    Parameters
    ----------
    z0, z1 : float
        Start and end position, m.
    limits : KinematicLimits or (v_max, a_max, j_max)
        Kinematic limits.

    Returns
    -------
    numpy.ndarray
        Plan vector, :data:`PLAN_FIELDS` layout.

    Raises
    ------
    TrajectoryError
        For a non-finite position or a limit outside :data:`LIMIT_RANGE`.

    """
    return plan_with(build_traj_plan(), z0, z1, limits)


def plan_with(
    traj_plan: ca.Function,
    z0: float,
    z1: float,
    limits: KinematicLimits | tuple[float, float, float],
) -> np.ndarray:
    """A planner's ``traj_plan(z0, z1, v_max, a_max, j_max)`` on validated numbers.

    Raises
    ------
    TrajectoryError
        For a non-finite position or a limit outside :data:`LIMIT_RANGE`.
    """
    z0f, z1f = check_finite("z0", z0), check_finite("z1", z1)
    lim = as_limits(limits)
    out = traj_plan(z0f, z1f, lim.v_max, lim.a_max, lim.j_max)
    return np.asarray(out, float).ravel()


def plan_field(
    plan: np.ndarray, name: str, fields: tuple[tuple[str, str, str], ...] = PLAN_FIELDS
) -> float:
    """Value of the entry ``name`` of a numeric plan laid out as ``fields``."""
    if fields is PLAN_FIELDS:
        return float(plan[_IDX[name]])
    return float(plan[[f[0] for f in fields].index(name)])


def segment_durations(plan: np.ndarray) -> np.ndarray:
    """Durations (s) of the :data:`N_SEG` segments of a numeric plan."""
    starts = np.array([plan[_IDX[f"s{k}_t"]] for k in range(N_SEG)] + [plan[_IDX["T_total"]]])
    return np.diff(starts)


def eval_plan(
    plan: np.ndarray, t: np.ndarray | float, evaluator: ca.Function | None = None
) -> np.ndarray:
    """Evaluate ``traj_eval`` at many times.

    Parameters
    ----------
    plan : numpy.ndarray
        Plan vector from :func:`plan_move` or :func:`replan_move`.
    t : array_like
        Times since the start of the plan, s.
    evaluator : casadi.Function, optional
        Another planner's ``traj_eval(plan, t)`` of the same signature (default: this one's,
        :func:`build_traj_eval`).

    Returns
    -------
    numpy.ndarray
        Shape (len(t), 4): z, zdot, zddot, zdddot.

    """
    tt = np.atleast_1d(np.asarray(t, float)).ravel()
    if tt.size == 0:
        return np.zeros((0, 4))
    fn = evaluator if evaluator is not None else build_traj_eval()
    out = fn(np.asarray(plan, float).reshape(-1, 1), tt.reshape(1, -1))
    return np.asarray(out, float).reshape(4, tt.size).T


@dataclass(frozen=True)
class TrajectorySamples:
    """A sampled reference: time and the four derivatives, one row per sample.

    Attributes
    ----------
    t, z, zdot, zddot, zdddot : numpy.ndarray
        Time (s), position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).
    plan : numpy.ndarray
        The plan that produced them (:data:`PLAN_FIELDS`).

    """

    t: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    zddot: np.ndarray
    zdddot: np.ndarray
    plan: np.ndarray

    @property
    def ref(self) -> np.ndarray:
        """(N, 4) array ``[z_d, zdot_d, zddot_d, zdddot_d]`` (:data:`pamgen.model.signals.REF`)."""
        return np.column_stack([self.z, self.zdot, self.zddot, self.zdddot])

    @property
    def moving(self) -> np.ndarray:
        """Boolean mask of the samples where the reference velocity or acceleration is nonzero."""
        return (np.abs(self.zdot) > 0.0) | (np.abs(self.zddot) > 0.0)


def sample_move(
    z0: float,
    z1: float,
    limits: KinematicLimits | tuple[float, float, float],
    Ts: float,
    t_end: float,
    t_start: float = 0.0,
) -> TrajectorySamples:
    """Sample a move from ``z0`` to ``z1`` starting at ``t_start`` on the grid ``k Ts``.

    Parameters
    ----------
    z0, z1 : float
        Start and end position, m.
    limits : KinematicLimits or (v_max, a_max, j_max)
        Kinematic limits.
    Ts : float
        Sample period, s (> 0).
    t_end : float
        Last time of the grid, s (>= 0); included when it lies on the grid.
    t_start : float, optional
        Start time of the move, s; the reference rests at ``z0`` before it.

    Returns
    -------
    TrajectorySamples
        ``t = k Ts`` for ``k = 0 .. floor(t_end / Ts)``.

    Raises
    ------
    TrajectoryError
        For invalid limits, a non-positive ``Ts`` or a negative ``t_end``.

    """
    _check_positive("Ts", Ts)
    t_end_f = check_finite("t_end", t_end)
    t_start_f = check_finite("t_start", t_start)
    if t_end_f < 0.0:
        raise TrajectoryError(f"t_end must be >= 0, got {t_end!r}")
    plan = plan_move(z0, z1, limits)
    n = int(math.floor(t_end_f / Ts + 1e-9)) + 1
    t = np.arange(n) * float(Ts)
    ref = eval_plan(plan, t - t_start_f)
    return TrajectorySamples(t, ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3], plan)
