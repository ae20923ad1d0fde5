"""Valve mass flow, eq. (4)-(6): opening area a = c U, Saint-Venant flow through an orifice.

Corrections to the printed eq. (5): the second exponent is (eta+1)/eta (printed (eta+2)/eta), and
below the critical pressure ratio the flow is choked (constant psi), a branch the paper omits.
Outflow (U below the dead zone) goes from the muscle to ambient, with the muscle temperature.
See docs/misprints.md.

The parameter ``valve.flow_law`` (a generation-time constant) selects the orifice law:
:data:`SAINT_VENANT` (eq. 5) or :data:`ISO_6358`, the elliptic flow function of ISO 6358 with
the critical ratio ``b`` (``valve.critical_ratio``).  For ISO 6358 ``valve.area_gain_m2_per_V``
is the *choked-equivalent* opening: the area whose choked Saint-Venant flow equals the valve's,
so ``mdot = c u_e p_up psi*(T_up) f(r)`` with ``psi*`` Saint-Venant's choked psi and
``f(r) = sqrt(1 - ((r - b)/(1 - b))^2)`` above ``b``, 1 below (:func:`iso6358_shape`).  The
identification (:mod:`pamgen.identify.valve_shape`) fits the same function.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

#: ``valve.flow_law``: Saint-Venant (eq. 5, choked below b*)
SAINT_VENANT = 0
#: ``valve.flow_law``: ISO 6358 (critical ratio b, elliptic subsonic branch)
ISO_6358 = 1


def _symbolic(*xs: Any) -> bool:
    """True if any argument is a CasADi expression (else numpy/float arithmetic is used)."""
    return any(isinstance(x, ca.SX | ca.MX | ca.DM) for x in xs)


def flow_law_of(prm: Any) -> int:
    """The orifice law of a parameter view, ``valve.flow_law``.

    :func:`pamgen.model.symbols.numeric_view` and the kernels' views carry it
    (:func:`pamgen.model.symbols.with_constants`); a view without it is Saint-Venant.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.

    Returns
    -------
    int
        :data:`SAINT_VENANT` or :data:`ISO_6358`.
    """
    law = int(getattr(prm.valve, "flow_law", SAINT_VENANT))
    if law not in (SAINT_VENANT, ISO_6358):
        raise ValueError(f"valve.flow_law must be 0 or 1, got {law}")
    return law


def iso6358_shape(ratio: Any, b: Any) -> Any:
    """ISO 6358 flow function ``f(r)``: 1 for ``r <= b``, ``sqrt(1 - x^2)`` above, 0 at ``r >= 1``.

    ``x = (r - b)/(1 - b)`` clipped to [0, 1].  CasADi expressions give a CasADi expression,
    numbers and arrays a numpy result (the identification's fits).

    Parameters
    ----------
    ratio : casadi.SX, float or numpy.ndarray
        Downstream over upstream absolute pressure, 1.
    b : casadi.SX or float
        Critical pressure ratio, 1.

    Returns
    -------
    same kind as the inputs
        ``f(r)`` in [0, 1].
    """
    if _symbolic(ratio, b):
        x = ca.fmin(ca.fmax((ratio - b) / (1.0 - b), 0.0), 1.0)
        return ca.sqrt(1.0 - x * x)
    x = np.clip((np.asarray(ratio, float) - b) / (1.0 - b), 0.0, 1.0)
    return np.sqrt(1.0 - x * x)


def choked_psi(eta: Any, R: Any, T: Any) -> Any:
    """Saint-Venant's psi at and below the critical ratio b* (its maximum), s/m.

    Parameters
    ----------
    eta, R, T : casadi.SX or float
        Specific heat ratio (1), gas constant (J/(kg K)), upstream temperature (K).

    Returns
    -------
    same kind as the inputs
        ``sqrt(2 eta/(R T (eta - 1)) (b*^(2/eta) - b*^((eta+1)/eta)))``.
    """
    b = critical_pressure_ratio(eta)
    inner = 2.0 * eta / (R * T * (eta - 1.0)) * (b ** (2.0 / eta) - b ** ((eta + 1.0) / eta))
    return ca.sqrt(inner) if _symbolic(eta, R, T) else float(np.sqrt(inner))


def iso6358_mass_flow(p: Any, ue: Any, c: Any, b: Any, gas: Any) -> Any:
    """Mass flow into the muscle (or vessel) through an ISO 6358 valve, kg/s.

    ``mdot = c max(u_e, 0) ps psi*(T_s) f(p/ps) + c min(u_e, 0) p psi*(T) f(p0/p)``: the
    choked flow is Saint-Venant's through the same opening, the subsonic branch the ellipse.

    Parameters
    ----------
    p : casadi.SX, float or numpy.ndarray
        Absolute pressure downstream of the supply port, Pa.
    ue : same kind
        Voltage beyond the dead zone (:func:`effective_voltage`), V.
    c : casadi.SX or float
        Choked-equivalent opening per volt, m^2/V.
    b : casadi.SX or float
        Critical pressure ratio, 1.
    gas : object
        ``heat_capacity_ratio``, ``R_J_per_kgK``, ``supply_T_K``, ``T_K``,
        ``supply_pressure_Pa``, ``ambient_pressure_Pa``.

    Returns
    -------
    same kind as ``p``
        Positive filling, negative venting, kg/s.
    """
    eta, R = gas.heat_capacity_ratio, gas.R_J_per_kgK
    ps, p0 = gas.supply_pressure_Pa, gas.ambient_pressure_Pa
    k_in = c * ps * choked_psi(eta, R, gas.supply_T_K)
    k_out = c * choked_psi(eta, R, gas.T_K)
    if _symbolic(p, ue, c, b):
        fill = ca.fmax(ue, 0.0) * k_in * iso6358_shape(p / ps, b)
        vent = ca.fmin(ue, 0.0) * k_out * p * iso6358_shape(p0 / ca.fmax(p, p0), b)
        return fill + vent
    p, ue = np.asarray(p, float), np.asarray(ue, float)
    fill = np.maximum(ue, 0.0) * k_in * iso6358_shape(p / ps, b)
    vent = np.minimum(ue, 0.0) * k_out * p * iso6358_shape(p0 / np.maximum(p, p0), b)
    return fill + vent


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
    """Mass flow into the muscle, eq. (6) mdot = phi(p, U), kg/s, by the view's flow law.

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
    if flow_law_of(prm) == ISO_6358:
        return iso6358_mass_flow(p, ue, v.area_gain_m2_per_V, v.critical_ratio, g)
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


#: largest error of the fitted Saint-Venant shape (:func:`flow_shape_fit`), as a share of the
#: choked flow: below 2 float ulps of 1 (float's resolution 6e-8), far below the valve's own
#: model error; checked for every parameter set at generation time
FLOW_SHAPE_TOL = 2.0e-7
#: dense grid the fitted shape is checked on (every float ulp region of t is within 1e-6 of one)
_FLOW_SHAPE_CHECK_POINTS = 400_001
#: highest degree tried for the fitted shape
_FLOW_SHAPE_MAX_DEGREE = 12


@dataclass(frozen=True)
class FlowShapeFit:
    """Saint-Venant's psi(r)/psi* as ``sqrt(t) G(t / t_max)``, ``t = 1 - r`` clamped to t_max.

    ``psi(r)`` of eq. (5) with the choked branch depends on the ratio only through the heat
    capacity ratio eta: ``psi(r) = psi* F(r)``, ``F = 1`` for ``r <= b*``.  ``F`` has a square
    root singularity at ``r = 1`` and is analytic after dividing it out, so ``G`` is a
    polynomial fitted at Chebyshev nodes; ``t`` clamped to ``t_max = 1 - b*`` gives the
    choked branch.

    Attributes
    ----------
    eta : float
        Heat capacity ratio the shape is fitted for, 1.
    t_max : float
        ``1 - b*``, 1.
    coeffs : tuple of float
        ``G``'s coefficients in ``x = t / t_max``, highest power first (Horner).
    max_error : float
        Largest ``|sqrt(t) G - F|`` over the check grid of ``t`` in [0, t_max], 1 (a share
        of the choked flow).
    """

    eta: float
    t_max: float
    coeffs: tuple[float, ...]
    max_error: float


def _exact_shape(r: np.ndarray, eta: float) -> np.ndarray:
    b = critical_pressure_ratio(eta)
    rc = np.clip(r, b, 1.0)
    u, ub = rc ** (1.0 / eta), b ** (1.0 / eta)
    return np.sqrt(np.maximum(u * (u - rc), 0.0)) / np.sqrt(ub * (ub - b))


@functools.lru_cache(maxsize=8)
def flow_shape_fit(eta: float) -> FlowShapeFit:
    """The lowest-degree fit of Saint-Venant's shape within :data:`FLOW_SHAPE_TOL`.

    Parameters
    ----------
    eta : float
        Heat capacity ratio (> 1), 1.

    Returns
    -------
    FlowShapeFit
        Coefficients and the error measured on a dense grid.

    Raises
    ------
    ValueError
        No degree up to 12 meets the tolerance (not for any gas: air needs 6).
    """
    t_max = 1.0 - critical_pressure_ratio(eta)
    xs = np.linspace(0.0, 1.0, _FLOW_SHAPE_CHECK_POINTS)
    want = _exact_shape(1.0 - xs * t_max, eta)
    best = np.inf
    for deg in range(2, _FLOW_SHAPE_MAX_DEGREE + 1):
        k = np.arange(deg + 1)
        x = 0.5 * (1.0 - np.cos((2.0 * k + 1.0) * np.pi / (2.0 * (deg + 1))))
        g = _exact_shape(1.0 - x * t_max, eta) / np.sqrt(x * t_max)
        c = np.polyfit(x, g, deg)
        err = float(np.max(np.abs(np.sqrt(xs * t_max) * np.polyval(c, xs) - want)))
        best = min(best, err)
        if err <= FLOW_SHAPE_TOL:
            return FlowShapeFit(float(eta), float(t_max), tuple(float(v) for v in c), err)
    raise ValueError(
        f"Saint-Venant shape for eta = {eta}: no polynomial up to degree "
        f"{_FLOW_SHAPE_MAX_DEGREE} within {FLOW_SHAPE_TOL:g} (best {best:.3g})"
    )


def fitted_shape(ratio: Any, fit: FlowShapeFit) -> Any:
    """``psi(ratio)/psi*`` by the fit: ``sqrt(t) G(t / t_max)``, ``t = clamp(1 - ratio)``.

    No power, exponential or logarithm (one square root and a Horner polynomial).
    """
    t = ca.fmin(ca.fmax(1.0 - ratio, 0.0), fit.t_max)
    x = t * (1.0 / fit.t_max)
    g: Any = fit.coeffs[0]
    for c in fit.coeffs[1:]:
        g = g * x + c
    return ca.sqrt(t) * g


def valve_flow_limits(p: Any, prm: Any, eta: float | None = None) -> tuple[Any, Any]:
    """The valve's flow at its two voltage limits at pressure ``p``: (inflow, outflow), kg/s.

    :func:`valve_mass_flow` at ``valve.voltage_max_V`` and ``valve.voltage_min_V``.  For
    Saint-Venant with ``eta`` (the heat capacity ratio, fixed at generation time) the flow
    function is the fitted shape (:func:`flow_shape_fit`, within :data:`FLOW_SHAPE_TOL` of the
    choked flow): the limits then cost one division and two square roots instead of a
    logarithm, an exponential, two square roots and three divisions.

    Parameters
    ----------
    p : casadi.SX
        Absolute pressure, clamped to [ambient, supply], Pa.
    prm : SimpleNamespace
        Parameter view.
    eta : float, optional
        The generation-time heat capacity ratio (``None``: the exact law).

    Returns
    -------
    tuple of casadi.SX
        Inflow (>= 0) and outflow (<= 0), kg/s.
    """
    v, g = prm.valve, prm.gas
    if eta is None or flow_law_of(prm) != SAINT_VENANT:
        return valve_mass_flow(p, v.voltage_max_V, prm), valve_mass_flow(p, v.voltage_min_V, prm)
    fit = flow_shape_fit(float(eta))
    ps, p0 = g.supply_pressure_Pa, g.ambient_pressure_Pa
    ue_in = effective_voltage(v.voltage_max_V, v.zero_shift_V, v.deadzone_halfwidth_V)
    ue_out = effective_voltage(v.voltage_min_V, v.zero_shift_V, v.deadzone_halfwidth_V)
    psi_s = choked_psi(g.heat_capacity_ratio, g.R_J_per_kgK, g.supply_T_K)
    psi_m = choked_psi(g.heat_capacity_ratio, g.R_J_per_kgK, g.T_K)
    k_in = ca.fmax(v.area_gain_m2_per_V * ue_in, 0.0) * ps * psi_s
    k_out = ca.fmin(v.area_gain_m2_per_V * ue_out, 0.0) * psi_m
    inflow = k_in * fitted_shape(p * (1.0 / ps), fit)
    outflow = k_out * p * fitted_shape(p0 / p, fit)
    return inflow, outflow
