"""Valve mass flow, eq. (4)-(6): opening area a = c U, Saint-Venant flow through an orifice.

Corrections to the printed eq. (5): the second exponent is (eta+1)/eta (printed (eta+2)/eta), and
below the critical pressure ratio the flow is choked (constant psi), a branch the paper omits.
Outflow (U below the dead zone) goes from the muscle to ambient, with the muscle temperature.
See docs/misprints.md.
"""

from __future__ import annotations

from typing import Any

import casadi as ca


def critical_pressure_ratio(eta: Any) -> Any:
    """Critical pressure ratio b* = (2/(eta+1))^(eta/(eta-1)) (≈0.528 for air).

    Parameters
    ----------
    eta : float or casadi.SX
        Specific heat ratio, 1.

    Returns
    -------
    same type as ``eta``
        Pressure ratio below which the flow is choked, 1.
    """
    return (2.0 / (eta + 1.0)) ** (eta / (eta - 1.0))


def saint_venant_psi(ratio: Any, eta: Any, R: Any, T: Any) -> Any:
    """Flow function psi(r) of eq. (5) with the choked branch, in s/m.

    ``mdot = a * p_up * psi(p_down / p_up)``. For r <= b* the flow is choked and psi takes its
    maximum; r >= 1 gives no flow.

    Parameters
    ----------
    ratio : casadi.SX or float
        Downstream over upstream absolute pressure, 1.
    eta, R, T : casadi.SX or float
        Specific heat ratio (1), gas constant (J/(kg K)), upstream temperature (K).

    Returns
    -------
    casadi.SX
        psi in kg/(N s) = s/m.
    """
    r = ca.fmin(ca.fmax(ratio, critical_pressure_ratio(eta)), 1.0)
    inner = r ** (2.0 / eta) - r ** ((eta + 1.0) / eta)
    return ca.sqrt(2.0 * eta / (R * T * (eta - 1.0)) * ca.fmax(inner, 0.0))


def effective_voltage(U: Any, zero_shift: Any, halfwidth: Any) -> Any:
    """Voltage beyond the dead zone around the shifted zero, V (0 inside the dead zone).

    Parameters
    ----------
    U : casadi.SX
        Set-point voltage, V.
    zero_shift, halfwidth : casadi.SX or float
        Centre and half-width of the dead zone, V.

    Returns
    -------
    casadi.SX
        Signed effective voltage, V.
    """
    du = U - zero_shift
    return ca.fmax(du - halfwidth, 0.0) + ca.fmin(du + halfwidth, 0.0)


def valve_mass_flow(p: Any, U: Any, prm: Any) -> Any:
    """Mass flow into the muscle, eq. (6) mdot = phi(p, U), kg/s.

    Parameters
    ----------
    p : casadi.SX
        Absolute muscle pressure, Pa.
    U : casadi.SX
        Valve set-point voltage, V.
    prm : SimpleNamespace
        Parameter view (:mod:`pamgen.model.symbols`).

    Returns
    -------
    casadi.SX
        Positive into the muscle (from supply), negative out of it (to ambient), kg/s.
    """
    g, v = prm.gas, prm.valve
    ue = effective_voltage(U, v.zero_shift_V, v.deadzone_halfwidth_V)
    area = v.area_gain_m2_per_V * ue
    psi_in = saint_venant_psi(
        p / g.supply_pressure_Pa, g.heat_capacity_ratio, g.R_J_per_kgK, g.supply_T_K
    )
    psi_out = saint_venant_psi(
        g.ambient_pressure_Pa / p, g.heat_capacity_ratio, g.R_J_per_kgK, g.T_K
    )
    inflow = ca.fmax(area, 0.0) * g.supply_pressure_Pa * psi_in
    outflow = ca.fmin(area, 0.0) * p * psi_out
    return inflow + outflow
