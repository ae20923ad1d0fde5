"""A(z) from the slow ramps with the sensor offset, hysteresis and Coulomb friction estimated.

The experiment and its checks are those of :mod:`pamgen.identify.area` (load and position
coverage, both directions, A positive and decreasing); the fit is the force balance of
:mod:`pamgen.identify.effects`, so an offset or hysteresis in the data is estimated
instead of being absorbed into A(z) and f_c (issue 16).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.identify.adequacy import window_samples
from pamgen.identify.area import (
    MIN_LOAD_SPAN_KG,
    MIN_LOADS,
    MIN_POINTS,
    WINDOW_S,
    AreaFit,
)
from pamgen.identify.effects import (
    MIN_LOADS_EFFECTS,
    ForceBalanceFit,
    RampSamples,
    fit_force_balance,
    ramp_samples,
)
from pamgen.identify.fit import check_coverage, fit_stats, require_shape
from pamgen.identify.io import IdentificationError, Table, warn
from pamgen.model.parameters import Gas, Load

#: an effect estimate counts as present beyond this many standard errors
EFFECT_SIGNIFICANCE = 4.0
#: a pressure-sensor offset beyond this is refused, Pa: 2 % of a 10-bar sensor's span is a
#: broken or mis-zeroed sensor, not a calibration error (smaller ones are estimated and removed)
OFFSET_REFUSE_PA = 20.0e3


def _checks(tab: Table, smp: RampSamples, z_range: tuple[float, float], notes: list[str]) -> None:
    if smp.z.size < MIN_POINTS:
        raise IdentificationError(
            tab.path,
            f"too few points: {smp.z.size} usable sample(s) after "
            f"exclusions, at least {MIN_POINTS} needed",
        )
    loads = np.unique(np.round(smp.m, 6))
    if loads.size < MIN_LOADS or loads[-1] - loads[0] < MIN_LOAD_SPAN_KG:
        raise IdentificationError(
            tab.path,
            f"too little load coverage: loads {', '.join(f'{x:g}' for x in loads)} kg; "
            f"at least {MIN_LOADS} distinct loads spanning {MIN_LOAD_SPAN_KG:g} kg are "
            "needed (the paper uses 30 to 120 kg)",
        )
    if smp.n_low:
        notes.append(
            warn(tab.path, f"{smp.n_low} sample(s) with p <= p0 excluded (eq. 13 needs p > p0)")
        )
    check_coverage(tab.path, smp.z, z_range, "A(z)")


def _check_offset(tab: Table, fb: ForceBalanceFit, p0: float) -> None:
    """Refuse relative (gauge) pressures and an offset beyond :data:`OFFSET_REFUSE_PA`."""
    if "offset" not in fb.estimated:
        return
    d = fb.offset_Pa
    told = f"at zero force the pressure reads {d / 1e3:+.2f} kPa above p0"
    if d < -0.5 * p0:
        raise IdentificationError(
            tab.path,
            f"pressures look relative (gauge), not absolute: {told}, i.e. about -p0 = "
            f"{-p0 / 1e3:.1f} kPa. p_Pa must be absolute: add the ambient pressure",
        )
    if abs(d) > OFFSET_REFUSE_PA:
        raise IdentificationError(
            tab.path,
            f"a pressure-sensor offset: {told}, beyond the {OFFSET_REFUSE_PA / 1e3:g} kPa "
            "accepted (smaller offsets are estimated and removed): zero the sensor",
        )


def identify_area_effects(
    tab: Table,
    gas: Gas,
    load: Load,
    friction: tuple[float, float],
    z_range: tuple[float, float],
) -> tuple[AreaFit, ForceBalanceFit, RampSamples]:
    """Fit A(z), the pressure offset, the hysteresis and f_c to ``area.csv``.

    Parameters
    ----------
    tab : Table
        ``area.csv`` (:func:`pamgen.identify.area.read_area`).
    gas, load : Gas, Load
        p0; g and eps.
    friction : tuple of float
        ``(f_c, f_v)``: f_v is held (N s/m); f_c is used only where the ramps cannot give it
        (one direction), N.
    z_range : tuple of float
        Operating range, m.

    Returns
    -------
    area : AreaFit
        A(z) and the per-sample areas (corrected for offset and hysteresis).
    fb : ForceBalanceFit
        The effect estimates and residuals.
    samples : RampSamples
        The samples and the data's noise level.

    Raises
    ------
    IdentificationError
        Too few points, too little coverage, an A(z) not positive/decreasing.
    """
    p0, g, eps = gas.ambient_pressure_Pa, load.gravity_m_per_s2, load.friction_tanh_velocity_m_per_s
    notes = list(tab.notes)
    smp = ramp_samples(tab, p0, eps)
    _checks(tab, smp, z_range, notes)
    both = set(np.unique(smp.s).astype(int).tolist()) == {-1, 1}
    n_loads = np.unique(np.round(smp.m, 6)).size
    est: list[str] = []
    if n_loads >= MIN_LOADS_EFFECTS:
        est.append("offset")
    if both:
        est.append("coulomb")
        if n_loads >= MIN_LOADS_EFFECTS:
            est.append("hysteresis")
    else:
        notes.append(
            warn(
                tab.path,
                "ramps in one direction only: an error in f_c biases A(z) by f_c/(p - p0), "
                "and hysteresis cannot be estimated; ramp up and down",
            )
        )
    fb = fit_force_balance(
        smp,
        g,
        eps,
        friction[1],
        friction[0],
        tuple(est),
        window_samples(WINDOW_S, smp.sample_period_s),
    )
    if "hysteresis" in est and fb.hysteresis < -EFFECT_SIGNIFICANCE * fb.stderr["hysteresis"]:
        notes.append(
            warn(
                tab.path,
                f"hysteresis alpha = {fb.hysteresis:.4f} < 0: the muscle gives more force "
                "lifting than lowering, which no hysteresis does; check the load and the "
                "direction of z",
            )
        )
    _check_offset(tab, fb, p0)
    require_shape(tab.path, "A(z)", fb.coeffs, *z_range, positive=True, slope=-1)
    A = fb.area_samples(smp)
    dp = smp.P - fb.offset_Pa
    w = dp / np.median(dp)
    stats = fit_stats(A, npoly.polyval(smp.z, fb.coeffs), w)
    loads = tuple(float(x) for x in np.unique(np.round(smp.m, 6)))
    area = AreaFit(
        fb.coeffs,
        stats,
        loads,
        int(smp.z.size),
        smp.n_low,
        smp.n_standstill,
        smp.z,
        A,
        smp.m,
        smp.v,
        tab.path,
        notes,
        fb.offset_Pa if "offset" in est else None,
        fb.stderr.get("offset_Pa"),
    )
    return area, fb, smp
