"""The start-up's model pieces: the start condition, the hold band, its loops and its settings.

The start-up sequence (:mod:`pamgen.model.startup_step`) brings the rig from a deflated, braked
or mid-stroke state into the operating range and hands over to ``pam_ctrl_init``.  What it uses
of the model is here, written once:

* **the start condition** (:func:`start_condition`): none of the refusals of
  ``pam_ctrl_init`` (:func:`pamgen.model.supervision.start_checks` at rest): the readings are
  valid (finite, the pressure in (0, pressure_valid_max], a position a rig can have) and, unless
  the brake holds the trolley, the measured force (p - p0) A(z) lies within
  ``supervision.hold_band`` m g of the weight, i.e. the pressure within that share of p_eq - p0
  of the equilibrium pressure of eq. (8) at rest, p_eq(z) = p0 + m g / A(z)
  (:mod:`pamgen.model.plant`).  The start-up hands over only when it holds, and never acts on
  readings that break its first part: one predicate with the controller's.
* **the rest band** (:func:`rest_band`): the band START sorts a trolley at rest by (on a support
  below it, hanging on the muscle inside it): the start condition's band widened by the pressure
  the Coulomb friction can hold at rest, f_c / A(z), and the reading's noise
  (:data:`NOISE_SIGMA_MARGIN` standard deviations).
* **the pressure loop** (:func:`pressure_loop_voltage`): eq. (19)-(20) with the force-loop gain
  Kp, and the valve inverted exactly beyond its dead zone (the opening is linear in U there, so
  U_eff = mdot (U_limit - edge) / mdot(U_limit) at the measured pressure, eq. 4-6) and carried
  across it by the step's crossing (:func:`pamgen.model.valve_inverse.crossing_voltage`).
* **the position loop's gains** (:func:`loop_gains`): a PID force on the trolley of eq. (24),
  m z'' + f_v z' = F, placed at a triple pole at the slowest tracking pole.
* **the settings' defaults** (:func:`default_config`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model.controller_state import corrected_pressure
from pamgen.model.force_control import inverse_flow
from pamgen.model.logic import any_of
from pamgen.model.muscle import piston_area
from pamgen.model.plant import equilibrium_pressure_expr
from pamgen.model.supervision import start_checks
from pamgen.model.valve_flow import valve_mass_flow
from pamgen.model.valve_inverse import crossing_voltage

#: noise standard deviations of a pressure reading the start-up's pressure tests allow
NOISE_SIGMA_MARGIN = 6.0
#: default lift speed as a share of controller.range_return_speed_m_per_s
LIFT_SPEED_SHARE = 0.5
#: hand-over positions keep this share of the stroke from the ends of the operating range
GOAL_MARGIN_SHARE = 0.02
#: default time-out of the sequence, s
TIMEOUT_S = 10.0
#: bisection steps of the highest holdable position (2^-40 of the stroke)
GOAL_BISECTION_STEPS = 40
#: a flow this small counts as none when the valve's full flow is divided by (kg/s)
_FLOW_FLOOR = 1.0e-12


def readings_valid(prm: Any, z: Any, p: Any) -> Any:
    """Whether a measurement is one the controller could use at all (CasADi flag).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    z : casadi.SX
        Encoder position, m.
    p : casadi.SX
        Pressure, the sensor's offset removed, Pa (absolute).

    Returns
    -------
    casadi.SX
        1 when ``pam_ctrl_init`` would refuse neither reading
        (:func:`pamgen.model.supervision.start_checks`: no ``P_INVALID``, no ``Z_INVALID``),
        else 0.
    """
    checks = start_checks(prm, z, p, 0.0, 0.0, 1.0)
    return ca.logic_not(ca.logic_or(checks["P_INVALID"], checks["Z_INVALID"]))


def hold_pressure(prm: Any, z: Any) -> Any:
    """Absolute pressure that holds the model's load at rest at z: p0 + m g / A(z), Pa."""
    return equilibrium_pressure_expr(z, prm.load.mass_kg, prm)


def rest_band(prm: Any, z: Any) -> Any:
    """Half-width of the band around :func:`hold_pressure` START sorts a trolley at rest by, Pa.

    ``supervision.hold_band (p_eq - p0) + f_c / A(z) + NOISE_SIGMA_MARGIN sigma_p`` (module
    docstring): below it the trolley rests on a support, inside it hangs on the muscle.
    """
    gauge = hold_pressure(prm, z) - prm.gas.ambient_pressure_Pa
    friction = prm.load.coulomb_friction_N / piston_area(z, prm)
    noise = NOISE_SIGMA_MARGIN * prm.sensors.pressure_noise_Pa
    return prm.supervision.hold_band * gauge + friction + noise


def start_condition(prm: Any, z: Any, p_read: Any, braked: Any) -> Any:
    """The one rule of a start: none of ``pam_ctrl_init``'s refusals for a reference at rest.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    z : casadi.SX
        Encoder position, m.
    p_read : casadi.SX
        Pressure reading, Pa (absolute; the sensor's offset is removed here, as the step does).
    braked : casadi.SX
        1 when the brake holds the trolley (the pressure then need not hold it).

    Returns
    -------
    casadi.SX
        1 when a start (the hand-over to ``pam_ctrl_init``) may happen, else 0: no bit of
        :func:`pamgen.model.supervision.start_checks` with the reference at rest.
    """
    p = corrected_pressure(p_read, prm)
    checks = start_checks(prm, z, p, 0.0, 0.0, ca.if_else(braked > 0.5, 1.0, 0.0))
    return ca.logic_not(any_of(list(checks.values())))


