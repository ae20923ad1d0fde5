"""Rules of the ``[muscle]`` section: V(z) and A(z) on the operating range."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import (
    WARNING,
    _extrema,
    _magnitude_rule,
    _operating_range,
    _range_rule,
    _rule,
    _sign_rule,
)


@_rule("muscle.volume_coeffs", "V(z) must be > 0 on [controller.z_min_m, controller.z_max_m]")
def _volume_positive(p: Any) -> str | None:
    vmin, zmin, _, _ = _extrema(p.muscle.volume_coeffs, *_operating_range(p))
    return None if vmin > 0 else f"V = {vmin:.4g} m^3 at z = {zmin:.4f} m"


@_rule(
    "muscle.volume_coeffs",
    "V(z) should increase with z on [controller.z_min_m, controller.z_max_m] "
    "(the muscle swells as it contracts)",
    WARNING,
)
def _volume_increasing(p: Any) -> str | None:
    dv = tuple(npoly.polyder(np.asarray(p.muscle.volume_coeffs, float)))
    dmin, zmin, _, _ = _extrema(dv, *_operating_range(p))
    return None if dmin > 0 else f"dV/dz = {dmin:.4g} m^2 at z = {zmin:.4f} m"


@_rule("muscle.area_coeffs", "A(z) must be > 0 on [controller.z_min_m, controller.z_max_m]")
def _area_positive(p: Any) -> str | None:
    amin, zmin, _, _ = _extrema(p.muscle.area_coeffs, *_operating_range(p))
    return None if amin > 0 else f"A = {amin:.4g} m^2 at z = {zmin:.4f} m"


@_rule(
    "muscle.area_coeffs",
    "A(z) must decrease strictly on [controller.z_min_m, controller.z_max_m] "
    "(the pull drops with the stroke)",
)
def _area_decreasing(p: Any) -> str | None:
    da = tuple(npoly.polyder(np.asarray(p.muscle.area_coeffs, float)))
    _, _, dmax, zmax = _extrema(da, *_operating_range(p))
    return None if dmax < 0 else f"dA/dz = {dmax:.4g} m >= 0 at z = {zmax:.4f} m"


#: plausible values of V(z) and A(z) on the operating range: from a 1 mL / 1 mm^2 micro muscle
#: to 100 L / 0.1 m^2, beyond the largest fluidic muscles (a 9 m DMSP-40 holds about 11 L)
_VOLUME_RANGE_M3 = (1.0e-6, 0.1)
_AREA_RANGE_M2 = (1.0e-6, 0.1)
#: sum |c_i| |z|^i <= this * |P(z)|: the float evaluation of P then errs by at most
#: this * 2^-23 ~ 1.2e-4 relative (rounding of each term), a well-conditioned polynomial
_CONDITION_MAX = 1000.0


def _in_range(coeffs: tuple[float, ...], lo: float, hi: float, bounds: tuple[float, float]) -> str:
    vmin, zmin, vmax, zmax = _extrema(coeffs, lo, hi)
    if not vmin > 0:
        return ""  # not positive: reported by the positivity rule
    if vmin < bounds[0]:
        return f"{vmin:.4g} at z = {zmin:.4f} m"
    if not vmax <= bounds[1]:
        return f"{vmax:.4g} at z = {zmax:.4f} m"
    return ""


def _condition(coeffs: tuple[float, ...], lo: float, hi: float) -> str:
    c = np.asarray(coeffs, float)
    z = np.linspace(lo, hi, 401)
    with np.errstate(all="ignore"):
        val = np.abs(npoly.polyval(z, c))
        terms = npoly.polyval(np.abs(z), np.abs(c))
        ratio = terms / val
    if not np.all(val > 0):
        return ""  # not positive somewhere: reported by the positivity rule
    k = int(np.argmax(np.where(np.isfinite(ratio), ratio, np.inf)))
    r = ratio[k]
    return "" if r <= _CONDITION_MAX else f"sum of |terms| / |value| = {r:.4g} at z = {z[k]:.4f} m"


@_rule(
    "muscle.volume_coeffs",
    f"V(z) must be plausible on the operating range, {_VOLUME_RANGE_M3[0]:g} .. "
    f"{_VOLUME_RANGE_M3[1]:g} m^3 (1 mL .. 100 L: the inner volume of a fluidic muscle)",
)
def _volume_plausible(p: Any) -> str | None:
    return _in_range(p.muscle.volume_coeffs, *_operating_range(p), _VOLUME_RANGE_M3) or None


@_rule(
    "muscle.area_coeffs",
    f"A(z) must be plausible on the operating range, {_AREA_RANGE_M2[0]:g} .. "
    f"{_AREA_RANGE_M2[1]:g} m^2 (1 mm^2 .. 0.1 m^2: 0.6 N .. 60 kN per 6 bar)",
)
def _area_plausible(p: Any) -> str | None:
    return _in_range(p.muscle.area_coeffs, *_operating_range(p), _AREA_RANGE_M2) or None


@_rule(
    "muscle.volume_coeffs",
    "must be well conditioned on the operating range: "
    f"sum |b_i| |z|^i <= {_CONDITION_MAX:g} |V(z)| "
    "(else the float build loses more than 1e-4 of V(z) to cancellation)",
)
def _volume_conditioned(p: Any) -> str | None:
    return _condition(p.muscle.volume_coeffs, *_operating_range(p)) or None


@_rule(
    "muscle.area_coeffs",
    "must be well conditioned on the operating range: "
    f"sum |c_i| |z|^i <= {_CONDITION_MAX:g} |A(z)| "
    "(else the float build loses more than 1e-4 of A(z) to cancellation)",
)
def _area_conditioned(p: Any) -> str | None:
    return _condition(p.muscle.area_coeffs, *_operating_range(p)) or None


_range_rule(
    "muscle.hysteresis_fraction",
    0.0,
    0.5,
    "1",
    "the share of the muscle force lost to hysteresis (a few %); at 1 the muscle would "
    "deliver nothing while contracting",
)
_sign_rule("muscle.hysteresis_length_m", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "muscle.hysteresis_length_m",
    1.0e-6,
    0.1,
    "m",
    "the travel over which the muscle's hysteresis reverses, from 1 um to 100 mm (a larger "
    "number is mm, not m)",
)
