"""The valve's flow shape, chosen by the data: Saint-Venant (eq. 5) or ISO 6358 (issue 16).

ISO 6358 describes a pneumatic component by its sonic conductance ``C`` and critical pressure
ratio ``b``: ``mdot = C rho0 p_up sqrt(T0 / T_up) f(r)`` with ``f = 1`` for ``r <= b`` and the
ellipse ``f = sqrt(1 - ((r - b)/(1 - b))^2)`` above (``rho0``, ``T0`` of the ISO 8778
reference atmosphere).  For a proportional valve ``C = G u_e`` grows with the voltage beyond
the dead zone ``u_e`` (:func:`pamgen.model.valve_flow.effective_voltage`), ``G`` in
m^3/(s Pa V).  Saint-Venant's shape is the special case of an ideal nozzle, choked below
``b* = 0.528``; real valves show ``b`` of 0.2 to 0.5.

:func:`fit_iso` fits ``(G, b, u_0, h)`` to the vessel experiment's flows.  The controller's
valve model is Saint-Venant: with an ISO valve its area gain is the **effective**
choked-equivalent ``c = G rho0 sqrt(T0) / (sqrt(2 eta / (R (eta - 1))) psi*)``, the area whose
choked Saint-Venant flow equals the valve's at every opening (:func:`choked_equivalent_gain`).
The parameter file then says ``valve.flow_law = 1`` and ``valve.critical_ratio = b``, and the
controller's flow limits and its inverse valve map use the same ISO function
(:func:`pamgen.model.valve_flow.iso6358_mass_flow`, which :func:`iso_flow` calls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from pamgen.model.parameters import Gas
from pamgen.model.valve_flow import choked_psi, iso6358_mass_flow, iso6358_shape

#: ISO 8778 reference atmosphere: density kg/m^3, temperature K
RHO0_KG_PER_M3, T0_K = 1.185, 293.15
#: ISO chosen over Saint-Venant when its flow residual RMS is below this share of SV's
CHOOSE_ISO_RATIO = 0.8


def iso_shape(r: np.ndarray, b: float) -> np.ndarray:
    """ISO 6358 flow shape ``f(r)``: 1 below ``b``, the ellipse above, 0 at ``r >= 1``.

    The model's function (:func:`pamgen.model.valve_flow.iso6358_shape`), evaluated in numpy.
    """
    return np.asarray(iso6358_shape(np.asarray(r, float), b))


def effective_voltage(u: np.ndarray, u0: float, h: float) -> np.ndarray:
    """Signed voltage beyond the dead zone, V (numpy twin of the model's)."""
    du = np.asarray(u, float) - u0
    return np.maximum(du - h, 0.0) + np.minimum(du + h, 0.0)


def iso_flow(gas: Gas, p: np.ndarray, u: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Mass flow into the vessel/muscle of an ISO 6358 valve, kg/s.

    Parameters
    ----------
    gas : Gas
        Supply and ambient pressure, temperatures.
    p : numpy.ndarray
        Absolute pressure downstream of the supply port (the vessel or muscle), Pa.
    u : numpy.ndarray
        Set-point voltage, V.
    theta : numpy.ndarray
        ``(G, b, u0, h)``: conductance per volt m^3/(s Pa V), critical ratio, zero, half-width.

    Returns
    -------
    numpy.ndarray
        Positive filling, negative venting, kg/s.
    """
    G, b, u0, h = (float(x) for x in theta)
    ue = effective_voltage(u, u0, h)
    # the controller's ISO flow (one function for the fit and the controller's flow): the
    # choked-equivalent opening c carries the conductance, c psi*(T) = G rho0 sqrt(T0 / T)
    c = choked_equivalent_gain(gas, G)
    return np.asarray(iso6358_mass_flow(np.asarray(p, float), ue, c, b, gas))


def choked_equivalent_gain(gas: Gas, G: float) -> float:
    """Saint-Venant area gain whose choked flow equals the ISO valve's, m^2/V.

    Parameters
    ----------
    gas : Gas
        Gas constants.
    G : float
        ISO sonic conductance per volt, m^3/(s Pa V).

    Returns
    -------
    float
        ``c`` such that ``c psi_max(T) = G rho0 sqrt(T0 / T)`` (independent of T).
    """
    psi_sqrt_t = choked_psi(gas.heat_capacity_ratio, gas.R_J_per_kgK, 1.0)  # psi_max sqrt(T)
    return float(G * RHO0_KG_PER_M3 * np.sqrt(T0_K) / psi_sqrt_t)


def conductance_from_gain(gas: Gas, c: float) -> float:
    """Inverse of :func:`choked_equivalent_gain`, m^3/(s Pa V)."""
    return c / choked_equivalent_gain(gas, 1.0)


@dataclass(frozen=True)
class IsoFit:
    """ISO 6358 fit of the vessel experiment.

    Attributes
    ----------
    conductance_m3_per_sPa_per_V, critical_ratio, zero_shift_V, deadzone_halfwidth_V : float
        ``G``, ``b``, ``u_0``, ``h``.
    stderr : dict of str to float
        Their standard errors.
    rms_kg_per_s : float
        Flow residual RMS.
    residual : numpy.ndarray
        Flow residual of every sample, kg/s.
    """

    conductance_m3_per_sPa_per_V: float
    critical_ratio: float
    zero_shift_V: float
    deadzone_halfwidth_V: float
    stderr: dict[str, float]
    rms_kg_per_s: float
    residual: np.ndarray
    leak_area_m2: float = 0.0

    def theta(self) -> np.ndarray:
        """``(G, b, u0, h)`` of :func:`iso_flow`."""
        return np.array(
            [
                self.conductance_m3_per_sPa_per_V,
                self.critical_ratio,
                self.zero_shift_V,
                self.deadzone_halfwidth_V,
            ]
        )


def iso_leak_flow(gas: Gas, p: np.ndarray, area: float, b: float) -> np.ndarray:
    """Flow of a closed-centre valve's leakage, kg/s.

    An orifice of ``area`` to supply and one to exhaust, always open, with the ISO 6358 shape
    of critical ratio ``b``.
    """
    p = np.asarray(p, float)
    return np.asarray(iso6358_mass_flow(p, 1.0, area, b, gas)) + np.asarray(
        iso6358_mass_flow(p, -1.0, area, b, gas)
    )


def fit_iso(
    gas: Gas,
    p: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    start: tuple[float, float, float],
    leak_start: float | None = None,
    corr_samples: float = 1.0,
) -> IsoFit:
    """Least-squares ISO 6358 fit of measured flows.

    Parameters
    ----------
    gas : Gas
        Gas constants.
    p, u, y : numpy.ndarray
        Pressure (Pa, offset removed), voltage (V), measured flow (kg/s) of every sample.
    start : tuple of float
        ``(c, u0, h)`` of the Saint-Venant fit (the start).
    leak_start : float, optional
        Fit a closed-centre leakage too (:func:`iso_leak_flow`), from this area, m^2.
    corr_samples : float
        Samples per independent error (the smoothing window): scales the standard errors.

    Returns
    -------
    IsoFit
        The best of the starts ``b`` = 0.2, 0.35, 0.5.
    """
    G0 = conductance_from_gain(gas, start[0])
    ys = float(np.std(y))
    leak = leak_start is not None
    a0 = max(float(leak_start or 0.0), 1e-9)
    scale = np.array([G0, 1.0, 1.0, 1.0] + ([a0] if leak else []))

    def resid(x: np.ndarray) -> np.ndarray:
        th = x * scale
        flow = iso_flow(gas, p, u, th[:4])
        if leak:
            flow = flow + iso_leak_flow(gas, p, th[4], th[1])
        return (flow - y) / ys

    # the zero lies between the voltages used, the half-width below their span (the start,
    # the Saint-Venant fit, is moved inside these bounds: least_squares needs a feasible start)
    span = max(float(np.ptp(u)), 1e-6)
    lo = np.array([1e-3, 0.01, float(np.min(u)), 0.0] + ([0.0] if leak else []))
    hi = np.array([1e3, 0.95, float(np.max(u)), span] + ([1e4] if leak else []))
    inset = 1e-9 * (hi - lo)

    def start_at(b0: float) -> np.ndarray:
        x0 = np.array([1.0, b0, start[1], start[2]] + ([1.0] if leak else []))
        return np.clip(x0, lo + inset, hi - inset)

    sols = [
        least_squares(resid, start_at(b0), bounds=(lo, hi), x_scale="jac")
        for b0 in (0.2, 0.35, 0.5)
    ]
    best = min(sols, key=lambda s: float(s.cost))
    theta = best.x * scale
    r = best.fun * ys
    # covariance in the scaled (well-conditioned) variables, then back to physical units
    s2 = float(best.fun @ best.fun) / max(1, r.size - scale.size) * corr_samples
    cov = np.linalg.pinv(best.jac.T @ best.jac) * s2
    se = np.sqrt(np.abs(np.diag(cov))) * scale
    names = (
        "conductance_m3_per_sPa_per_V",
        "critical_ratio",
        "zero_shift_V",
        "deadzone_halfwidth_V",
    ) + (("leak_area_m2",) if leak else ())
    return IsoFit(
        float(theta[0]),
        float(theta[1]),
        float(theta[2]),
        float(theta[3]),
        {n: float(s) for n, s in zip(names, se, strict=True)},
        float(np.sqrt(np.mean(r**2))),
        r,
        float(theta[4]) if leak else 0.0,
    )
