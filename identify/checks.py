"""The adequacy checks of every fit of an identification, with the effect each one names.

:func:`assess` runs the checks of :mod:`pamgen.identify.adequacy` on the area ramps, the
friction moves and the valve experiment and returns one :class:`~.adequacy.Finding` per check;
the pipeline issues every failed one as an :class:`AdequacyWarning` (``--strict``: exit 2).
Thresholds and reasoning: ``docs/identification.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.identify import friction as friction_mod
from pamgen.identify import valve as valve_mod
from pamgen.identify.adequacy import (
    Finding,
    derivative_gain,
    noise_level,
    residual_size,
    residual_structure,
    size_floor,
    window_samples,
)
from pamgen.identify.area import WINDOW_S as AREA_WINDOW_S
from pamgen.identify.effects import ForceBalanceFit, RampSamples
from pamgen.identify.friction import FrictionFit
from pamgen.identify.io import IdentificationWarning
from pamgen.identify.valve import ValveFit
from pamgen.identify.valve_shape import iso_flow
from pamgen.model.parameters import Gas

#: relative bias of the force balance beyond which a structure is a warning (the A(z) aim is
#: 0.5 %: a structure of 0.3 % of the force held is a model error that size)
AREA_BIAS_MAX = 3.0e-3
#: relative bias of the valve flow (share of the run's mean |flow|) beyond which a warning
VALVE_BIAS_MAX = 0.03
#: friction-force bias (share of m g) beyond which a warning
FRICTION_BIAS_MAX = 5.0e-3
#: position and pressure bins
BINS = 12


class AdequacyWarning(IdentificationWarning):
    """A fit whose residuals show that its model does not describe the data."""


def _edges(x: np.ndarray) -> np.ndarray:
    e = np.quantile(x, np.linspace(0.0, 1.0, BINS + 1))
    e[-1] += 1e-12 * max(1.0, abs(e[-1]))
    return e


def area_findings(fb: ForceBalanceFit, smp: RampSamples, dt: float) -> list[Finding]:
    """Checks of the ramps' force balance (size; structure against z, p, load, direction).

    Parameters
    ----------
    fb : ForceBalanceFit
        The ramps' fit.
    smp : RampSamples
        Its samples and the data's noise level.
    dt : float
        Sample period of ``area.csv``, s.

    Returns
    -------
    list of Finding
        ``area.size``, ``area.position``, ``area.pressure``, ``area.load``, ``area.direction``.
    """
    A = npoly.polyval(smp.z, fb.coeffs)
    noise = float(
        np.sqrt(
            np.mean(
                (A * smp.sigma_p_Pa * smp.gain_p) ** 2 + (smp.m * smp.sigma_z_m * smp.gain_a) ** 2
            )
        )
    )
    r, held = fb.residual_N, fb.held_N
    n_w = window_samples(AREA_WINDOW_S, dt)
    rms = float(np.sqrt(np.mean(r**2)))
    effects = ", ".join(fb.estimated) or "none"
    return [
        residual_size(
            "area.size",
            rms,
            noise,
            f"an effect the force balance lacks (estimated: {effects}); see the structure checks",
            size_floor(AREA_BIAS_MAX, held),
        ),
        residual_structure(
            "area.position",
            r,
            held,
            smp.z,
            _edges(smp.z),
            n_w,
            AREA_BIAS_MAX,
            "z [m]",
            "A(z) has a shape the fifth-order polynomial cannot follow, or a position-dependent "
            "effect (an A(z) shape error, a volume/encoder scale error)",
        ),
        residual_structure(
            "area.pressure",
            r,
            held,
            smp.P,
            _edges(smp.P),
            n_w,
            AREA_BIAS_MAX,
            "p - p0 [Pa]",
            "the force is not proportional to p - p0: a pressure-sensor gain error or a "
            "nonlinear sensor, or an offset the fit did not estimate",
        ),
        residual_structure(
            "area.load",
            r,
            held,
            smp.m,
            None,
            n_w,
            AREA_BIAS_MAX,
            "load [kg]",
            "a load-dependent misfit: a sensor offset not estimated, a wrong load mass, or a "
            "force-dependent effect not in the model",
        ),
        residual_structure(
            "area.direction",
            r,
            held,
            smp.m * smp.s,
            None,
            n_w,
            AREA_BIAS_MAX,
            "signed load (kg, + up, - down)",
            "a direction-dependent force the model lacks: hysteresis not proportional to the "
            "force, or friction other than Coulomb + viscous (stiction, Stribeck)",
        ),
    ]


def friction_findings(
    fr: FrictionFit,
    coeffs: tuple[float, ...],
    sigma_p: float,
    sigma_z: float,
    dt: float,
    g: float,
) -> list[Finding]:
    """Checks of the friction moves' fit (size; structure against direction and load).

    Parameters
    ----------
    fr : FrictionFit
        The friction fit.
    coeffs : tuple of float
        A(z) (for the force noise).
    sigma_p, sigma_z : float
        Noise of the raw pressure (Pa) and position (m): the ramps' (the same sensors).
    dt : float
        Sample period of ``friction.csv``, s.
    g : float
        Gravity, m/s^2.

    Returns
    -------
    list of Finding
        ``friction.size``, ``friction.direction`` (none without cruising samples).
    """
    if fr.residual_N.size == 0:
        return []
    g0 = derivative_gain(friction_mod.WINDOW_S, dt, 0)
    g2 = derivative_gain(friction_mod.WINDOW_S, dt, 2)
    A = npoly.polyval(fr.z_m, coeffs)
    noise = float(np.sqrt(np.mean((A * sigma_p * g0) ** 2 + (fr.load_kg * sigma_z * g2) ** 2)))
    force_scale = fr.load_kg * g
    n_w = window_samples(friction_mod.WINDOW_S, dt)
    rms = float(np.sqrt(np.mean(fr.residual_N**2)))
    s = np.sign(fr.zdot_m_per_s)
    return [
        residual_size(
            "friction.size",
            rms,
            noise,
            "friction or dynamics the model lacks (Stribeck, a lagged sensor, spool dynamics)",
            size_floor(FRICTION_BIAS_MAX, force_scale),
        ),
        residual_structure(
            "friction.direction",
            fr.residual_N,
            force_scale,
            fr.load_kg * s,
            None,
            n_w,
            FRICTION_BIAS_MAX,
            "signed load (kg, + up, - down)",
            "the up/down friction gap changes with the load: hysteresis not (fully) estimated",
        ),
    ]


def valve_findings(vf: ValveFit, gas: Gas, dt: float) -> list[Finding]:
    """Checks of the valve fit (size; structure against the pressure ratio per direction).

    Parameters
    ----------
    vf : ValveFit
        The valve fit (its runs carry the raw pressures and measured flows).
    gas : Gas
        Gas constants.
    dt : float
        Sample period of ``valve.csv``, s.

    Returns
    -------
    list of Finding
        ``valve.size``, ``valve.shape``.
    """
    runs = [r for r in vf.runs if r.direction]
    p = np.concatenate([r.p_Pa for r in runs])
    u = np.concatenate([np.full(r.p_Pa.size, r.U_V) for r in runs])
    y = np.concatenate([r.mdot_kg_per_s for r in runs])
    d = np.concatenate([np.full(r.p_Pa.size, r.direction) for r in runs])
    fit = valve_model_flow(vf, gas, p, u)
    res = y - fit
    ratio = np.clip(
        np.where(d > 0, p / gas.supply_pressure_Pa, gas.ambient_pressure_Pa / p), 0.0, 0.999
    )
    scale = np.concatenate(
        [np.full(r.p_Pa.size, np.mean(np.abs(r.mdot_kg_per_s)) or 1.0) for r in runs]
    )
    n_w = window_samples(valve_mod.WINDOW_S, dt)
    g1 = derivative_gain(valve_mod.WINDOW_S, dt, 1)
    sigma_p = float(np.median([noise_level(r.p_Pa) for r in runs if r.p_Pa.size > 10]))
    noise = sigma_p * g1 * vf.vessel_m3 / (gas.R_J_per_kgK * gas.T_K)
    rms = float(np.sqrt(np.mean(res**2)))
    return [
        residual_size(
            "valve.size",
            rms,
            noise,
            f"the flow law ({vf.flow}) does not describe the valve: another flow shape, "
            "leakage, or a vessel that is not isothermal",
            size_floor(VALVE_BIAS_MAX, scale),
        ),
        residual_structure(
            "valve.shape",
            res,
            scale,
            d * np.digitize(ratio, np.linspace(0.0, 1.0, BINS + 1)),
            None,
            n_w,
            VALVE_BIAS_MAX,
            "direction x pressure-ratio bin",
            f"the flow's dependence on the pressure ratio is not {vf.flow}'s: a different "
            "critical ratio or flow shape",
        ),
    ]


def valve_model_flow(vf: ValveFit, gas: Gas, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The chosen valve model's flow, kg/s.

    Parameters
    ----------
    vf : ValveFit
        The valve fit (Saint-Venant or ISO 6358).
    gas : Gas
        Gas constants.
    p, u : numpy.ndarray
        Pressure (Pa, offset removed) and set-point voltage (V).

    Returns
    -------
    numpy.ndarray
        Flow into the vessel, kg/s.
    """
    if vf.flow == "iso6358" and vf.iso is not None:
        i = vf.iso
        theta = np.array(
            [
                i.conductance_m3_per_sPa_per_V,
                i.critical_ratio,
                i.zero_shift_V,
                i.deadzone_halfwidth_V,
            ]
        )
        return iso_flow(gas, p, u, theta)
    c, u0, h = vf.area_gain_m2_per_V, vf.zero_shift_V, vf.deadzone_halfwidth_V
    f = valve_mod.flow_model(gas, p.size)
    return np.asarray(f(p[None, :], u[None, :], c, u0, h), float).ravel()
