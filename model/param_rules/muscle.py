"""Rules of the ``[muscle]`` section: V(z) and A(z) on the operating range."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import WARNING, _extrema, _operating_range, _rule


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