def flow_voltage(prm: Any, p: Any, mdot: Any) -> Any:
    """Set-point voltage that passes ``mdot`` at pressure ``p``, within the voltage limits, V.

    Beyond the dead zone the opening, and so the flow at a given pressure, is linear in the
    voltage (eq. 4-6): the effective voltage is mdot / mdot(U_limit) times the effective
    voltage at that limit.  The dead zone is crossed continuously
    (:func:`pamgen.model.valve_inverse.crossing_voltage`, the step's crossing).
    """
    v, g = prm.valve, prm.gas
    p_v = ca.fmin(ca.fmax(p, g.ambient_pressure_Pa), g.supply_pressure_Pa)
    full_in = ca.fmax(valve_mass_flow(p_v, v.voltage_max_V, prm), _FLOW_FLOOR)
    full_out = ca.fmax(-valve_mass_flow(p_v, v.voltage_min_V, prm), _FLOW_FLOOR)
    e_in = v.voltage_max_V - v.zero_shift_V - v.deadzone_halfwidth_V
    e_out = v.voltage_min_V - v.zero_shift_V + v.deadzone_halfwidth_V
    e = ca.if_else(mdot >= 0.0, mdot / full_in * e_in, -mdot / full_out * e_out)
    e = ca.fmin(ca.fmax(e, e_out), e_in)
    u = crossing_voltage(e, v.zero_shift_V, v.deadzone_halfwidth_V, v.blend_width_V)
    return ca.fmin(ca.fmax(u, v.voltage_min_V), v.voltage_max_V)


def pressure_loop_voltage(prm: Any, p: Any, p_target: Any, z: Any) -> Any:
    """Voltage of the pressure loop at rest: nu = Kp (p_target - p), eq. (19)-(20), V."""
    nu = prm.controller.force_loop_gain_per_s * (p_target - p)
    return flow_voltage(prm, p, inverse_flow(nu, p, z, 0.0, prm))


def loop_gains(prm: Any) -> tuple[Any, Any, Any]:
    """Per-mass gains (k_v, k_p, k_i) of the position loop, 1/s, 1/s^2, 1/s^3.

    The trolley of eq. (24), m z'' + f_v z' = F, with F = m (k_v e' + k_p e + k_i int e) on the
    error e = z_ref - z, has the characteristic polynomial
    m s^3 + (f_v + m k_v) s^2 + m k_p s + m k_i; matching m (s + w)^3 gives k_v = 3 w - f_v / m,
    k_p = 3 w^2, k_i = w^3.  w is the slowest tracking pole's magnitude: the start-up moves no
    faster than the controller tracks (the force loop, Kp, is 5 to 10 times faster).
    """
    poles = prm.controller.tracking_poles_per_s
    w = ca.fmin(ca.fmin(ca.fabs(poles[0]), ca.fabs(poles[1])), ca.fabs(poles[2]))
    ld = prm.load
    return 3.0 * w - ld.viscous_friction_Ns_per_m / ld.mass_kg, 3.0 * w * w, w * w * w


def highest_holdable(prm: Any) -> Any:
    """Highest z in [z_min, z_max] where pressure_max holds the load with the hold band's margin, m.

    (pressure_max - p0) A(z) >= (1 + supervision.hold_band) (m g + f_c); A(z) decreases on the range
    (a parameter rule), so a bisection finds it (z_min when nowhere, z_max when everywhere).
    """
    c, ld = prm.controller, prm.load
    need = (1.0 + prm.supervision.hold_band) * (
        ld.mass_kg * ld.gravity_m_per_s2 + ld.coulomb_friction_N
    )

    def holds(z: Any) -> Any:
        return (c.pressure_max_Pa - prm.gas.ambient_pressure_Pa) * piston_area(z, prm) >= need

    lo, hi = c.z_min_m, c.z_max_m
    for _ in range(GOAL_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        ok = holds(mid)
        lo, hi = ca.if_else(ok, mid, lo), ca.if_else(ok, hi, mid)
    return ca.if_else(holds(c.z_max_m), c.z_max_m, lo)


def default_config(prm: Any) -> list[Any]:
    """The settings' defaults from the parameters, in :data:`pamgen.model.startup_signals.CONFIG`.

    No brake; hand-over positions GOAL_MARGIN_SHARE of the stroke inside the range, and no
    higher than :func:`highest_holdable`; moves at LIFT_SPEED_SHARE of the range-return speed;
    the time-out TIMEOUT_S.
    """
    c = prm.controller
    margin = GOAL_MARGIN_SHARE * (c.z_max_m - c.z_min_m)
    top = ca.fmin(c.z_max_m - margin, highest_holdable(prm))
    return [
        0.0,
        c.z_min_m + margin,
        ca.fmax(top, c.z_min_m + margin),
        LIFT_SPEED_SHARE * c.range_return_speed_m_per_s,
        TIMEOUT_S,
    ]
