"""Inner force loop, eq. (17)-(21): inverse muscle force, pressure-rate law, inverse flow.

The pressure-rate command (eq. 18/19) is ``nu = pdot_ff + Kp (p_d - p)``.  The paper leaves
``pdot_d`` open; differentiating p_d = F_d/A(z) + p0 would need the derivative of a force
computed from the quantised position.  Instead we choose the feed-forward rate that makes the
closed force loop *exactly* the first-order element eq. (22) promises:

    dF_m/dt = d/dt[(p - p0) A(z)] = A pdot + (p - p0) A'(z) zdot  :=  Kp (F_d - F_m)
    =>  pdot = Kp (p_d - p) - (p - p0) A'(z)/A(z) zdot

so ``pdot_ff = -(p - p0) A'(z) zdot / A(z)`` — smooth signals only (pressure, model polynomials,
estimated velocity).  Derivation and numeric check: docs/derivations.md.
"""

from __future__ import annotations

from typing import Any

from pamgen.model.muscle import muscle_volume, muscle_volume_slope, piston_area, piston_area_slope


def desired_pressure(F_d: Any, z: Any, prm: Any) -> Any:
    """Inverse muscle force p_d = F_d / A(z) + p0, eq. (21), Pa (absolute).

    Parameters
    ----------
    F_d : casadi.SX
        Desired muscle force, N.
    z : casadi.SX
        Position, m.
    prm : SimpleNamespace
        Parameter view.

    Returns
    -------
    casadi.SX
        Desired absolute pressure, Pa.
    """
    return F_d / piston_area(z, prm) + prm.gas.ambient_pressure_Pa


def feedforward_pressure_rate(p: Any, z: Any, zdot: Any, prm: Any) -> Any:
    """pdot_ff = -(p - p0) A'(z) zdot / A(z): keeps F_m = (p - p0) A(z) constant, Pa/s."""
    return (
        -(p - prm.gas.ambient_pressure_Pa) * piston_area_slope(z, prm) * zdot / piston_area(z, prm)
    )


def pressure_rate_command(p: Any, p_d: Any, z: Any, zdot: Any, prm: Any) -> Any:
    """External input nu = pdot_ff + Kp (p_d - p), eq. (18)-(19), Pa/s."""
    Kp = prm.controller.force_loop_gain_per_s
    return feedforward_pressure_rate(p, z, zdot, prm) + Kp * (p_d - p)


def inverse_flow(nu: Any, p: Any, z: Any, zdot: Any, prm: Any) -> Any:
    """Mass flow that yields dp/dt = nu, eq. (17)/(20), kg/s.

    ``mdot = V(z) nu / (chi R T) + V'(z) zdot p / (R T)``.

    Parameters
    ----------
    nu : casadi.SX
        Commanded pressure rate, Pa/s.
    p, z, zdot : casadi.SX
        Pressure (Pa), position (m), velocity (m/s).
    prm : SimpleNamespace
        Parameter view.

    Returns
    -------
    casadi.SX
        Desired mass flow into the muscle, kg/s.
    """
    g = prm.gas
    rt = g.R_J_per_kgK * g.T_K
    return (
        muscle_volume(z, prm) * nu / (g.polytropic_exponent * rt)
        + muscle_volume_slope(z, prm) * zdot * p / rt
    )
