"""Rules of the ``[gas]`` section: gas constants, temperatures, ambient and supply pressure."""

from __future__ import annotations

from typing import Any

from pamgen.model.param_rules.base import _fmt, _range_rule, _rule

#: heaviest plausible supply: beyond industrial compressed air and any fluidic muscle, Pa
_SUPPLY_MAX_PA = 2.0e6


_range_rule(
    "gas.R_J_per_kgK", 100.0, 5000.0, "J/(kg K)", "a specific gas constant (dry air 287.06)"
)
_range_rule(
    "gas.T_K",
    200.0,
    400.0,
    "K",
    "an absolute temperature in kelvin (a value in degrees Celsius is far below)",
)
_range_rule(
    "gas.supply_T_K",
    200.0,
    400.0,
    "K",
    "an absolute temperature in kelvin (a value in degrees Celsius is far below)",
)
_range_rule(
    "gas.heat_capacity_ratio",
    1.0,
    5.0 / 3.0,
    "1",
    "cp/cv of an ideal gas (air 1.4, monatomic at most 5/3)",
    lo_open=True,
)
_range_rule(
    "gas.ambient_pressure_Pa",
    5.0e4,
    1.2e5,
    "Pa",
    "the atmosphere, absolute, in Pa (not bar, not relative)",
)


@_rule(
    "gas.polytropic_exponent",
    "must lie in [1, gas.heat_capacity_ratio]: between isothermal and adiabatic (eq. 2)",
)
def _polytropic(p: Any) -> str | None:
    chi, eta = p.gas.polytropic_exponent, p.gas.heat_capacity_ratio
    return None if 1.0 <= chi <= eta else f"got {_fmt(chi)} with heat_capacity_ratio {_fmt(eta)}"


@_rule("gas.supply_pressure_Pa", "must exceed gas.ambient_pressure_Pa (p0 < ps)")
def _supply_above_ambient(p: Any) -> str | None:
    ps, p0 = p.gas.supply_pressure_Pa, p.gas.ambient_pressure_Pa
    return None if ps > p0 else f"got ps = {_fmt(ps)} Pa <= p0 = {_fmt(p0)} Pa"


@_rule(
    "gas.supply_pressure_Pa",
    f"must be at most {_SUPPLY_MAX_PA:.0f} Pa: more than industrial compressed air "
    "(check the units: Pa, absolute)",
)
def _supply_plausible(p: Any) -> str | None:
    ps = p.gas.supply_pressure_Pa
    return None if ps <= _SUPPLY_MAX_PA else f"got {_fmt(ps)} Pa"
