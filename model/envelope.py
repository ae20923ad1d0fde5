"""The rig's envelope: what the rig can physically do at most, and which moves it can follow.

Two kinds of limit, both written once here and used by the controller, the planner check, the
simulator and the robustness study:

* **Plausibility bounds** (:func:`plausibility_bounds`): what no real sample can exceed, with
  generous margins, so that a real motion is never rejected but a glitch is.  They bound the
  acceleration (the full supply pressure on the largest piston area, acting on a load of half
  the model's mass, plus gravity), the velocity (that acceleration over the whole stroke), the
  jerk (the fastest force change with the valve fully open) and the pressure rate (the valve's
  full flow into the smallest volume).  The controller checks each measurement against its own
  prediction with them (:mod:`pamgen.model.controller_step`) and each reference sample too.
* **Feasibility of a move** (:func:`move_requirements`): the pressure needed to hold and
  accelerate the load at every point of a reference (within ``pressure_max``), and the mass
  flow this pressure history needs (within the valve's capacity at that pressure).

Polynomial extrema over the operating range are taken on a fixed grid of
:data:`GRID_POINTS` points (an unrolled, data-independent evaluation that prints to C); the
margins below absorb the grid error (the parameter rules check the exact extrema).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.fastmath import tanh_rational
from pamgen.model.muscle import (
    muscle_volume,
    muscle_volume_slope,
    piston_area,
    piston_area_slope,
)
from pamgen.model.valve_flow import valve_mass_flow

#: points of the grid over [z_min, z_max] on which A(z), V(z) and V'(z) are bounded
GRID_POINTS = 9
#: the plausibility bounds hold for loads down to this fraction of the model's mass
LOAD_MARGIN = 0.5
#: factor on the polynomial bounds (grid error, identification error)
POLY_MARGIN = 2.0
#: factor on the valve's modelled full flow (a valve up to this much stronger than identified)
FLOW_MARGIN = 1.5
#: fraction of the valve's capacity a feasible move may use (the rest is control authority)
FLOW_USE = 0.8
#: fraction of the valve's slowest force rate the end of a large-error recovery may need
RECOVERY_FORCE_RATE_USE = 0.5


@dataclass(frozen=True)
class PlausibilityBounds:
    """Upper bounds of what the rig can do (symbolic or numeric).

    Attributes
    ----------
    accel_m_per_s2 : Any
        Largest possible |z''|, m/s^2.
    velocity_m_per_s : Any
        Largest possible |z'|, m/s.
    jerk_m_per_s3 : Any
        Largest possible |z'''|, m/s^3.
    mass_flow_kg_per_s : Any
        Largest possible |mdot| through the valve, kg/s.
    """

    accel_m_per_s2: Any
    velocity_m_per_s: Any
    jerk_m_per_s3: Any
    mass_flow_kg_per_s: Any

    def as_list(self) -> list[Any]:
        """The bounds in :data:`BOUND_NAMES` order."""
        return [
            self.accel_m_per_s2,
            self.velocity_m_per_s,
            self.jerk_m_per_s3,
            self.mass_flow_kg_per_s,
        ]


#: names and units of :class:`PlausibilityBounds`, in order (the gain vector's ``plaus`` block)
BOUND_NAMES: tuple[tuple[str, str], ...] = (
    ("accel_m_per_s2", "m/s^2"),
    ("velocity_m_per_s", "m/s"),
    ("jerk_m_per_s3", "m/s^3"),
    ("mass_flow_kg_per_s", "kg/s"),
)


def _grid(prm: Any) -> list[Any]:
    lo, hi = prm.controller.z_min_m, prm.controller.z_max_m
    return [lo + (hi - lo) * (i / (GRID_POINTS - 1)) for i in range(GRID_POINTS)]


def _max_abs(values: list[Any]) -> Any:
    out = ca.fabs(values[0])
    for v in values[1:]:
        out = ca.fmax(out, ca.fabs(v))
    return out


def valve_capacity(prm: Any) -> Any:
    """Largest |mdot| the modelled valve passes anywhere in [p0, ps], kg/s.

    Inflow is largest at the lowest muscle pressure (choked from the supply), outflow at the
    highest (choked to ambient); both with the valve fully open.
    """
    g, v = prm.gas, prm.valve
    inflow = valve_mass_flow(g.ambient_pressure_Pa, v.voltage_max_V, prm)
    outflow = valve_mass_flow(g.supply_pressure_Pa, v.voltage_min_V, prm)
    return ca.fmax(ca.fabs(inflow), ca.fabs(outflow))


def plausibility_bounds(prm: Any) -> PlausibilityBounds:
    """Bounds of what the rig can physically do, from its parameters (CasADi expressions).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view (:mod:`pamgen.model.symbols`).

    Returns
    -------
    PlausibilityBounds
        Acceleration, velocity, jerk and mass-flow bounds.
    """
    g, ld = prm.gas, prm.load
    zs = _grid(prm)
    area_hi = POLY_MARGIN * _max_abs([piston_area(z, prm) for z in zs])
    vol_lo = ca.fmin(*[muscle_volume(z, prm) for z in zs[:2]])
    for z in zs[2:]:
        vol_lo = ca.fmin(vol_lo, muscle_volume(z, prm))
    vol_lo = vol_lo / POLY_MARGIN
    m_lo = LOAD_MARGIN * ld.mass_kg
    dp = g.supply_pressure_Pa - g.ambient_pressure_Pa
    accel = dp * area_hi / m_lo + ld.gravity_m_per_s2 + ld.coulomb_friction_N / m_lo
    stroke = prm.controller.z_max_m - prm.controller.z_min_m
    velocity = ca.sqrt(2.0 * accel * stroke)
    mdot = FLOW_MARGIN * valve_capacity(prm)
    pdot = g.polytropic_exponent * g.R_J_per_kgK * g.T_K * mdot / vol_lo
    jerk = pdot * area_hi / m_lo
    return PlausibilityBounds(accel, velocity, jerk, mdot)


def recovery_speed(z: Any, prm: Any, mdot_capacity: Any) -> Any:
    """Speed at which the controller closes a large position error at position ``z``, m/s.

    Beyond the error limit the position feedback is saturated, so the loop closes the error at
    a constant speed v_r.  Entering the linear zone it must stop that motion at the tracking
    loop's rate |P| (the slowest tracking pole): a force change of about m v_r |P| within
    1/|P|, i.e. a force rate m v_r |P|^2.  v_r is chosen so that this rate is
    :data:`RECOVERY_FORCE_RATE_USE` of the force rate the valve's flow produces at ``z``
    (A(z) chi R T mdot / V(z)), so a valve weaker than identified by that factor still stops
    the motion without saturating.

    Parameters
    ----------
    z : casadi.SX
        Position, m.
    prm : SimpleNamespace
        Parameter view.
    mdot_capacity : casadi.SX
        The valve's full flow at the present pressure (the smaller of in- and outflow), kg/s.

    Returns
    -------
    casadi.SX
        v_r, m/s.
    """
    g = prm.gas
    force_rate = (
        piston_area(z, prm)
        * g.polytropic_exponent
        * g.R_J_per_kgK
        * g.T_K
        * mdot_capacity
        / muscle_volume(z, prm)
    )
    poles = prm.controller.tracking_poles_per_s
    slowest = ca.fmin(ca.fmin(ca.fabs(poles[0]), ca.fabs(poles[1])), ca.fabs(poles[2]))
    return RECOVERY_FORCE_RATE_USE * force_rate / (prm.load.mass_kg * slowest * slowest)


def pressure_rate_bound(z: Any, prm: Any, mdot_bound: Any) -> Any:
    """Largest |dp/dt| the flow alone can cause at position ``z``: chi R T mdot / V(z), Pa/s.

    The compression term -chi p V' zdot / V is not included: the controller's pressure
    prediction carries it (it knows the velocity).
    """
    g = prm.gas
    return g.polytropic_exponent * g.R_J_per_kgK * g.T_K * mdot_bound / muscle_volume(z, prm)


@dataclass(frozen=True)
class Requirement:
    """What a reference motion through (z, z') needs, affine in its acceleration and jerk.

    ``p_req(a) = p_c + p_a a`` (Pa, absolute) and ``mdot_req(a, j) = m_c + m_a a + m_j j``
    (kg/s): :func:`requirement` derives the coefficients; :func:`move_requirements` and the
    reference governor (:mod:`pamgen.model.governor`) evaluate them.

    Attributes
    ----------
    p_c : Any
        Pressure that holds the motion without acceleration, Pa.
    p_a : Any
        Pressure per acceleration, Pa/(m/s^2).
    m_c : Any
        Mass flow without acceleration and jerk, kg/s.
    m_a : Any
        Mass flow per acceleration, kg/s per m/s^2.
    m_j : Any
        Mass flow per jerk (> 0), kg/s per m/s^3.
    m_v : Any
        Mass flow per velocity of a steady motion through z holding the load (no friction,
        no acceleration), kg/s per m/s: what a velocity costs the valve.
    """

    p_c: Any
    p_a: Any
    m_c: Any
    m_a: Any
    m_j: Any
    m_v: Any

    def pressure(self, a: Any) -> Any:
        """``p_req`` at acceleration ``a`` (m/s^2), Pa."""
        return self.p_c + self.p_a * a

    def flow(self, a: Any, j: Any) -> Any:
        """``mdot_req`` at acceleration ``a`` (m/s^2) and jerk ``j`` (m/s^3), kg/s."""
        return self.m_c + self.m_a * a + self.m_j * j


def requirement(z: Any, zdot: Any, prm: Any, mass: Any = None) -> Requirement:
    """The pressure and mass flow a reference motion needs at (z, z'), eq. (3), (7)-(9), (12).

    From eq. (8), (9), (12) with the reference as the motion,
    ``p_req = p0 + (m (g + z'') + F_f(z')) / A(z)``, and from eq. (3) with eq. (7),
    ``mdot_req = (V p_req' / chi + V' z' p_req) / (R T)``, where ``p_req'`` follows from the
    jerk by the chain rule through A(z) and the viscous friction.  The Coulomb friction enters
    the pressure (``f_c tanh(z'/eps)``) but not its rate: its reversal is a step of 2 f_c in the
    force, a bounded mass of air ``V 2 f_c / (chi R T A)`` that the valve's reserve
    (1 - :data:`FLOW_USE`) delivers within milliseconds, not a sustained flow (docs/derivations.md,
    "The rig's envelope").  tanh is :func:`pamgen.model.fastmath.tanh_rational`.

    Parameters
    ----------
    z, zdot : casadi.SX or float
        Reference position (m) and velocity (m/s).
    prm : SimpleNamespace
        Parameter view.
    mass : casadi.SX or float, optional
        Moving mass, kg; defaults to the parameter.

    Returns
    -------
    Requirement
        The coefficients in the acceleration and the jerk.
    """
    g, ld = prm.gas, prm.load
    m = ld.mass_kg if mass is None else mass
    th = tanh_rational(zdot / ld.friction_tanh_velocity_m_per_s)
    f_v = ld.viscous_friction_Ns_per_m
    force_c = m * ld.gravity_m_per_s2 + ld.coulomb_friction_N * th + f_v * zdot
    inv_area = 1.0 / piston_area(z, prm)
    rt = g.R_J_per_kgK * g.T_K
    k_vol = muscle_volume(z, prm) / (g.polytropic_exponent * rt)
    vol_slope = muscle_volume_slope(z, prm) / rt
    flow_slope = vol_slope * zdot
    # A'(z) / A(z): the relative area change per metre of travel, 1/m
    area_slope = piston_area_slope(z, prm) * inv_area
    area_rate = area_slope * zdot
    p_c = g.ambient_pressure_Pa + force_c * inv_area
    p_a = m * inv_area
    weight = m * ld.gravity_m_per_s2
    return Requirement(
        p_c=p_c,
        p_a=p_a,
        m_c=flow_slope * p_c - k_vol * force_c * area_rate * inv_area,
        m_a=k_vol * inv_area * (f_v - m * area_rate) + flow_slope * p_a,
        m_j=k_vol * p_a,
        m_v=vol_slope * (g.ambient_pressure_Pa + weight * inv_area)
        - k_vol * weight * area_slope * inv_area,
    )


def move_requirements(
    z: Any, zdot: Any, zddot: Any, zdddot: Any, prm: Any, mass: Any = None
) -> tuple[Any, Any, Any, Any]:
    """Pressure and mass flow a reference sample needs, and the valve's limits there.

    :func:`requirement` at the sample's position and velocity, evaluated at its acceleration
    and jerk; the valve's full flow (:func:`flow_capacity`) at the pressure it needs.

    Parameters
    ----------
    z, zdot, zddot, zdddot : casadi.SX or float
        Reference position (m) and its derivatives (m/s, m/s^2, m/s^3).
    prm : SimpleNamespace
        Parameter view.
    mass : casadi.SX or float, optional
        Moving mass, kg; defaults to the parameter.

    Returns
    -------
    p_req : Any
        Pressure that produces the reference motion, Pa (absolute).
    mdot_req : Any
        Mass flow that produces that pressure history, kg/s.
    mdot_in_max, mdot_out_max : Any
        The valve's full inflow (>= 0) and full outflow (<= 0) at ``p_req``, kg/s.
    """
    req = requirement(z, zdot, prm, mass)
    p_req = req.pressure(zddot)
    m_in, m_out = flow_capacity(p_req, prm)
    return p_req, req.flow(zddot, zdddot), m_in, m_out


def move_margin(
    ref: Any, speed: Any, prm: Any, mass: Any = None, flow_use: float = FLOW_USE
) -> Any:
    """How far one reference sample, replayed at ``speed``, is outside the envelope (<= 0: in).

    The sample's derivatives are scaled as by a time stretch of 1/``speed``: velocity by s,
    acceleration by s^2, jerk by s^3 (the same path, travelled slower).  The margin is the
    largest of four normalised violations:

    * the pressure it needs above ``pressure_max`` (per pressure range),
    * below ``pressure_min`` (the muscle cannot push),
    * the mass flow it needs beyond ``flow_use`` (:data:`FLOW_USE`) of the valve's full
      inflow, or
    * of its full outflow at that pressure (per full flow).

    Parameters
    ----------
    ref : sequence
        ``[z, zdot, zddot, zdddot]`` of the reference sample.
    speed : casadi.SX or float
        Time-scale factor s in (0, 1]: 1 the plan as it is.
    prm : SimpleNamespace
        Parameter view.
    mass : casadi.SX or float, optional
        Moving mass, kg; defaults to the parameter.
    flow_use : float
        Fraction of the valve's full flow a move may use (1: the valve's whole capacity).

    Returns
    -------
    casadi.SX
        The margin, 1 (<= 0: the sample fits).
    """
    c = prm.controller
    s = speed
    p_req, mdot_req, m_in, m_out = move_requirements(
        ref[0], s * ref[1], s * s * ref[2], s * s * s * ref[3], prm, mass
    )
    span = c.pressure_max_Pa - c.pressure_min_Pa
    cap = ca.fmax(ca.fmax(m_in, -m_out), 1e-12)
    return ca.fmax(
        ca.fmax((p_req - c.pressure_max_Pa) / span, (c.pressure_min_Pa - p_req) / span),
        ca.fmax((mdot_req - flow_use * m_in) / cap, (flow_use * m_out - mdot_req) / cap),
    )
