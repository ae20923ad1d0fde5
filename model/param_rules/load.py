"""Rules of the ``[load]`` section: mass, gravity, friction, and that the muscle holds the load."""

from __future__ import annotations

from typing import Any

from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import (
    WARNING,
    _magnitude_rule,
    _operating_range,
    _range_rule,
    _rule,
    _sign_rule,
    _UnavailableError,
)

#: Earth's surface gravity lies in [9.78, 9.84] m/s^2
_EARTH_GRAVITY = (9.76, 9.86)


_sign_rule("load.mass_kg", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "load.mass_kg",
    0.01,
    1.0e4,
    "kg",
    "a trolley's moving mass, from a 10 g end fitting to 10 t (beyond any muscle's pull)",
)
_sign_rule("load.gravity_m_per_s2", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "load.gravity_m_per_s2",
    0.1,
    30.0,
    "m/s^2",
    "gravity along the stroke (an inclined rig has less; 30 m/s^2 exceeds Jupiter's surface)",
)
_range_rule(
    "load.gravity_m_per_s2", *_EARTH_GRAVITY, "m/s^2", "Earth's surface gravity", severity=WARNING
)
_sign_rule("load.coulomb_friction_N", "must be >= 0", lambda x: x >= 0)
_magnitude_rule(
    "load.coulomb_friction_N",
    0.0,
    1.0e5,
    "N",
    "a bearing's friction, not a brake: 100 kN exceeds any muscle's pull",
    applies=lambda x: x >= 0,
)
_sign_rule("load.viscous_friction_Ns_per_m", "must be >= 0", lambda x: x >= 0)
_magnitude_rule(
    "load.viscous_friction_Ns_per_m",
    0.0,
    1.0e5,
    "N s/m",
    "at a slow 0.1 m/s it would resist with 10 kN, more than any muscle pulls",
    applies=lambda x: x >= 0,
)
_sign_rule("load.friction_tanh_velocity_m_per_s", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "load.friction_tanh_velocity_m_per_s",
    1.0e-6,
    0.1,
    "m/s",
    "the velocity that smooths the Coulomb friction's sign: below 1 um/s it is a jump no "
    "sampled model resolves, above 0.1 m/s it is no longer Coulomb friction",
)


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
    "load.coulomb_friction_N",
    "the muscle must lift the load against the Coulomb friction somewhere in the operating "
    "range: m g + f_c <= (controller.pressure_max_Pa - p0) A(controller.z_min_m)",
)
def _friction_liftable(p: Any) -> str | None:
    lo, _ = _operating_range(p)
    f, w, fc = _hold_force(p, lo), _weight(p), p.load.coulomb_friction_N
    if f < w or not fc >= 0:
        return None  # the load alone is too heavy, or the sign is wrong: reported above
    return None if w + fc <= f else f"pull {f:.4g} N < weight {w:.4g} N + friction {fc:.4g} N"
