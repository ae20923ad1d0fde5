"""Time-optimal jerk-limited profile from any state to a target at rest (symbolic, CasADi SX).

The planning math of :mod:`pamgen.model.trajectory`, written once as SX expressions so that the
same graph is evaluated in Python and printed to C (``pam_traj_replan``).  Derivation, profile
families and safeguards: ``docs/trajectory.md`` section 1.

Outline (``j``, ``A``, ``V``: jerk, acceleration, velocity limits, all > 0):

1. **Brake** (Ruckig's ``BrakeProfile``, Berscheid & Kroeger 2021): a state that cannot avoid
   exceeding a limit (``|a0| > A``, ``|v0| > V``, or ``v0 + a0|a0|/(2j)`` beyond ``+-V``) is
   brought within the limits as fast as the jerk allows: one segment at jerk ``-+j`` and one at
   constant acceleration.
2. **Direction** ``sigma``: ``D_stop`` is the displacement of the time-optimal stop from the
   braked state; the move is planned in the frame mirrored by ``sigma = sign(D - D_stop)`` (with
   ``sigma = +1`` at equality), where the remaining displacement ``D >= D_stop``.
3. **Family** (in that frame): an *arc* of jerk ``+j`` (then constant ``A`` once ``a = A``) of
   duration ``lam``, then the time-optimal stop that starts with jerk ``-j``
   (``-j``; constant ``-A`` if reached; ``+j``), with a cruise at ``V`` inserted once the peak
   velocity reaches ``V``.  The displacement ``P(lam)`` is continuous and increasing on
   ``[lam_0, lam_V]`` (``lam_0``: the stop is the direct stop, ``P = D_stop``; ``lam_V``: the
   peak velocity is ``V``), so ``P(lam) = D`` has one root there, or the move cruises.
4. **Solve**: the root is bracketed by the family's breakpoints (where a plateau starts), then
   refined by :data:`N_SOLVE` safeguarded Newton-bisection steps (a fixed count: the graph has
   no data-dependent loop).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import casadi as ca

#: floor of denominators (a normal number in single precision too)
TINY = 1.0e-30
#: Newton-bisection steps of the root solve (fixed count; docs/trajectory.md "Solve")
N_SOLVE = 5
#: geometric bisection steps before them (each halves the bracket's log-width)
N_GEO = 6
#: lower end of the geometric search, relative to the bracket width
GEO_FLOOR = 2.0**-40


def _pos(x: Any) -> Any:
    return ca.fmax(x, 0.0)


def _ife(c: Any, a: Any, b: Any) -> Any:
    return ca.if_else(c, a, b)


class Stop(NamedTuple):
    """Time-optimal stop that starts with jerk ``-j`` from ``(v, a)`` (``v + a|a|/2j >= 0``)."""

    t_down: Any  # jerk -j, a: a -> -a2
    t_flat: Any  # a = -a2 (= -A when the plateau is reached)
    t_up: Any  # jerk +j, a: -a2 -> 0
    a2: Any
    dist: Any


def stop_down_first(v: Any, a: Any, j: Any, amax: Any) -> Stop:
    """Stop from ``(v, a)`` that starts with jerk ``-j``; displacement and segment times.

    Parameters
    ----------
    v, a : casadi.SX
        Velocity (m/s) and acceleration (m/s^2) at the start of the stop.
    j, amax : casadi.SX
        Jerk (m/s^3) and acceleration (m/s^2) limits.

    Returns
    -------
    Stop
        Segment durations (s), the peak deceleration ``a2`` (m/s^2) and the distance (m).

    """
    a2sq = _pos(0.5 * a * a + j * v)
    plateau = a2sq > amax * amax
    a2 = _ife(plateau, amax, ca.sqrt(a2sq))
    t_down = _pos((a + a2) / j)
    t_up = a2 / j
    # velocity left for the plateau: v + (a^2 - 2 a2^2) / 2j, spent at -A
    t_flat = _ife(plateau, _pos((v + 0.5 * a * a / j - amax * amax / j) / amax), 0.0)
    x_d = t_down * (v + t_down * (0.5 * a - t_down * j / 6.0))
    v1 = v + t_down * (a - 0.5 * j * t_down)
    x_f = t_flat * (v1 - 0.5 * a2 * t_flat)
    v2 = v1 - a2 * t_flat
    x_u = t_up * (v2 + t_up * (-0.5 * a2 + t_up * j / 6.0))
    return Stop(t_down, t_flat, t_up, a2, x_d + x_f + x_u)


def signed_stop_distance(v: Any, a: Any, j: Any, amax: Any) -> Any:
    """Displacement (m) of the time-optimal stop from ``(v, a)``, in either direction."""
    vs = v + 0.5 * a * ca.fabs(a) / j
    up = vs >= 0.0
    s = _ife(up, 1.0, -1.0)
    return s * stop_down_first(s * v, s * a, j, amax).dist


class Arc(NamedTuple):
    """State after ``lam`` seconds of jerk ``+j`` (then constant ``A``) from ``(v0, a0)``."""

    t_jerk: Any
    t_flat: Any
    x: Any
    v: Any
    a: Any


def arc(v0: Any, a0: Any, lam: Any, j: Any, amax: Any) -> Arc:
    """Advance ``(v0, a0)`` (``a0 <= A``) along the arc for ``lam >= 0`` seconds."""
    t_a = _pos((amax - a0) / j)
    t1 = ca.fmin(lam, t_a)
    t2 = _pos(lam - t_a)
    a1 = a0 + j * t1
    v1 = v0 + t1 * (a0 + 0.5 * j * t1)
    x1 = t1 * (v0 + t1 * (0.5 * a0 + t1 * j / 6.0))
    x2 = t2 * (v1 + 0.5 * a1 * t2)
    return Arc(t1, t2, x1 + x2, v1 + a1 * t2, a1)


def arc_time_to_vstop(v0: Any, a0: Any, w: Any, j: Any, amax: Any) -> Any:
    """Arc time at which ``v + a^2/2j`` (with ``a >= 0``) reaches ``w`` (clamped at 0)."""
    a_s = ca.sqrt(_pos(0.5 * a0 * a0 + j * (w - v0)))
    on_jerk = a_s <= amax
    t_a = _pos((amax - a0) / j)
    v_a = v0 + t_a * (a0 + 0.5 * j * t_a)
    t_flat = t_a + (w - 0.5 * amax * amax / j - v_a) / amax
    return _pos(_ife(on_jerk, (a_s - a0) / j, t_flat))


def family_distance(v0: Any, a0: Any, lam: Any, j: Any, amax: Any) -> Any:
    """``P(lam)``: displacement of arc(lam) followed by the down-first stop."""
    s = arc(v0, a0, lam, j, amax)
    return s.x + stop_down_first(s.v, s.a, j, amax).dist


class Main(NamedTuple):
    """Seven segments (durations, s) of the main profile in the sigma frame."""

    t: tuple[Any, ...]  # 7 durations
    jerk_sign: tuple[float, ...]  # +1, 0, -1, 0, -1, 0, +1 (times sigma j)
    residual: Any  # D - P(lam) after the solve (m), 0 with a cruise


MAIN_JERK = (1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0)


def family_distance_and_slope(v0: Any, a0: Any, lam: Any, j: Any, amax: Any) -> tuple[Any, Any]:
    """``P(lam)`` and its exact slope ``dP/dlam``, from the stop's own segment times.

    The stop from ``(v, a)`` covers ``S = v a / j + a^3 / 3j^2 + D(w)``, with ``w = v + a^2/2j``
    its velocity at ``a = 0`` and ``D`` the symmetric deceleration from ``w``: ``w^1.5 / sqrt(j)``
    without the plateau, ``(w^2 / A + w A / j) / 2`` with it.  Hence ``dD/dw = g = t_flat +
    1.5 t_up`` in both cases, ``dS/dv = a/j + g`` and ``dS/da = (v + a^2/j + a g) / j``.  Along
    the arc, ``(x, v, a)' = (v, a, j)`` on its jerk part and ``(v, A, 0)`` on its plateau, so
    ``dP/dlam = h (2 on the jerk part, 1 on the plateau)`` with ``h = v + a (a/j + g)``: a few
    operations instead of the derivative of the whole expression (docs/trajectory.md, "Solve").
    """
    s = arc(v0, a0, lam, j, amax)
    stp = stop_down_first(s.v, s.a, j, amax)
    g = stp.t_flat + 1.5 * stp.t_up
    h = s.v + s.a * (s.a / j + g)
    return s.x + stp.dist, _ife(s.t_flat > 0.0, h, 2.0 * h)


def _distance_and_slope() -> ca.Function:
    """``(lam, v0, a0, j, A) -> (P, dP/dlam)`` (SX; called on SX it inlines)."""
    lam, v0, a0, j, amax = (ca.SX.sym(n) for n in ("lam", "v0", "a0", "j", "amax"))
    p, dp = family_distance_and_slope(v0, a0, lam, j, amax)
    return ca.Function("dP", [lam, v0, a0, j, amax], [p, dp])


def _bracket(
    points: list[tuple[Any, Any]], lo: Any, p_lo: Any, hi: Any, p_hi: Any, dist: Any
) -> tuple[Any, Any, Any, Any]:
    """Narrow ``[lo, hi]`` (with ``P`` at both ends) to the breakpoints around ``P = dist``."""
    for lam, p in points:
        up = ca.logic_and(p <= dist, lam > lo)
        lo, p_lo = _ife(up, lam, lo), _ife(up, p, p_lo)
        down = ca.logic_and(p >= dist, lam < hi)
        hi, p_hi = _ife(down, lam, hi), _ife(down, p, p_hi)
    return lo, p_lo, hi, p_hi


def _secant(lo: Any, f_lo: Any, hi: Any, f_hi: Any) -> Any:
    """Regula-falsi point of ``[lo, hi]`` (``f_lo <= 0 <= f_hi``); the midpoint if flat."""
    den = f_hi - f_lo
    x = lo - f_lo * (hi - lo) / ca.fmax(den, TINY)
    return _ife(den > 0.0, ca.fmin(ca.fmax(x, lo), hi), 0.5 * (lo + hi))


def solve_family(v0: Any, a0: Any, dist: Any, j: Any, amax: Any, vmax: Any) -> Main:
    """Main profile from ``(v0, a0)`` (within the limits, ``dist >= D_stop``) to rest at ``dist``.

    Parameters
    ----------
    v0, a0 : casadi.SX
        Start velocity (m/s) and acceleration (m/s^2) in the sigma frame.
    dist : casadi.SX
        Displacement to the target (m), at least the direct stop's.
    j, amax, vmax : casadi.SX
        Limits.

    Returns
    -------
    Main
        The seven durations and the position residual of the solve.

    """
    vstop0 = v0 + 0.5 * a0 * ca.fabs(a0) / j
    lam0 = _ife(vstop0 >= 0.0, 0.0, arc_time_to_vstop(v0, a0, 0.0, j, amax))
    lam_v = ca.fmax(arc_time_to_vstop(v0, a0, vmax, j, amax), lam0)

    def clamp(x: Any) -> Any:
        return ca.fmin(ca.fmax(x, lam0), lam_v)

    def P(lam: Any) -> Any:
        return family_distance(v0, a0, lam, j, amax)

    p_v = P(lam_v)
    cruise = p_v < dist
    # breakpoints of P inside [lam0, lam_v]: arc reaches A; the stop reaches its plateau
    # (on the jerk part of the arc with a >= 0, and with a < 0 where v_stop is constant)
    t_a = clamp(_pos((amax - a0) / j))
    l_p = clamp(arc_time_to_vstop(v0, a0, amax * amax / j, j, amax))
    l_pa = clamp((-ca.sqrt(_pos(amax * amax - j * vstop0)) - a0) / j)
    p0 = P(lam0)
    pts = [(t_a, P(t_a)), (l_p, P(l_p)), (l_pa, P(l_pa))]
    lo, p_lo, hi, p_hi = _bracket(pts, lam0, p0, lam_v, p_v, dist)
    dp_fn = _distance_and_slope()
    # geometric bisection of the offset from lo: finds the root's octave whatever the local
    # power law of P near lo (cubic from rest, square root at a stop's onset)
    width = ca.fmax(hi - lo, 0.0)
    u_lo, u_hi, pu_lo, pu_hi = width * GEO_FLOOR, width, p_lo, p_hi
    for _ in range(N_GEO):
        u = ca.sqrt(u_lo * u_hi)
        pu = P(lo + u)
        below = pu <= dist
        u_lo, pu_lo = _ife(below, u, u_lo), _ife(below, pu, pu_lo)
        u_hi, pu_hi = _ife(below, u_hi, u), _ife(below, pu_hi, pu)
    base = lo
    moved = u_lo > width * GEO_FLOOR
    lo, p_lo = _ife(moved, base + u_lo, lo), _ife(moved, pu_lo, p_lo)
    hi, p_hi = base + u_hi, pu_hi
    # safeguarded Newton: a Newton step that leaves the bracket is replaced by regula falsi
    x = _secant(lo, p_lo - dist, hi, p_hi - dist)
    for _ in range(N_SOLVE):
        p, dp = dp_fn(x, v0, a0, j, amax)
        f = p - dist
        below = f <= 0.0
        lo, p_lo = _ife(below, x, lo), _ife(below, p, p_lo)
        hi, p_hi = _ife(below, hi, x), _ife(below, p_hi, p)
        step = x - f / ca.fmax(dp, TINY)
        ok = ca.logic_and(dp > 0.0, ca.logic_and(step >= lo, step <= hi))
        x = _ife(ok, step, _secant(lo, p_lo - dist, hi, p_hi - dist))
    lam = _ife(cruise, lam_v, x)
    s = arc(v0, a0, lam, j, amax)
    stp = stop_down_first(s.v, s.a, j, amax)
    residual = dist - (s.x + stp.dist)
    t_cruise = _ife(cruise, residual / vmax, 0.0)
    # with a cruise the -j stretch is split at a = 0 (velocity V) by the cruise
    t3 = _ife(cruise, s.a / j, stp.t_down)
    t5 = _ife(cruise, _pos(stp.t_down - s.a / j), 0.0)
    t = (s.t_jerk, s.t_flat, t3, t_cruise, t5, stp.t_flat, stp.t_up)
    return Main(t, MAIN_JERK, _ife(cruise, 0.0, residual))
