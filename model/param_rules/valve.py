"""Rules of the ``[valve]`` section: gains, voltage range, dead zone and safe voltage."""

from __future__ import annotations

from typing import Any

from pamgen.model.param_rules.base import WARNING, _fmt, _magnitude_rule, _rule, _sign_rule

#: set-point inputs of proportional valves are +-10 V, 0..10 V or a current loop; +-100 V
#: bounds any of them (a larger number is a unit mistake, mV for V)
_VOLTAGE_MAX_V = 100.0

_sign_rule("valve.area_gain_m2_per_V", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "valve.area_gain_m2_per_V",
    1.0e-9,
    1.0e-4,
    "m^2/V",
    "a proportional valve's opening per volt, from 0.001 mm^2/V (a micro valve) to "
    "100 mm^2/V (an 11 mm orifice per volt)",
)
for _key in ("valve.voltage_min_V", "valve.voltage_max_V"):
    _magnitude_rule(
        _key,
        0.0,
        _VOLTAGE_MAX_V,
        "V",
        "a valve set-point voltage (+-10 V or 0..10 V inputs; larger numbers are mV, not V)",
        applies=lambda x: True,
        absolute=True,
    )
_sign_rule("valve.deadzone_halfwidth_V", "must be >= 0", lambda x: x >= 0)
_sign_rule("valve.blend_width_V", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "valve.blend_width_V",
    1.0e-4,
    10.0,
    "V",
    "below 0.1 mV (one step of a 16-bit DAC over 10 V) the crossing of the dead zone is a jump",
)

_sign_rule("valve.spool_time_constant_s", "must be >= 0", lambda x: x >= 0)
_magnitude_rule(
    "valve.spool_time_constant_s",
    1.0e-4,
    0.1,
    "s",
    "proportional valves' spools follow their set-point within 0.1-100 ms (Festo MPYE: about "
    "3 ms); a larger number is ms, not s",
)


@_rule("valve.voltage_max_V", "must exceed valve.voltage_min_V")
def _voltage_order(p: Any) -> str | None:
    lo, hi = p.valve.voltage_min_V, p.valve.voltage_max_V
    return None if lo < hi else f"got [{_fmt(lo)}, {_fmt(hi)}] V"


def _blend_zone(p: Any) -> tuple[float, float]:
    v = p.valve
    half = v.deadzone_halfwidth_V + v.blend_width_V
    return v.zero_shift_V - half, v.zero_shift_V + half


@_rule(
    "valve.voltage_min_V",
    "must lie below the dead zone and its blend, "
    "zero_shift_V - deadzone_halfwidth_V - blend_width_V",
)
def _deadzone_above_min(p: Any) -> str | None:
    lo, _ = _blend_zone(p)
    vmin = p.valve.voltage_min_V
    return None if vmin < lo else f"got {_fmt(vmin)} V, dead zone with blend starts at {lo:.4g} V"


@_rule(
    "valve.voltage_max_V",
    "must lie above the dead zone and its blend, "
    "zero_shift_V + deadzone_halfwidth_V + blend_width_V",
)
def _deadzone_below_max(p: Any) -> str | None:
    _, hi = _blend_zone(p)
    vmax = p.valve.voltage_max_V
    return None if hi < vmax else f"got {_fmt(vmax)} V, dead zone with blend ends at {hi:.4g} V"


@_rule("valve.safe_voltage_V", "must lie within [valve.voltage_min_V, valve.voltage_max_V]")
def _safe_in_range(p: Any) -> str | None:
    v = p.valve
    ok = v.voltage_min_V <= v.safe_voltage_V <= v.voltage_max_V
    return None if ok else f"got {_fmt(v.safe_voltage_V)} V"


@_rule(
    "valve.safe_voltage_V",
    "should lie inside the dead zone (zero_shift_V +- deadzone_halfwidth_V), "
    "else a fault moves the load",
    WARNING,
)
def _safe_in_deadzone(p: Any) -> str | None:
    v = p.valve
    if not v.voltage_min_V <= v.safe_voltage_V <= v.voltage_max_V:
        return None  # reported as an error
    off = abs(v.safe_voltage_V - v.zero_shift_V)
    return None if off <= v.deadzone_halfwidth_V else f"{off:.4g} V from the shifted zero"


@_rule("valve.flow_law", "must be 0 (Saint-Venant, eq. 5) or 1 (ISO 6358)")
def _flow_law(p: Any) -> str | None:
    n = p.valve.flow_law
    return None if n in (0, 1) else f"got {n}"


@_rule(
    "valve.critical_ratio",
    "must lie in (0, 1): the ISO 6358 pressure ratio below which the flow is choked",
)
def _critical_ratio(p: Any) -> str | None:
    b = p.valve.critical_ratio
    return None if 0.0 < b < 1.0 else f"got {_fmt(b)}"
