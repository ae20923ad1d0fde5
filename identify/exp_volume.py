"""The muscle's volume at a clamp position: a clamped fill compared with a vessel fill.

With the trolley clamped (zdot = 0) eq. 3 is dp/dt = chi R T mdot / V(z); the rigid isothermal
vessel of the valve experiment, filled at the same voltage, obeys dp/dt = R T mdot / V_vessel
(docs/identification.md).  At the same pressure the valve delivers the same mass flow
mdot = phi(p, U) to both, whatever phi is, so

    V(z) = chi V_vessel (dp/dt)_vessel / (dp/dt)_muscle      at equal p,

with no valve model at all: the area gain, the dead zone, the flow law and a pressure-sensor
offset (the same sensor reads both) cancel.  What remains is chi (``gas.polytropic_exponent``
of the parameter file: the muscle's fill is polytropic, the vessel's isothermal) and the vessel
volume.  Both pressure histories are fitted by a cubic in time over their common pressure
range (the first :data:`SKIP_S` of each run cut: spool travel), and the ratio is evaluated at
:data:`LEVELS` pressures; its spread over them is the check that the premise holds (a
leaking clamp or a muscle exchanging heat bends it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: cut at the start of each fill (spool travel, the filter of the sensor), s
SKIP_S = 0.15
#: pressures the ratio is evaluated at
LEVELS = 16
#: margin inside the common pressure range, Pa; the least common range, Pa
MARGIN_PA, MIN_RANGE_PA = 2.0e3, 20.0e3
#: largest spread of the ratio over the levels before a warning, relative
MAX_SPREAD = 0.02


class VolumeError(ValueError):
    """A clamped fill that cannot give a volume (the message says why)."""


@dataclass(frozen=True)
class ClampedVolume:
    """One volume point.

    Attributes
    ----------
    z_m : float
        Clamp position (median of the encoder over the fill), m.
    V_m3 : float
        Inner volume, m^3.
    spread : float
        (max - min) / mean of the ratio over the pressure levels, 1.
    p_range_Pa : tuple of float
        The pressures compared, Pa.
    """

    z_m: float
    V_m3: float
    spread: float
    p_range_Pa: tuple[float, float]


def _fit(t: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ok = np.isfinite(p) & (t >= t[0] + SKIP_S)
    t, p = t[ok], p[ok]
    if t.size < 8:
        raise VolumeError(f"only {t.size} samples after the first {SKIP_S} s")
    c = np.polynomial.polynomial.polyfit(t - t[0], p, 3)
    return t - t[0], np.polynomial.polynomial.polyval(t - t[0], c), c


def clamped_volume(
    t_m: np.ndarray,
    p_m: np.ndarray,
    z_m: np.ndarray,
    t_v: np.ndarray,
    p_v: np.ndarray,
    vessel_m3: float,
    chi: float,
) -> ClampedVolume:
    """The volume of one clamped fill against the vessel fill at the same voltage.

    Parameters
    ----------
    t_m, p_m, z_m : numpy.ndarray
        The clamped fill: time [s], pressure [Pa], encoder [m] (NaN: lost samples).
    t_v, p_v : numpy.ndarray
        The vessel fill at the same voltage: time [s], pressure [Pa].
    vessel_m3 : float
        The vessel's volume, m^3.
    chi : float
        Polytropic exponent of the muscle's fill, 1.

    Returns
    -------
    ClampedVolume
        The point.

    Raises
    ------
    VolumeError
        Too few samples, or too small a common pressure range.
    """
    tm, pm_fit, cm = _fit(np.asarray(t_m, float), np.asarray(p_m, float))
    tv, pv_fit, cv = _fit(np.asarray(t_v, float), np.asarray(p_v, float))
    lo = max(pm_fit.min(), pv_fit.min()) + MARGIN_PA
    hi = min(pm_fit.max(), pv_fit.max()) - MARGIN_PA
    if hi - lo < MIN_RANGE_PA:
        raise VolumeError(
            f"the fills share only {max(hi - lo, 0.0) / 1e3:.1f} kPa of pressure "
            f"(at least {MIN_RANGE_PA / 1e3:g} kPa needed): the vessel run ends too low, or the "
            "clamped fill too early"
        )
    levels = np.linspace(lo, hi, LEVELS)
    rates = []
    for t, p_fit, c in ((tm, pm_fit, cm), (tv, pv_fit, cv)):
        order = np.argsort(p_fit)
        t_at = np.interp(levels, p_fit[order], t[order])
        rates.append(np.polynomial.polynomial.polyval(t_at, np.polynomial.polynomial.polyder(c)))
    ratio = chi * vessel_m3 * rates[1] / rates[0]
    if np.any(rates[0] <= 0.0) or np.any(rates[1] <= 0.0):
        raise VolumeError("a fill does not rise over the common pressure range")
    z = np.asarray(z_m, float)
    v = float(np.mean(ratio))
    return ClampedVolume(float(np.nanmedian(z)), v, float(np.ptp(ratio) / v), (lo, hi))
