"""The reference governor's tracker: a jerk-limited motion toward a target, inside the envelope.

Used by :mod:`pamgen.model.governor` while the caller's reference does not pass.  The governed
reference (z, z', z'') is a triple integrator of its jerk, driven by

* a **braking curve** on the position error: the largest velocity relative to the target from
  which a braking at :data:`BRAKE_SHARE` of the acceleration and jerk limits (a trapezoidal
  acceleration) stops at it, ``v = sqrt(q^2 + 2 a_b |e|) - q`` with ``q = a_b^2 / (2 j_b)``;
  ``a_b`` is also bounded by ``sqrt(j_b |v_rel|)``, the deceleration a jerk-limited braking
  from the present relative speed reaches (a triangular acceleration): near the target the
  curve is as steep as the jerk allows;
* inside it, the discrete time-optimal filter of Zanasi, Guarino Lo Bianco and Tonielli
  ("Nonlinear filters for the generation of smooth trajectories", Automatica 36, 2000) on the
  velocity and acceleration errors, with the target's jerk fed forward once the governed
  reference has joined it;
* the same braking curve toward either end of the operating range bounds the velocity: a
  target that runs beyond an end (clamped there) is not reached still moving.

Every limit is the envelope at the governed sample (:func:`limits`, from
:func:`pamgen.model.envelope.requirement`): the pressure limits bound the acceleration, the
valve's usable flow the jerk (and, for a steady motion, the velocity).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model.envelope import requirement
from pamgen.model.logic import clip

#: fraction of the usable flow a steady velocity of the governed reference may take
VELOCITY_FLOW_SHARE = 1.0
#: share of the acceleration and jerk limits the braking curve plans with (the rest absorbs the
#: inner filter's lag: no overshoot)
BRAKE_SHARE = 0.5
#: share of the acceleration and jerk limits the braking toward an end of the range plans with
#: (more than BRAKE_SHARE, so that a sine turning before the end is not clipped; measured with
#: the pass test braking at the same share, benchmarks.bench_governor: 0.5 shifted a +-100 mm
#: sine at 1 Hz by 11 mm, 1.0 gave the grid a worst mean offset of 6.24 mm, 0.75 5.59 mm)
WALL_SHARE = 0.75
#: below this relative speed the braking curve plans with the acceleration reached from it, m/s
BRAKE_SPEED_FLOOR_M_PER_S = 5.0e-3
#: the inner filter keeps the acceleration within this multiple of the braking curve's of the
#: target's (its lag then stays inside the braking curve's margin)
INNER_ACCEL_FACTOR = 2.0
#: beyond the target's velocity, the tracker may close on it at this speed, m/s
CATCH_UP_M_PER_S = 0.1
#: within this distance of its target the tracker feeds the target's jerk forward, m
NEAR_M = 1.0e-3
#: the limits never fall below these (a tracker with no authority could not brake), SI
LIMIT_FLOORS = {"v": 1.0e-4, "a": 1.0e-3, "j": 1.0e-3}


def sign(x: Any) -> Any:
    """-1, 0 or 1 (a select: no library call)."""
    return ca.if_else(x > 0.0, 1.0, ca.if_else(x < 0.0, -1.0, 0.0))


@dataclass(frozen=True)
class Limits:
    """The envelope around one reference sample (symbolic), each in SI units.

    Attributes
    ----------
    a_lo, a_hi : Any
        Accelerations whose pressure is inside [pressure_min, pressure_max], widened to
        include 0, m/s^2: holding is never a reason to move the reference (a load the model
        cannot hold there within the limits is the law's PRESSURE_LIMITED; shaping the
        reference in time cannot change it).
    j_lo, j_hi : Any
        Jerks whose mass flow, at the sample's acceleration, is inside the usable flow, m/s^3.
    v_lo, v_hi : Any
        Velocities whose steady flow (the load held) is :data:`VELOCITY_FLOW_SHARE` of the
        usable flow, m/s.
    """

    a_lo: Any
    a_hi: Any
    j_lo: Any
    j_hi: Any
    v_lo: Any
    v_hi: Any


def limits(prm: Any, z: Any, zdot: Any, zddot: Any, use: tuple[Any, Any]) -> Limits:
    """The envelope around a sample at (z, z', z''), with the usable flow ``use`` (out, in).

    :func:`pamgen.model.envelope.requirement` solved for the acceleration (the pressure limits)
    and for the jerk (the usable flow), kg/s each for ``use``.
    """
    c = prm.controller
    req = requirement(z, zdot, prm)
    inv_pa = 1.0 / req.p_a
    inv_mj = 1.0 / req.m_j
    base = req.m_c + req.m_a * zddot
    per_v = VELOCITY_FLOW_SHARE / ca.fmax(req.m_v, 1.0e-9)
    return Limits(
        a_lo=ca.fmin((c.pressure_min_Pa - req.p_c) * inv_pa, 0.0),
        a_hi=ca.fmax((c.pressure_max_Pa - req.p_c) * inv_pa, 0.0),
        j_lo=(use[0] - base) * inv_mj,
        j_hi=(use[1] - base) * inv_mj,
        v_lo=per_v * use[0],
        v_hi=per_v * use[1],
    )


def zanasi_jerk(
    e_v: Any, e_a: Any, a_max: Any, j_max: Any, j_down: Any, j_up: Any, T: float
) -> Any:
    """The jerk of the discrete time-optimal filter that brings (e_v, e_a) to rest, m/s^3.

    The second-order filter of Zanasi et al. (module docstring) on the velocity error ``e_v``
    (m/s) and the acceleration error ``e_a`` (m/s^2), with |jerk| <= ``j_max`` and |e_a| <=
    ``a_max`` (no jerk that would push ``e_a`` beyond it).  Its switching curve is planned with
    ``j_max``; far from it (saturated) the filter uses the authority of the side it pushes to,
    ``j_down`` (>= j_max, for a negative jerk) or ``j_up``.
    """
    tu = T * j_max
    zz = (e_v / T + 0.5 * e_a) / tu
    zd = e_a / tu
    m = ca.floor(0.5 * (1.0 + ca.sqrt(1.0 + 8.0 * ca.fabs(zz))))
    sigma = zd + zz / m + 0.5 * (m - 1.0) * sign(zz)
    push = 0.5 * (1.0 + sign(e_a * sign(sigma) + a_max - tu))
    bound = ca.if_else(
        sigma >= 1.0, j_down, ca.if_else(sigma <= -1.0, j_up, j_max * ca.fabs(sigma))
    )
    return -sign(sigma) * bound * push


def _authority(lim: Limits, share: float) -> tuple[Any, Any, Any]:
    """The tracker's authority inside ``lim``: (h_j, j_b, a_share).

    ``h_j`` is a quarter of the jerk interval (the interval keeps it on either side of a jerk:
    when it excludes 0, the motion must change that way, and braking is always possible);
    ``j_b`` and ``a_share`` are ``share`` (:data:`BRAKE_SHARE` toward a target,
    :data:`WALL_SHARE` toward an end) of the jerk and of the acceleration that remain around
    the centred 0 (at a load the model holds only at pressure_max, a_hi is 0:
    the authority is then the quarter of the interval that moves it away from there).
    """
    a_lo, a_hi, j_lo, j_hi = lim.a_lo, lim.a_hi, lim.j_lo, lim.j_hi
    h_j = 0.25 * ca.fmax(j_hi - j_lo, LIMIT_FLOORS["j"])
    j_c0 = clip(0.0, j_lo + h_j, j_hi - h_j)
    j_b = share * ca.fmin(j_hi - j_c0, j_c0 - j_lo)
    h_a = 0.25 * ca.fmax(a_hi - a_lo, LIMIT_FLOORS["a"])
    a_c0 = clip(0.0, a_lo + h_a, a_hi - h_a)
    return h_j, j_b, share * ca.fmin(a_hi - a_c0, a_c0 - a_lo)


@dataclass(frozen=True)
class RangeSpeeds:
    """The velocities from which the braking toward an end still stops inside the range.

    Attributes
    ----------
    lo, hi : Any
        Lowest (toward z_lo, <= 0) and highest (toward z_hi, >= 0) velocity, m/s.
    slope_lo, slope_hi : Any
        Their braking curves' slope d speed / d distance there, 1/s.
    """

    lo: Any
    hi: Any
    slope_lo: Any
    slope_hi: Any


def range_speeds(lim: Limits, z: Any, v: Any, ends: tuple[Any, Any]) -> RangeSpeeds:
    """The braking curves of a sample at ``z`` moving at ``v`` toward either end of ``ends``.

    The braking toward an end: :data:`WALL_SHARE` of the authority (:func:`_authority`), its
    deceleration also bounded by what a jerk-limited braking from the speed ``v`` reaches, as
    toward a target; the largest speed toward an end from which it stops there is
    ``sqrt(q^2 + 2 a_w d) - q``.
    """
    a_w, q = _end_braking(lim, v)
    root_lo = ca.sqrt(q * q + 2.0 * a_w * ca.fmax(z - ends[0], 0.0))
    root_hi = ca.sqrt(q * q + 2.0 * a_w * ca.fmax(ends[1] - z, 0.0))
    return RangeSpeeds(q - root_lo, root_hi - q, a_w / root_lo, a_w / root_hi)


def _end_braking(lim: Limits, v: Any) -> tuple[Any, Any]:
    """The braking toward an end from the speed ``v``: a_w and q = a_w^2 / (2 j_b)."""
    _, j_b, a_share = _authority(lim, WALL_SHARE)
    a_w = ca.fmin(a_share, ca.sqrt(j_b * ca.fmax(ca.fabs(v), BRAKE_SPEED_FLOOR_M_PER_S)))
    return a_w, a_w * a_w / (2.0 * j_b)


def stops_in_range(lim: Limits, z: Any, v: Any, a: Any, ends: tuple[Any, Any]) -> Any:
    """Whether the rig can still stop a sample (z, v, a) before the end it heads to, a flag.

    Either a braking with the whole envelope toward that end stops it (the acceleration and
    the jerk of ``lim`` that move away from the end, the deceleration also bounded by what a
    jerk-limited braking from ``v`` reaches: ``v^2 + 2 q |v| <= 2 a_s d``, the squared form
    of ``|v| <= sqrt(q^2 + 2 a_s d) - q``), or the sample's own deceleration does, held
    (``v^2 <= 2 dec d``: a sine near its turning point, a planned move's braking).  ``d`` is
    the distance to that end.  The pass-through test: the tracker, which brakes within
    :data:`WALL_SHARE` of the envelope, takes over from a sample that fails it.  No square
    root but one, one end: cheap enough for every sample.
    """
    down = v < 0.0
    a_s = ca.fmax(ca.if_else(down, lim.a_hi, -lim.a_lo), LIMIT_FLOORS["a"])
    j_s = ca.fmax(ca.if_else(down, lim.j_hi, -lim.j_lo), LIMIT_FLOORS["j"])
    a_s = ca.fmin(a_s, ca.sqrt(j_s * ca.fmax(ca.fabs(v), BRAKE_SPEED_FLOOR_M_PER_S)))
    q = a_s * a_s / (2.0 * j_s)
    d = ca.fmax(ca.if_else(down, z - ends[0], ends[1] - z), 0.0)
    dec = ca.if_else(down, a, -a)
    return ca.logic_or(v * v + 2.0 * q * ca.fabs(v) <= 2.0 * a_s * d, v * v <= 2.0 * dec * d)


def track(
    now: tuple[Any, Any, Any],
    target: tuple[Any, Any, Any, Any],
    lim: Limits,
    T: float,
    ends: tuple[Any, Any],
) -> Any:
    """The jerk that moves the governed sample ``now`` toward ``target``, m/s^3.

    Parameters
    ----------
    now : tuple
        The governed sample (z [m], z' [m/s], z'' [m/s^2]).
    target : tuple
        The target (z [m], z' [m/s], z'' [m/s^2], z''' [m/s^3]).
    lim : Limits
        The envelope at ``now``.
    T : float
        Sample period, s.
    ends : tuple
        The range (z_lo, z_hi), m: the governed sample moves toward an end no faster than its
        braking curve stops at it.

    Returns
    -------
    casadi.SX
        The jerk of this sample, inside [lim.j_lo, lim.j_hi].
    """
    z_g, v_g, a_g = now
    z_t, v_t, a_t, j_t = target
    a_lo, a_hi, j_lo, j_hi = lim.a_lo, lim.a_hi, lim.j_lo, lim.j_hi
    h_j, j_b, a_share = _authority(lim, BRAKE_SHARE)

    def centre(j: Any) -> Any:
        return clip(j, j_lo + h_j, j_hi - h_j)

    a_b = ca.fmin(a_share, ca.sqrt(j_b * ca.fmax(ca.fabs(v_g - v_t), BRAKE_SPEED_FLOOR_M_PER_S)))
    e_z = z_t - z_g
    q = a_b * a_b / (2.0 * j_b)
    root = ca.sqrt(q * q + 2.0 * a_b * ca.fabs(e_z))
    v_lin = v_t + sign(e_z) * (root - q)
    # a target that fits may move faster than a steady motion could (its jerk can lower the
    # flow it needs): its own velocity, and a catch-up speed beyond it, are inside the limits
    v_min = ca.fmin(ca.fmin(lim.v_lo, -LIMIT_FLOORS["v"]), v_t - CATCH_UP_M_PER_S)
    v_max = ca.fmax(ca.fmax(lim.v_hi, LIMIT_FLOORS["v"]), v_t + CATCH_UP_M_PER_S)
    v_des = clip(v_lin, v_min, v_max)
    free = v_des == v_lin
    a_des = ca.if_else(free, a_t + a_b / root * (v_t - v_g), 0.0)
    # the range's ends: toward an end no faster than the same braking curve stops at it (a
    # target that runs beyond an end, clamped there, would otherwise be reached still
    # moving), followed along the curve as toward the target
    w = range_speeds(lim, z_g, v_g, ends)
    at_lo = v_des < w.lo
    at_hi = v_des > w.hi
    a_des = ca.if_else(at_lo, -w.slope_lo * v_g, ca.if_else(at_hi, -w.slope_hi * v_g, a_des))
    v_des = ca.if_else(at_lo, w.lo, ca.if_else(at_hi, w.hi, v_des))
    a_des = clip(a_des, a_lo, a_hi)
    free = ca.logic_and(free, v_des == v_lin)
    # the target's jerk is fed forward only once the governed reference has joined it
    near = ca.logic_and(free, ca.fabs(e_z) <= NEAR_M)
    j_c = centre(ca.if_else(near, j_t, 0.0))
    j_u = ca.fmin(j_hi - j_c, j_c - j_lo)
    e_a = a_g - a_des
    u = zanasi_jerk(v_g - v_des, e_a, INNER_ACCEL_FACTOR * a_b, j_u, j_c - j_lo, j_hi - j_c, T)
    return clip(j_c + u, j_lo, j_hi)
