"""The previous planner (smootherstep ramps, rest to rest), kept as the jerk-continuous reference.

Used by ``tools/planner_evidence.py`` to compare the jerk steps of the time-optimal planner
(:mod:`pamgen.model.trajectory`) with this profile; not generated to C.

Point-to-point reference planner under velocity, acceleration and jerk limits.

The velocity rises from 0 to a cruise value ``v_c`` along the quintic *smootherstep*
``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` over ``T_a``, cruises for ``T_c >= 0`` and falls
back to 0 symmetrically.  ``s'`` and ``s''`` vanish at both ends of a ramp, so position,
velocity, acceleration *and jerk* are continuous everywhere (the jerk feed-forward of eq. 34 has
no jumps).  Peaks of one ramp: ``|a| = 1.875 v_c / T_a`` (at tau = 1/2) and
``|j| = (10/sqrt(3)) v_c / T_a^2`` (at tau = 1/2 -+ 1/(2 sqrt 3)).

Both steps are CasADi SX functions built from the ops the C printer supports (arithmetic,
``sqrt``, constant powers, ``fmin``/``fmax``, ``fabs``, ``sign``, comparisons, logic,
``if_else``), with ``live_variables`` off, so they can be generated to C (``pam_traj``):

* :func:`build_traj_plan`: ``traj_plan(z0, z1, v_max, a_max, j_max) -> plan``,
  the :data:`PLAN_FIELDS` vector;
* :func:`build_traj_eval`: ``traj_eval(plan, t) -> [z, zdot, zddot, zdddot]`` for any ``t``
  (``t`` relative to the start of the move; at rest at ``z0`` before, at ``z1`` after).

:func:`plan_move` validates its input as the time-optimal planner's does (the checks,
:class:`~pamgen.model.trajectory.KinematicLimits` and :class:`TrajectoryError` are that
module's); evaluate a plan with ``pamgen.model.trajectory.eval_plan(plan, t, build_traj_eval())``
and read its fields with ``plan_field(plan, name, PLAN_FIELDS)``.  Derivation and choices:
``docs/trajectory.md``.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.trajectory import (
    KinematicLimits,
    TrajectoryError,
    plan_with,
    traj_eval_function,
)

__all__ = ["PLAN_FIELDS", "TrajectoryError", "build_traj_eval", "build_traj_plan", "plan_move"]

#: layout of the plan vector returned by ``traj_plan`` (name, unit, meaning)
PLAN_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("z0", "m", "start position"),
    ("z1", "m", "end position (equals z0 when the plan is invalid)"),
    ("v_c", "m/s", "cruise speed (unsigned)"),
    ("T_a", "s", "duration of each velocity ramp"),
    ("T_c", "s", "duration of the cruise"),
    ("T_total", "s", "duration of the move, 2 T_a + T_c"),
    ("valid", "1", "1 if inputs finite and limits > 0, else 0 (hold z0, or 0 if z0 is bad)"),
)
PLAN_SIZE = len(PLAN_FIELDS)

#: peak of s'(tau), a_peak = ACC_PEAK * v_c / T_a
ACC_PEAK = 1.875
#: peak of |s''(tau)|, j_peak = JERK_PEAK * v_c / T_a^2
JERK_PEAK = 10.0 / math.sqrt(3.0)
#: |x| above this counts as non-finite in the symbolic plan
FINITE_LIMIT = 1.0e30
#: floor of denominators (s or m/s) so that a zero-length move never divides by zero
#: (a normal number in single precision too, so a float build of the C keeps it nonzero)
TINY = 1.0e-30


def _horner(coeffs: tuple[float, ...], x: Any) -> Any:
    """sum_i coeffs[i] x^i."""
    acc: Any = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x + c
    return acc


# the ramp shape and its integral/derivatives, ascending coefficients in tau
_S_INT = (0.0, 0.0, 0.0, 0.0, 2.5, -3.0, 1.0)  # S(tau) = int_0^tau s, S(1) = 1/2
_S = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)  # s(tau)
_S_D1 = (0.0, 0.0, 30.0, -60.0, 30.0)  # s'(tau) = 30 tau^2 (1 - tau)^2
_S_D2 = (0.0, 60.0, -180.0, 120.0)  # s''(tau) = 60 tau (1 - tau)(1 - 2 tau)


def ramp_shape(tau: Any) -> tuple[Any, Any, Any, Any]:
    """Smootherstep ramp: ``(S, s, s', s'')`` at ``tau`` in [0, 1].

    Parameters
    ----------
    tau : float, numpy.ndarray or casadi.SX
        Normalised time of the ramp.

    Returns
    -------
    tuple
        ``S = int_0^tau s``, ``s``, ``ds/dtau``, ``d2s/dtau2``.

    """
    return (_horner(_S_INT, tau), _horner(_S, tau), _horner(_S_D1, tau), _horner(_S_D2, tau))


def plan_expressions(z0: Any, z1: Any, v_max: Any, a_max: Any, j_max: Any) -> list[Any]:
    """Build the plan (:data:`PLAN_FIELDS`) as symbolic expressions of the inputs.

    The cruise speed is ``v_c = min(v_max, sqrt(D a_max / 1.875),
    (D^2 j_max / (10/sqrt 3))^(1/3))``: the two roots solve ``v_c T_a(v_c) = D`` in the
    acceleration- and jerk-limited regimes of ``T_a(v) = max(1.875 v / a_max,
    sqrt((10/sqrt 3) v / j_max))``; the smaller one is the root of the max.  When ``v_max`` is
    the smallest the move has a cruise ``T_c = D / v_c - T_a >= 0``.

    Parameters
    ----------
    z0, z1 : casadi.SX
        Start and end position, m.
    v_max, a_max, j_max : casadi.SX
        Kinematic limits, m/s, m/s^2, m/s^3.

    Returns
    -------
    list of casadi.SX
        One expression per :data:`PLAN_FIELDS` entry.

    """

    def finite(x: Any) -> Any:
        return ca.fabs(x) <= FINITE_LIMIT

    valid = ca.logic_and(
        ca.logic_and(
            ca.logic_and(finite(z0), finite(z1)), ca.logic_and(finite(v_max), finite(a_max))
        ),
        ca.logic_and(
            ca.logic_and(finite(j_max), v_max > 0.0), ca.logic_and(a_max > 0.0, j_max > 0.0)
        ),
    )
    z0s = ca.if_else(finite(z0), z0, 0.0)
    z1s = ca.if_else(valid, z1, z0s)
    vm = ca.if_else(valid, v_max, 1.0)
    am = ca.if_else(valid, a_max, 1.0)
    jm = ca.if_else(valid, j_max, 1.0)
    k_a = ACC_PEAK / am  # T_a = k_a v in the acceleration-limited regime
    k_j = JERK_PEAK / jm  # T_a = sqrt(k_j v) in the jerk-limited regime
    dist = ca.fabs(z1s - z0s)
    v_acc = ca.sqrt(dist / k_a)
    v_jerk = (dist * dist / k_j) ** (1.0 / 3.0)
    v_c = ca.fmin(vm, ca.fmin(v_acc, v_jerk))
    t_a = ca.fmax(k_a * v_c, ca.sqrt(k_j * v_c))
    t_c = ca.fmax(dist / ca.fmax(v_c, TINY) - t_a, 0.0)
    return [z0s, z1s, v_c, t_a, t_c, 2.0 * t_a + t_c, ca.if_else(valid, 1.0, 0.0)]


def eval_expressions(plan: Any, t: Any) -> list[Any]:
    """Evaluate ``[z, zdot, zddot, zdddot]`` of a plan at time ``t`` since the move's start.

    Parameters
    ----------
    plan : casadi.SX
        Plan vector (:data:`PLAN_FIELDS`).
    t : casadi.SX
        Time since the start of the move, s (any sign).

    Returns
    -------
    list of casadi.SX
        Position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).

    """
    z0, z1, v_c, t_a, t_c, t_total = (plan[i] for i in range(6))
    sgn = ca.sign(z1 - z0)
    ta_safe = ca.fmax(t_a, TINY)
    v = sgn * v_c
    acc_scale = v / ta_safe
    jerk_scale = acc_scale / ta_safe
    # accelerating ramp, anchored at z0
    S1, s1, d1, dd1 = ramp_shape(t / ta_safe)
    ramp_up = [z0 + v * t_a * S1, v * s1, acc_scale * d1, jerk_scale * dd1]
    # cruise, anchored at the end of the first ramp
    cruise = [z0 + v * (0.5 * t_a + (t - t_a)), v, 0.0, 0.0]
    # decelerating ramp: time-reversed first ramp, anchored at z1 (exact end position)
    S2, s2, d2, dd2 = ramp_shape((t_total - t) / ta_safe)
    ramp_down = [z1 - v * t_a * S2, v * s2, -acc_scale * d2, jerk_scale * dd2]
    before = [z0, 0.0, 0.0, 0.0]
    after = [z1, 0.0, 0.0, 0.0]
    out = []
    for k in range(4):
        e = ca.if_else(t < t_total, ramp_down[k], after[k])
        e = ca.if_else(t < t_a + t_c, cruise[k], e)
        e = ca.if_else(t < t_a, ramp_up[k], e)
        out.append(ca.if_else(t <= 0.0, before[k], e))
    return out


@cache
def build_traj_plan() -> ca.Function:
    """CasADi function ``traj_plan(z0, z1, v_max, a_max, j_max) -> plan``.

    Returns
    -------
    casadi.Function
        SX function, ``live_variables`` off; ``plan`` has :data:`PLAN_SIZE` entries.  Invalid
        inputs give ``valid = 0`` and a plan that holds ``z0`` (no exception in C).

    """
    names = ["z0", "z1", "v_max", "a_max", "j_max"]
    syms = [ca.SX.sym(n) for n in names]
    plan = ca.vertcat(*plan_expressions(*syms))
    return ca.Function("traj_plan", syms, [plan], names, ["plan"], {"live_variables": False})


@cache
def build_traj_eval() -> ca.Function:
    """CasADi function ``traj_eval(plan, t) -> ref`` of this planner (``traj_eval_function``)."""
    return traj_eval_function(eval_expressions, PLAN_SIZE)


def plan_move(
    z0: float, z1: float, limits: KinematicLimits | tuple[float, float, float]
) -> np.ndarray:
    """Plan one move of this planner, validated as the time-optimal one's (``plan_with``)."""
    return plan_with(build_traj_plan(), z0, z1, limits)
