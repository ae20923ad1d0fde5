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

    The bracket of eq. (5), ``r^(2/eta) - r^((eta+1)/eta)``, is evaluated as ``u (u - r)`` with
    ``u = r^(1/eta)``: the same value (``r^((eta+1)/eta) = u^2 r^((eta-1)/eta) = u r``) with
    one power instead of two (:func:`psi_from_root`).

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
    b = critical_pressure_ratio(eta)
    r = ca.fmin(ca.fmax(ratio, b), 1.0)
    return psi_from_root(r, r ** (1.0 / eta), eta, R, T)


def psi_from_root(r: Any, u: Any, eta: Any, R: Any, T: Any) -> Any:
    """Psi of eq. (5) from the clamped ratio ``r`` in ``[b*, 1]`` and ``u = r^(1/eta)``, s/m.

    ``psi = sqrt(2 eta / (R T (eta - 1)) * u (u - r))``; the bracket is clipped at 0 against
    rounding at ``r = 1``.
    """
    return ca.sqrt(2.0 * eta / (R * T * (eta - 1.0)) * ca.fmax(u * (u - r), 0.0))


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
    eta = g.heat_capacity_ratio
    ue = effective_voltage(U, v.zero_shift_V, v.deadzone_halfwidth_V)
    area = v.area_gain_m2_per_V * ue
    # one root for both directions: q = (p/ps)^(1/eta), and (p0/p)^(1/eta) = (p0/ps)^(1/eta)/q;
    # pow is monotonic, so clamping r to [b*, 1] clamps its root to [b*^(1/eta), 1]
    inv_eta = 1.0 / eta
    b = critical_pressure_ratio(eta)
    u_lo = b**inv_eta
    # exp(log(.)/eta), not pow: the same value to an ulp or two, and far cheaper on a target
    # without a fast powf (newlib's costs ~230 instructions on the Cortex-M4F, expf + logf ~80)
    q = ca.exp(ca.log(p / g.supply_pressure_Pa) * inv_eta)
    c0 = (g.ambient_pressure_Pa / g.supply_pressure_Pa) ** inv_eta

    def clamp(x: Any, lo: Any) -> Any:
        return ca.fmin(ca.fmax(x, lo), 1.0)

    r_in, u_in = clamp(p / g.supply_pressure_Pa, b), clamp(q, u_lo)
    r_out, u_out = clamp(g.ambient_pressure_Pa / p, b), clamp(c0 / q, u_lo)
    psi_in = psi_from_root(r_in, u_in, eta, g.R_J_per_kgK, g.supply_T_K)
    psi_out = psi_from_root(r_out, u_out, eta, g.R_J_per_kgK, g.T_K)
    inflow = ca.fmax(area, 0.0) * g.supply_pressure_Pa * psi_in
    outflow = ca.fmin(area, 0.0) * p * psi_out
    return inflow + outflow
