"""Rules of the ``[load]`` section: mass, gravity, friction, and that the muscle holds the load."""

from __future__ import annotations

from typing import Any

from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import (
    WARNING,
    _operating_range,
    _range_rule,
    _rule,
    _sign_rule,
    _UnavailableError,
)

#: Earth's surface gravity lies in [9.78, 9.84] m/s^2
_EARTH_GRAVITY = (9.76, 9.86)


_sign_rule("load.mass_kg", "must be > 0", lambda x: x > 0)
_sign_rule("load.gravity_m_per_s2", "must be > 0", lambda x: x > 0)
_range_rule(
    "load.gravity_m_per_s2", *_EARTH_GRAVITY, "m/s^2", "Earth's surface gravity", severity=WARNING
)
_sign_rule("load.coulomb_friction_N", "must be >= 0", lambda x: x >= 0)
_sign_rule("load.viscous_friction_Ns_per_m", "must be >= 0", lambda x: x >= 0)
_sign_rule("load.friction_tanh_velocity_m_per_s", "must be > 0", lambda x: x > 0)


def _hold_force(p: Any, z: float) -> float:
    dp = p.controller.pressure_max_Pa - p.gas.ambient_pressure_Pa
    if not dp > 0:
        raise _UnavailableError("controller.pressure_max_Pa")  # reported by the pressure rules
    return float(dp * npoly.polyval(z, p.muscle.area_coeffs))


def _weight(p: Any) -> float:
    m, g = p.load.mass_kg, p.load.gravity_m_per_s2
    if not (m > 0 and g > 0):
        raise _UnavailableError("load")
    return m * g


@_rule(
    "load.mass_kg",
    "the muscle must hold the load somewhere in the operating range: "
    "(controller.pressure_max_Pa - p0) A(controller.z_min_m) >= m g",
)
def _load_liftable(p: Any) -> str | None:
    lo, _ = _operating_range(p)
    f, w = _hold_force(p, lo), _weight(p)
    return None if f >= w else f"holding force {f:.4g} N < weight {w:.4g} N at z_min"


@_rule(
    "controller.z_max_m",
    "the load should be holdable up to z_max_m at controller.pressure_max_Pa",
    WARNING,
)
def _load_holdable(p: Any) -> str | None:
    lo, hi = _operating_range(p)
    w = _weight(p)
    if _hold_force(p, lo) < w or _hold_force(p, hi) >= w:
        return None  # nothing holdable at all is the error above; or everything is fine
    for _ in range(60):  # bisection for the highest holdable z (A decreases there)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _hold_force(p, mid) >= w else (lo, mid)
    return f"held only up to z = {lo:.4f} m"
