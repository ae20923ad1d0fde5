"""Inner force loop, eq. (17)-(21): inverse muscle force, pressure-rate law, inverse flow.

The pressure-rate command (eq. 18/19) is ``nu = pdot_ff + Kp (p_d - p)``.  The paper leaves
``pdot_d`` open; differentiating p_d = F_d/A(z) + p0 would need the derivative of a force
computed from the quantised position.  Instead we choose the feed-forward rate that makes the
closed force loop *exactly* the first-order element eq. (22) promises:

    dF_m/dt = d/dt[(p - p0) A(z)] = A pdot + (p - p0) A'(z) zdot  :=  Kp (F_d - F_m)
    =>  pdot = Kp (p_d - p) - (p - p0) A'(z)/A(z) zdot

so ``pdot_ff = -(p - p0) A'(z) zdot / A(z)`` — smooth signals only (pressure, model polynomials,
estimated velocity).  Derivation and numeric check: docs/derivations.md.

With the muscle-force hysteresis of :mod:`pamgen.model.hysteresis`, ``F_m = (p - p0) A(z)
(1 - alpha h)``, the same requirement gives ``p_d = F_d / (A (1 - alpha h)) + p0`` and the extra
feed-forward rate ``+ alpha (p - p0) hdot / (1 - alpha h)``; ``h = 0`` (the default) or
``alpha = 0`` is the paper's law exactly.
"""

from __future__ import annotations

from typing import Any

from pamgen.model.hysteresis import hysteresis_factor
from pamgen.model.muscle import muscle_volume, muscle_volume_slope, piston_area, piston_area_slope


def desired_pressure(F_d: Any, z: Any, prm: Any, h: Any = 0.0) -> Any:
    """Inverse muscle force p_d = F_d / (A(z) (1 - alpha h)) + p0, eq. (21) with (H4), Pa.

    Parameters
    ----------
    F_d : casadi.SX
        Desired muscle force, N.
    z : casadi.SX
        Position, m.
    prm : SimpleNamespace
        Parameter view.
    h : casadi.SX or float
        Direction state of the hysteresis (:mod:`pamgen.model.hysteresis`); 0: none.

    Returns
    -------
    casadi.SX
        Desired absolute pressure, Pa.
    """
    area = piston_area(z, prm)
    if not (isinstance(h, float) and h == 0.0):
        area = area * hysteresis_factor(h, prm)
    return F_d / area + prm.gas.ambient_pressure_Pa


def feedforward_pressure_rate(
    p: Any, z: Any, zdot: Any, prm: Any, h: Any = 0.0, hdot: Any = 0.0
) -> Any:
    """Pressure rate that keeps F_m = (p - p0) A(z) (1 - alpha h) constant, Pa/s.

    ``pdot_ff = -(p - p0) A'(z) zdot / A(z) + alpha (p - p0) hdot / (1 - alpha h)``; without
    hysteresis (``h = hdot = 0``) the first term alone.
    """
    dp = p - prm.gas.ambient_pressure_Pa
    out = -dp * piston_area_slope(z, prm) * zdot / piston_area(z, prm)
    if isinstance(hdot, float) and hdot == 0.0:
        return out
    return out + prm.muscle.hysteresis_fraction * dp * hdot / hysteresis_factor(h, prm)


def pressure_rate_command(
    p: Any, p_d: Any, z: Any, zdot: Any, prm: Any, h: Any = 0.0, hdot: Any = 0.0
) -> Any:
    """External input nu = pdot_ff + Kp (p_d - p), eq. (18)-(19), Pa/s."""
    Kp = prm.controller.force_loop_gain_per_s
    return feedforward_pressure_rate(p, z, zdot, prm, h, hdot) + Kp * (p_d - p)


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
