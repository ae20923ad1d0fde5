"""The model quantities the identification experiments use, derived from the rig's equations.

The experiments (``pamgen experiments``, docs/experiments.md) drive the rig of a parameter file
that is only approximately right: the experiments exist to correct it.  What they take from it
is derived here from the same symbolic model the controller is generated from:

* the valve voltage "just past the dead zone" (section 3 of the paper): the dead zone is
  ``|U - u_0| <= h`` (:func:`pamgen.model.valve_flow.effective_voltage`); the sequencer finds
  the real edge by creeping from ``u_0`` (:func:`creep_limits_expr`) and gives up beyond the
  file's edge widened by a stated doubt;
* the hold pressure p0 + m g / A(z) (:func:`pamgen.model.plant.equilibrium_pressure_expr`):
  the lift-off check of the ramps and the highest position a load can be moved to;
* the expected durations of the vessel fills, the clamped-muscle fills and the ramps (eq. 1,
  3 and 6 integrated), which set the defaults of the schedule and its time-outs;
* the noise of the sequencer's pressure-rate estimate (a second-order state-variable filter),
  from the sensor noise of the parameter file, which sets the flow-detection threshold.

:func:`build_exp_limits` is printed into the generated sequencer (``<prefix>_exp_limits``).
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.muscle import muscle_volume
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.plant import equilibrium_pressure_expr
from pamgen.model.symbols import casadi_param_vector, numeric_view, with_constants
from pamgen.model.valve_flow import valve_mass_flow

#: how far the lift-off pressure may exceed the hold pressure at the bottom before a ramp
#: aborts ("the trolley does not lift"): the file's A(z) may be this much off, 1
LIFTOFF_FACTOR = 1.5
#: and a fixed allowance on top (friction, hysteresis, sensor offset), Pa
LIFTOFF_ALLOWANCE_PA = 20.0e3


def creep_limits_expr(prm: Any, direction: Any, doubt: Any, opening: Any) -> tuple[Any, Any]:
    """Start and give-up voltage of the creep that finds the dead zone's edge, V.

    The creep starts at the shifted zero u_0 (inside the dead zone however wrong the file's
    half-width is) and moves in ``direction`` (+1 filling, -1 venting).  The file's edge is
    u_0 + direction h; the creep gives up at u_0 + direction (h (1 + doubt) + opening).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    direction, doubt, opening : casadi.SX or float
        +1 or -1; relative doubt on h, 1; the ramp's opening beyond the edge, V.

    Returns
    -------
    tuple
        (start voltage, give-up voltage), V.
    """
    v = prm.valve
    start = v.zero_shift_V
    end = v.zero_shift_V + direction * (v.deadzone_halfwidth_V * (1.0 + doubt) + opening)
    return start, ca.fmin(ca.fmax(end, v.voltage_min_V), v.voltage_max_V)


def liftoff_limit_expr(prm: Any, mass: Any) -> Any:
    """Highest pressure at which a load must have lifted off the bottom stop, Pa (absolute).

    The hold pressure at z = 0 (eq. 8 at rest with eq. 12) with :data:`LIFTOFF_FACTOR` on its
    relative part and :data:`LIFTOFF_ALLOWANCE_PA` added.
    """
    p0 = prm.gas.ambient_pressure_Pa
    hold = equilibrium_pressure_expr(0.0, mass, prm)
    return p0 + LIFTOFF_FACTOR * (hold - p0) + LIFTOFF_ALLOWANCE_PA


@cache
def build_exp_limits() -> ca.Function:
    """CasADi function ``exp_limits(prm, direction, doubt, opening, mass) -> [3]``.

    Returns
    -------
    casadi.Function
        Outputs: creep start voltage [V], creep give-up voltage [V], lift-off pressure limit
        [Pa] (:func:`creep_limits_expr`, :func:`liftoff_limit_expr`).
    """
    vec, prm = casadi_param_vector()
    d, doubt, opening, m = (ca.SX.sym(n) for n in ("direction", "doubt", "opening", "mass"))
    start, end = creep_limits_expr(prm, d, doubt, opening)
    return ca.Function(
        "exp_limits",
        [vec, d, doubt, opening, m],
        [ca.vertcat(start, end, liftoff_limit_expr(prm, m))],
        ["prm", "direction", "doubt", "opening", "mass"],
        ["limits"],
        {"live_variables": False},
    )


@cache
def _flow_fn(flow_law: int) -> ca.Function:
    vec, prm = casadi_param_vector()
    prm.valve.flow_law = flow_law
    p, u = ca.SX.sym("p"), ca.SX.sym("u")
    return ca.Function("phi", [vec, p, u], [valve_mass_flow(p, u, prm)])


@cache
def _hold_fn() -> ca.Function:
    vec, prm = casadi_param_vector()
    z, m = ca.SX.sym("z"), ca.SX.sym("m")
    return ca.Function("hold", [vec, z, m], [equilibrium_pressure_expr(z, m, prm)])


@cache
def _flow_map(flow_law: int, n: int) -> ca.Function:
    return _flow_fn(flow_law).map(n)


def mass_flow(params: RigParams, p: np.ndarray, u: float) -> np.ndarray:
    """Valve mass flow phi(p, U) of the parameter file (eq. 6), kg/s, at the pressures ``p``."""
    row = np.atleast_1d(np.asarray(p, float))[None, :]
    f = _flow_map(int(params.valve.flow_law), row.shape[1])
    return np.asarray(f(np.asarray(flatten(params), float), row, float(u)), float).ravel()


def hold_pressure(params: RigParams, z: float, mass: float) -> float:
    """p0 + m g / A(z) of the parameter file, Pa (absolute)."""
    return float(_hold_fn()(flatten(params), z, mass))


def fill_time(params: RigParams, u: float, volume_m3: float, p_from: float, p_to: float) -> float:
    """Time the valve takes to bring a rigid volume from ``p_from`` to ``p_to``, s.

    ``dp/dt = R T / V phi(p, U)`` (eq. 1 at constant volume and temperature; divide the volume
    by chi for the polytropic muscle of eq. 3), integrated over p by the trapezoid rule on 400
    points.  Infinite when the valve does not flow that way.
    """
    g = params.gas
    p = np.linspace(p_from, p_to, 400)
    rate = g.R_J_per_kgK * g.T_K / volume_m3 * mass_flow(params, p, u)
    if np.any(rate * np.sign(p_to - p_from) <= 0.0):
        return math.inf
    return float(np.trapezoid(1.0 / np.abs(rate), np.abs(p - p_from)))


def clamped_fill_time(params: RigParams, u: float, z: float, p_to: float) -> float:
    """Fill time of the muscle clamped at ``z`` from ambient to ``p_to``, s (eq. 3, zdot = 0)."""
    view = with_constants(numeric_view(params), params)
    v_eff = float(muscle_volume(z, view)) / params.gas.polytropic_exponent
    return fill_time(params, u, v_eff, params.gas.ambient_pressure_Pa, p_to)


def ramp_time(params: RigParams, mass: float, opening: float, z_top: float, p_top: float) -> float:
    """Rough duration of one slow ramp: the air to fill the muscle from the bottom to the top, s.

    The mass of air at (p, V(z)) at the top minus at the bottom (eq. 1), delivered by the valve
    at ``opening`` beyond the file's edge at the mean of the two pressures.  The sequencer's
    time-out is a multiple of it.
    """
    g = params.gas
    view = with_constants(numeric_view(params), params)
    p_top = min(p_top, hold_pressure(params, z_top, mass))
    m_air = (
        p_top * float(muscle_volume(z_top, view))
        - g.ambient_pressure_Pa * float(muscle_volume(0.0, view))
    ) / (g.R_J_per_kgK * g.T_K)
    u = params.valve.zero_shift_V + params.valve.deadzone_halfwidth_V + opening
    mdot = float(mass_flow(params, np.array([0.5 * (p_top + g.ambient_pressure_Pa)]), u)[0])
    return math.inf if mdot <= 0.0 else m_air / mdot


def holdable_top(params: RigParams, mass: float, p_limit: float, z_lo: float, z_hi: float) -> float:
    """Highest z in [z_lo, z_hi] at which ``mass`` is held below ``p_limit``, m (bisection).

    The hold pressure p0 + m g / A(z) grows with z while A(z) > 0 (A decreases), so the set is
    an interval from ``z_lo``; ``z_lo`` itself if even it needs more.  Beyond the root of A
    (where the formula falls below p0) the load is not held at any pressure.
    """
    p0 = params.gas.ambient_pressure_Pa

    def held(z: float) -> bool:
        return p0 <= hold_pressure(params, z, mass) <= p_limit

    if held(z_hi):
        return z_hi
    lo, hi = z_lo, z_hi
    if not held(lo):
        return z_lo
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if held(mid) else (lo, mid)
    return lo


def rate_noise(params: RigParams, bandwidth_rad_per_s: float) -> float:
    """Standard deviation of the sequencer's pressure-rate estimate from white sensor noise, Pa/s.

    The estimate is the rate output of a critically damped second-order state-variable filter
    ``H(s) = w^2 s / (s + w)^2``; for white noise of standard deviation sigma sampled every Ts
    (two-sided density sigma^2 Ts) its variance is sigma^2 Ts w^3 / 4.
    """
    ts = params.controller.sample_period_s
    w = bandwidth_rad_per_s
    return params.sensors.pressure_noise_Pa * math.sqrt(ts * w**3 / 4.0)
