"""The bad and questionable parameter files of the loader's tests: each one a mutation.

Every case is the reference rig (``params/reference_rig.toml``) parsed with :mod:`tomllib`,
changed by one mutation and written back (:func:`tests.support.hostile_params.toml_dumps`), or
raw text / bytes for files that must not parse.  ``tests/model/test_params.py`` runs them
through the command line, ``tests/model/test_param_rules.py`` in-process.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pamgen.model.param_io import ParameterError, ParameterWarning, params_from_dict
from pamgen.model.parameters import SECTIONS
from tests.support.hostile_params import REFERENCE

# ------------------------------------------------------------------------------- the cases
Mutation = Callable[[dict[str, Any]], None]


def setv(dotted: str, value: Any) -> Mutation:
    """Mutation setting ``section.key`` (or ``section.key[i]``) to ``value``."""
    m = re.fullmatch(r"(\w+)\.(\w+)(?:\[(\d+)\])?", dotted)
    assert m, dotted
    sec, key, idx = m.group(1), m.group(2), m.group(3)

    def mutate(d: dict[str, Any]) -> None:
        if idx is None:
            d[sec][key] = value
        else:
            d[sec][key][int(idx)] = value

    return mutate


def delete(sec: str, key: str | None = None) -> Mutation:
    def mutate(d: dict[str, Any]) -> None:
        if key is None:
            del d[sec]
        else:
            del d[sec][key]

    return mutate


def seq(*muts: Mutation) -> Mutation:
    def mutate(d: dict[str, Any]) -> None:
        for m in muts:
            m(d)

    return mutate


@dataclass(frozen=True)
class Case:
    """One kind of bad file: how it is made and what stderr must say about it."""

    id: str
    key: str  # the key the message must name (``section.key``, ``section`` or ``<file>``)
    rule: str  # a fragment of the rule text the message must contain
    mutate: Mutation | None = None  # mutation of the parsed reference
    text: str | bytes | None = None  # raw file content instead of a mutation
    path: str | None = None  # "missing" or "directory": no regular file at all
    extra: tuple[tuple[str, str], ...] = field(default_factory=tuple)  # more (key, rule)


CASES: tuple[Case, ...] = (
    # ---- the file itself
    Case("file-missing", "<file>", "cannot be read", path="missing"),
    Case("file-is-directory", "<file>", "cannot be read", path="directory"),
    Case("file-not-utf8", "<file>", "is not UTF-8", text=b"\xff\xfe[gas]\x00\x81\n"),
    Case("file-not-toml", "<file>", "is not valid TOML", text="[gas\nR_J_per_kgK = = 287\n"),
    Case(
        "file-duplicate-section",
        "<file>",
        "is not valid TOML",
        text=REFERENCE.read_text(encoding="utf-8") + "\n[load]\nmass_kg = 80.0\n",
    ),
    Case(
        "file-empty",
        "gas",
        "missing section",
        text="",
        extra=tuple((s, "missing section") for s in SECTIONS),
    ),
    # ---- sections and keys
    Case(
        "section-unknown",
        "valves",
        "unknown section (did you mean 'valve'?)",
        mutate=lambda d: d.update(valves={"area_gain_m2_per_V": 4.5e-6}),
    ),
    Case("section-missing", "valve", "missing section", mutate=delete("valve")),
    Case("section-not-a-table", "load", "must be a table", mutate=lambda d: d.update(load=90.0)),
    Case(
        "key-unknown",
        "load.mass",
        "unknown key (did you mean 'mass_kg'?)",
        mutate=setv("load.mass", 90.0),
    ),
    Case("key-missing", "gas.T_K", "missing key", mutate=delete("gas", "T_K")),
    # ---- types, lengths, finiteness
    Case(
        "type-string-for-number",
        "load.mass_kg",
        "must be a number, got a string",
        mutate=setv("load.mass_kg", "90 kg"),
    ),
    Case(
        "type-boolean-for-number",
        "controller.force_loop_gain_per_s",
        "must be a number, got a boolean",
        mutate=setv("controller.force_loop_gain_per_s", True),
    ),
    Case(
        "type-table-for-number",
        "valve.zero_shift_V",
        "must be a number, got a table",
        mutate=setv("valve.zero_shift_V", {"value": 0.12}),
    ),
    Case(
        "type-float-for-integer",
        "valve.flow_law",
        "must be an integer, got a float",
        mutate=setv("valve.flow_law", 0.5),
    ),
    Case(
        "type-array-for-scalar",
        "load.mass_kg",
        "must be a number, got an array",
        mutate=setv("load.mass_kg", [90.0]),
    ),
    Case(
        "type-scalar-for-array",
        "controller.observer_poles_per_s",
        "must be an array of 2 numbers, got a float",
        mutate=setv("controller.observer_poles_per_s", -80.0),
    ),
    Case(
        "array-too-short",
        "controller.tracking_poles_per_s",
        "must be an array of 3 numbers, got 2",
        mutate=setv("controller.tracking_poles_per_s", [-20.0, -25.0]),
    ),
    Case(
        "array-too-long",
        "muscle.area_coeffs",
        "must be an array of 6 numbers, got 7",
        mutate=lambda d: d["muscle"]["area_coeffs"].append(0.0),
    ),
    Case(
        "array-element-not-number",
        "muscle.volume_coeffs[2]",
        "must be a number, got a string",
        mutate=setv("muscle.volume_coeffs[2]", "-5.5e-3"),
    ),
    Case(
        "nonfinite-scalar",
        "gas.supply_T_K",
        "must be finite, got nan",
        mutate=setv("gas.supply_T_K", math.nan),
    ),
    Case(
        "nonfinite-array-element",
        "controller.observer_poles_per_s[1]",
        "must be finite, got -inf",
        mutate=setv("controller.observer_poles_per_s[1]", -math.inf),
    ),
    # ---- ranges (mostly unit mistakes)
    Case(
        "temperature-in-celsius",
        "gas.T_K",
        "must lie in [200, 400] K",
        mutate=seq(setv("gas.T_K", 20.0), setv("gas.supply_T_K", 20.0)),
        extra=(("gas.supply_T_K", "must lie in [200, 400] K"),),
    ),
    Case(
        "ambient-pressure-in-bar",
        "gas.ambient_pressure_Pa",
        "not bar",
        mutate=setv("gas.ambient_pressure_Pa", 1.01325),
    ),
    Case(
        "gas-constant-in-kJ",
        "gas.R_J_per_kgK",
        "specific gas constant",
        mutate=setv("gas.R_J_per_kgK", 0.287),
    ),
    Case(
        "heat-ratio-not-above-1",
        "gas.heat_capacity_ratio",
        "must lie in (1,",
        mutate=setv("gas.heat_capacity_ratio", 1.0),
    ),
    Case(
        "polytropic-above-adiabatic",
        "gas.polytropic_exponent",
        "between isothermal and adiabatic",
        mutate=setv("gas.polytropic_exponent", 1.5),
    ),
    Case(
        "supply-implausibly-high",
        "gas.supply_pressure_Pa",
        "must be at most 2000000 Pa",
        mutate=setv("gas.supply_pressure_Pa", 8.01325e6),
    ),
    # ---- physical consistency
    Case(
        "supply-not-above-ambient",
        "gas.supply_pressure_Pa",
        "(p0 < ps)",
        mutate=setv("gas.supply_pressure_Pa", 9.0e4),
        extra=(("controller.pressure_max_Pa", "below gas.supply_pressure_Pa"),),
    ),
    Case("mass-not-positive", "load.mass_kg", "must be > 0", mutate=setv("load.mass_kg", 0.0)),
    Case(
        "load-too-heavy", "load.mass_kg", "must hold the load", mutate=setv("load.mass_kg", 1000.0)
    ),
    Case(
        "gravity-not-positive",
        "load.gravity_m_per_s2",
        "must be > 0",
        mutate=setv("load.gravity_m_per_s2", -9.81),
    ),
    Case(
        "friction-negative",
        "load.coulomb_friction_N",
        "must be >= 0",
        mutate=seq(
            setv("load.coulomb_friction_N", -10.0), setv("load.viscous_friction_Ns_per_m", -30.0)
        ),
        extra=(("load.viscous_friction_Ns_per_m", "must be >= 0"),),
    ),
    Case(
        "friction-epsilon-zero",
        "load.friction_tanh_velocity_m_per_s",
        "must be > 0",
        mutate=setv("load.friction_tanh_velocity_m_per_s", 0.0),
    ),
    Case(
        "area-not-positive",
        "muscle.area_coeffs",
        "A(z) must be > 0",
        mutate=setv("muscle.area_coeffs[0]", 1.0e-3),
    ),
    Case(
        "area-increasing",
        "muscle.area_coeffs",
        "A(z) must decrease",
        mutate=setv("muscle.area_coeffs", [1.0e-3, 1.0e-3, 0.0, 0.0, 0.0, 0.0]),
    ),
    Case(
        "volume-not-positive",
        "muscle.volume_coeffs",
        "V(z) must be > 0",
        mutate=setv("muscle.volume_coeffs[0]", -5.0e-3),
    ),
    Case(
        "kp-not-positive",
        "controller.force_loop_gain_per_s",
        "Kp must be > 0",
        mutate=setv("controller.force_loop_gain_per_s", -50.0),
    ),
    Case(
        "tracking-pole-unstable",
        "controller.tracking_poles_per_s",
        "every pole must have a negative real part",
        mutate=setv("controller.tracking_poles_per_s[1]", 5.0),
    ),
    Case(
        "observer-pole-unstable",
        "controller.observer_poles_per_s",
        "every pole must have a negative real part",
        mutate=setv("controller.observer_poles_per_s[1]", 0.0),
    ),
    Case(
        "velocity-pole-unstable",
        "controller.velocity_observer_pole_per_s",
        "must be < 0",
        mutate=setv("controller.velocity_observer_pole_per_s", 300.0),
    ),
    Case(
        "encoder-resolution-not-positive",
        "sensors.encoder_resolution_m",
        "must be > 0",
        mutate=setv("sensors.encoder_resolution_m", 0.0),
    ),
    Case(
        "pressure-noise-negative",
        "sensors.pressure_noise_Pa",
        "must be >= 0",
        mutate=setv("sensors.pressure_noise_Pa", -1.0),
    ),
    Case(
        "hysteresis-negative",
        "muscle.hysteresis_fraction",
        "must lie in [0, 0.5]",
        mutate=setv("muscle.hysteresis_fraction", -0.01),
    ),
    Case(
        "hysteresis-whole-force",
        "muscle.hysteresis_fraction",
        "must lie in [0, 0.5]",
        mutate=setv("muscle.hysteresis_fraction", 1.0),
    ),
    Case(
        "hysteresis-length-zero",
        "muscle.hysteresis_length_m",
        "must be > 0",
        mutate=setv("muscle.hysteresis_length_m", 0.0),
    ),
    Case(
        "flow-law-unknown",
        "valve.flow_law",
        "must be 0 (Saint-Venant, eq. 5) or 1 (ISO 6358)",
        mutate=setv("valve.flow_law", 2),
    ),
    Case(
        "flow-law-not-integer",
        "valve.flow_law",
        "must be an integer",
        mutate=setv("valve.flow_law", 1.0),
    ),
    Case(
        "critical-ratio-one",
        "valve.critical_ratio",
        "must lie in (0, 1)",
        mutate=setv("valve.critical_ratio", 1.0),
    ),
    Case(
        "critical-ratio-zero",
        "valve.critical_ratio",
        "must lie in (0, 1)",
        mutate=setv("valve.critical_ratio", 0.0),
    ),
    Case(
        "return-speed-negative",
        "controller.range_return_speed_m_per_s",
        "must be >= 0",
        mutate=setv("controller.range_return_speed_m_per_s", -0.01),
    ),
    Case(
        "sample-period-not-positive",
        "controller.sample_period_s",
        "must be > 0",
        mutate=setv("controller.sample_period_s", 0.0),
    ),
    Case(
        "sample-period-too-long",
        "controller.sample_period_s",
        "Kp * Ts must be < 1",
        mutate=setv("controller.sample_period_s", 0.05),
    ),
    Case(
        "deadzone-beyond-voltage-max",
        "valve.voltage_max_V",
        "above the dead zone",
        mutate=setv("valve.zero_shift_V", 4.8),
    ),
    Case(
        "deadzone-beyond-voltage-min",
        "valve.voltage_min_V",
        "below the dead zone",
        mutate=setv("valve.deadzone_halfwidth_V", 6.0),
        extra=(("valve.voltage_max_V", "above the dead zone"),),
    ),
    Case(
        "voltage-range-inverted",
        "valve.voltage_max_V",
        "must exceed valve.voltage_min_V",
        mutate=seq(setv("valve.voltage_min_V", 5.0), setv("valve.voltage_max_V", -5.0)),
    ),
    Case(
        "deadzone-negative",
        "valve.deadzone_halfwidth_V",
        "must be >= 0",
        mutate=setv("valve.deadzone_halfwidth_V", -0.3),
    ),
    Case(
        "blend-width-zero",
        "valve.blend_width_V",
        "must be > 0",
        mutate=setv("valve.blend_width_V", 0.0),
    ),
    Case(
        "spool-negative",
        "valve.spool_time_constant_s",
        "must be >= 0",
        mutate=setv("valve.spool_time_constant_s", -0.003),
    ),
    Case(
        "valve-area-gain-zero",
        "valve.area_gain_m2_per_V",
        "must be > 0",
        mutate=setv("valve.area_gain_m2_per_V", 0.0),
    ),
    Case(
        "safe-voltage-outside-range",
        "valve.safe_voltage_V",
        "must lie within",
        mutate=setv("valve.safe_voltage_V", 6.0),
    ),
    Case(
        "operating-range-inverted",
        "controller.z_max_m",
        "must exceed controller.z_min_m",
        mutate=seq(setv("controller.z_min_m", 0.3), setv("controller.z_max_m", 0.02)),
    ),
    Case(
        "operating-range-negative",
        "controller.z_min_m",
        "must be >= 0",
        mutate=setv("controller.z_min_m", -0.01),
    ),
    Case(
        "pressure-min-below-ambient",
        "controller.pressure_min_Pa",
        ">= gas.ambient_pressure_Pa",
        mutate=setv("controller.pressure_min_Pa", 5.0e4),
    ),
    Case(
        "pressure-limits-swapped",
        "controller.pressure_max_Pa",
        "must exceed controller.pressure_min_Pa",
        mutate=seq(
            setv("controller.pressure_min_Pa", 7.5e5), setv("controller.pressure_max_Pa", 2.0e5)
        ),
    ),
    Case(
        "pressure-max-above-supply",
        "controller.pressure_max_Pa",
        "below gas.supply_pressure_Pa",
        mutate=setv("controller.pressure_max_Pa", 9.0e5),
    ),
    Case(
        "pressure-valid-below-max",
        "controller.pressure_valid_max_Pa",
        "must exceed controller.pressure_max_Pa",
        mutate=setv("controller.pressure_valid_max_Pa", 7.0e5),
    ),
    Case(
        "friction-comp-velocity-zero",
        "controller.friction_comp_velocity_m_per_s",
        "must be > 0",
        mutate=setv("controller.friction_comp_velocity_m_per_s", 0.0),
    ),
    # ---- feasibility over the operating range and the float build (issue 27)
    Case(
        "window-bottom-above-hold",
        "controller.pressure_min_Pa",
        "the pressure window must hold the load everywhere",
        mutate=setv("controller.pressure_min_Pa", 4.0e5),
    ),
    Case(
        "coulomb-above-weight",
        "load.coulomb_friction_N",
        "gravity must lower the load against the Coulomb friction",
        mutate=setv("load.coulomb_friction_N", 1000.0),
    ),
    Case(
        "viscous-damper",
        "load.viscous_friction_Ns_per_m",
        "the friction at the speed the valve's full flow lowers the load at",
        mutate=setv("load.viscous_friction_Ns_per_m", 2.0e4),
    ),
    Case(
        "valve-too-small-for-return",
        "valve.area_gain_m2_per_V",
        "must move the load at controller.range_return_speed_m_per_s",
        mutate=seq(
            setv("valve.area_gain_m2_per_V", 4.5e-9), setv("sensors.pressure_noise_Pa", 0.0)
        ),
    ),
    Case(
        "valve-saturates-on-noise",
        "valve.area_gain_m2_per_V",
        "the pressure loop must stay linear against the pressure noise",
        mutate=seq(
            setv("valve.area_gain_m2_per_V", 4.5e-8),
            setv("controller.range_return_speed_m_per_s", 0.0),
        ),
    ),
    Case(
        "mass-in-tonnes",
        "load.mass_kg",
        "must be consistent with the muscle's force range",
        mutate=seq(setv("load.mass_kg", 0.09), setv("load.coulomb_friction_N", 0.0)),
    ),
    Case(
        "sampled-loop-unstable",
        "controller.tracking_poles_per_s",
        "the sampled tracking loop must be stable",
        mutate=seq(
            setv("controller.tracking_poles_per_s", [-600.0, -700.0, -800.0]),
            setv("controller.observer_poles_per_s", [-1000.0, -1100.0]),
            setv("controller.velocity_observer_pole_per_s", -3000.0),
        ),
    ),
    Case(
        "heat-capacity-ratio-float-one",
        "gains.plaus[2]",
        "computed in single precision",
        mutate=seq(
            setv("gas.heat_capacity_ratio", 1.0 + 5.0e-8), setv("gas.polytropic_exponent", 1.0)
        ),
    ),
)


#: plausible magnitudes, float representability and the rules of issue 13, checked in-process
#: (no CLI start-up per case); each names the key and a fragment of the rule it must break
MAGNITUDE_CASES: tuple[tuple[str, str, str, Mutation], ...] = (
    ("mass-tiny", "load.mass_kg", "0.01 <= x <= 10000 kg", setv("load.mass_kg", 1e-300)),
    (
        "gravity-huge",
        "load.gravity_m_per_s2",
        "0.1 <= x <= 30",
        setv("load.gravity_m_per_s2", 100.0),
    ),
    (
        "coulomb-huge",
        "load.coulomb_friction_N",
        "0 <= x <= 100000 N",
        setv("load.coulomb_friction_N", 1e300),
    ),
    (
        "coulomb-unliftable",
        "load.coulomb_friction_N",
        "m g + f_c <=",
        setv("load.coulomb_friction_N", 4000.0),
    ),
    (
        "viscous-huge",
        "load.viscous_friction_Ns_per_m",
        "<= 100000 N s/m",
        setv("load.viscous_friction_Ns_per_m", 1e6),
    ),
    (
        "epsilon-tiny",
        "load.friction_tanh_velocity_m_per_s",
        "1e-06 <= x <= 0.1",
        setv("load.friction_tanh_velocity_m_per_s", 1e-300),
    ),
    (
        "area-gain-huge",
        "valve.area_gain_m2_per_V",
        "1e-09 <= x <= 0.0001",
        setv("valve.area_gain_m2_per_V", 1.0),
    ),
    (
        "voltage-min-mV",
        "valve.voltage_min_V",
        "0 <= |x| <= 100 V",
        setv("valve.voltage_min_V", -1000.0),
    ),
    (
        "voltage-max-mV",
        "valve.voltage_max_V",
        "0 <= |x| <= 100 V",
        setv("valve.voltage_max_V", 5000.0),
    ),
    ("blend-tiny", "valve.blend_width_V", "0.0001 <= x <= 10 V", setv("valve.blend_width_V", 1e-6)),
    (
        "spool-in-ms",
        "valve.spool_time_constant_s",
        "0.0001 <= x <= 0.1 s",
        setv("valve.spool_time_constant_s", 3.0),
    ),
    (
        "sample-period-tiny",
        "controller.sample_period_s",
        "1e-05 <= x <= 0.1 s",
        setv("controller.sample_period_s", 1e-300),
    ),
    (
        "kp-tiny",
        "controller.force_loop_gain_per_s",
        "1 <= x <= 10000",
        setv("controller.force_loop_gain_per_s", 0.5),
    ),
    (
        "tracking-pole-huge",
        "controller.tracking_poles_per_s",
        "0.01 <= |x| <= 10000",
        setv("controller.tracking_poles_per_s[0]", -1e5),
    ),
    (
        "observer-pole-slow",
        "controller.observer_poles_per_s",
        "0.01 <= |x| <= 1e+06",
        setv("controller.observer_poles_per_s[0]", -0.001),
    ),
    (
        "observer-pole-unsampled",
        "controller.observer_poles_per_s",
        "|pole| * Ts <= 10",
        setv("controller.observer_poles_per_s", [-2e6, -100.0]),
    ),
    (
        "velocity-pole-slow",
        "controller.velocity_observer_pole_per_s",
        "0.01 <= |x| <= 1e+06",
        setv("controller.velocity_observer_pole_per_s", -0.001),
    ),
    (
        "velocity-pole-unsampled",
        "controller.velocity_observer_pole_per_s",
        "|pole| * Ts <= 10",
        setv("controller.velocity_observer_pole_per_s", -2e4),
    ),
    (
        "friction-comp-huge",
        "controller.friction_comp_velocity_m_per_s",
        "1e-06 <= x <= 1 m/s",
        setv("controller.friction_comp_velocity_m_per_s", 10.0),
    ),
    ("z-max-in-mm", "controller.z_max_m", "0 <= x <= 5 m", setv("controller.z_max_m", 50.0)),
    (
        "range-narrow",
        "controller.z_max_m",
        "by at least 0.001 m",
        seq(setv("controller.z_min_m", 0.3), setv("controller.z_max_m", 0.3005)),
    ),
    (
        "pressure-valid-huge",
        "controller.pressure_valid_max_Pa",
        "0 <= x <= 1e+07 Pa",
        setv("controller.pressure_valid_max_Pa", 1e8),
    ),
    (
        "volume-in-litres",
        "muscle.volume_coeffs",
        "1e-06 .. 0.1 m^3",
        setv("muscle.volume_coeffs", [2.0, 0.0, 0.0, 0.0]),
    ),
    (
        "volume-ill-conditioned",
        "muscle.volume_coeffs",
        "well conditioned",
        setv("muscle.volume_coeffs", [0.1, -0.1 / 0.3051, 0.0, 0.0]),
    ),
    (
        "area-huge",
        "muscle.area_coeffs",
        "1e-06 .. 0.1 m^2",
        setv("muscle.area_coeffs", [1.0, -0.1, 0.0, 0.0, 0.0, 0.0]),
    ),
    (
        "area-ill-conditioned",
        "muscle.area_coeffs",
        "well conditioned",
        setv("muscle.area_coeffs", [0.05, -0.05 / 0.3051, 0.0, 0.0, 0.0, 0.0]),
    ),
    (
        "area-subnormal-coefficient",
        "muscle.area_coeffs",
        "normal single-precision",
        setv("muscle.area_coeffs[5]", 5e-324),
    ),
    (
        "volume-all-1e308",
        "muscle.volume_coeffs",
        "V(z) must be plausible",
        setv("muscle.volume_coeffs", [1e308] * 4),
    ),
    (
        "zero-shift-tiny",
        "valve.zero_shift_V",
        "normal single-precision",
        setv("valve.zero_shift_V", 1e-300),
    ),
    (
        "deadzone-tiny",
        "valve.deadzone_halfwidth_V",
        "normal single-precision",
        setv("valve.deadzone_halfwidth_V", 1e-300),
    ),
    (
        "z-min-tiny",
        "controller.z_min_m",
        "normal single-precision",
        setv("controller.z_min_m", 1e-300),
    ),
    (
        "safe-voltage-float-subnormal",
        "valve.safe_voltage_V",
        "normal single-precision",
        seq(setv("valve.zero_shift_V", 0.0), setv("valve.safe_voltage_V", 1e-40)),
    ),
    (
        "encoder-in-mm",
        "sensors.encoder_resolution_m",
        "1e-09 <= x <= 0.01 m",
        setv("sensors.encoder_resolution_m", 1.0),
    ),
    (
        "pressure-noise-huge",
        "sensors.pressure_noise_Pa",
        "0 <= x <= 100000 Pa",
        setv("sensors.pressure_noise_Pa", 1e6),
    ),
    (
        "hysteresis-length-in-mm",
        "muscle.hysteresis_length_m",
        "1e-06 <= x <= 0.1 m",
        setv("muscle.hysteresis_length_m", 0.5),
    ),
    (
        "pressure-offset-in-bar-of-Pa",
        "sensors.pressure_offset_Pa",
        "0 <= |x| <= 100000 Pa",
        setv("sensors.pressure_offset_Pa", -2.0e5),
    ),
    (
        "range-return-fast",
        "controller.range_return_speed_m_per_s",
        "0 <= x <= 1 m/s",
        setv("controller.range_return_speed_m_per_s", 10.0),
    ),
    # ---- the pressure reading's step and the supervision
    (
        "adc-step-negative",
        "sensors.pressure_resolution_Pa",
        "must be >= 0",
        setv("sensors.pressure_resolution_Pa", -1.0),
    ),
    (
        "adc-step-in-bar",
        "sensors.pressure_resolution_Pa",
        "0 <= x <= 100000 Pa",
        setv("sensors.pressure_resolution_Pa", 2.0e5),
    ),
    (
        "reaction-two",
        "supervision.reaction",
        "must lie in [0, 1]",
        setv("supervision.reaction", 2.0),
    ),
    ("reaction-half", "supervision.reaction", "must be 0 or 1", setv("supervision.reaction", 0.5)),
    ("latch-half", "supervision.latch", "must be 0 or 1", setv("supervision.latch", 0.5)),
    (
        "stop-crash",
        "supervision.stop_deceleration_m_per_s2",
        "must lie in [0.01, 20] m/s^2",
        setv("supervision.stop_deceleration_m_per_s2", 50.0),
    ),
    (
        "pressure-bridge-long",
        "supervision.pressure_bridge_s",
        "at least one sample period and at most 1 s",
        setv("supervision.pressure_bridge_s", 2.0),
    ),
    (
        "encoder-bridge-short",
        "supervision.encoder_bridge_s",
        "at least one sample period and at most 1 s",
        setv("supervision.encoder_bridge_s", 1.0e-4),
    ),
    (
        "flow-uncertainty-total",
        "supervision.flow_uncertainty",
        "must lie in [0, 0.9]",
        setv("supervision.flow_uncertainty", 1.5),
    ),
    (
        "drift-huge",
        "supervision.pressure_drift_Pa_per_s",
        "must lie in [0, 1e+06] Pa/s",
        setv("supervision.pressure_drift_Pa_per_s", 5.0e6),
    ),
    (
        "lag-in-ms",
        "supervision.pressure_lag_s",
        "must lie in [0, 0.1] s",
        setv("supervision.pressure_lag_s", 8.0),
    ),
    (
        "false-alarms-every-minute",
        "supervision.false_alarm_interval_s",
        "must lie in [3600, 1e+13] s",
        setv("supervision.false_alarm_interval_s", 60.0),
    ),
    (
        "jerk-gate-tiny",
        "supervision.jerk_uncertainty_m_per_s3",
        "must lie in [1, 1e+05] m/s^3",
        setv("supervision.jerk_uncertainty_m_per_s3", 0.1),
    ),
    (
        "hold-band-zero",
        "supervision.hold_band",
        "must lie in [0.01, 1]",
        setv("supervision.hold_band", 0.0),
    ),
)


@dataclass(frozen=True)
class WarnCase:
    """A usable but questionable file: exit 0, the gains, and the warning on stderr."""

    id: str
    key: str
    rule: str
    mutate: Mutation


def _old_table_section(d: dict[str, Any]) -> None:
    d["table"] = {"pressure_points": 17, "flow_points": 33}


WARN_CASES: tuple[WarnCase, ...] = (
    WarnCase(
        "obsolete-table-section",
        "table",
        "obsolete since API 8.0 and ignored",
        _old_table_section,
    ),
    WarnCase(
        "observer-slower-than-tracking",
        "controller.observer_poles_per_s",
        "should be faster (more negative) than every tracking pole",
        setv("controller.observer_poles_per_s", [-10.0, -12.0]),
    ),
    WarnCase(
        "safe-voltage-outside-deadzone",
        "valve.safe_voltage_V",
        "should lie inside the dead zone",
        setv("valve.safe_voltage_V", 1.0),
    ),
    WarnCase(
        "pressure-valid-below-supply",
        "controller.pressure_valid_max_Pa",
        "should be >= gas.supply_pressure_Pa",
        setv("controller.pressure_valid_max_Pa", 7.95e5),
    ),
    WarnCase(
        "velocity-estimator-slower-than-observer",
        "controller.velocity_observer_pole_per_s",
        "should be faster",
        setv("controller.velocity_observer_pole_per_s", -50.0),
    ),
    WarnCase(
        "velocity-estimator-too-fast",
        "controller.velocity_observer_pole_per_s",
        "amplify encoder quantisation",
        setv("controller.velocity_observer_pole_per_s", -2000.0),
    ),
    WarnCase(
        "quantisation-amplified",
        "controller.observer_poles_per_s",
        "one encoder count should move the force command",
        setv("sensors.encoder_resolution_m", 2.0e-4),
    ),
    WarnCase(
        "return-fast",
        "controller.range_return_speed_m_per_s",
        "should be a slow return",
        setv("controller.range_return_speed_m_per_s", 0.5),
    ),
    WarnCase(
        "encoder-coarse",
        "sensors.encoder_resolution_m",
        "should be below 1/100 of the operating range",
        setv("sensors.encoder_resolution_m", 0.01),
    ),
    WarnCase(
        "pressure-noisy",
        "sensors.pressure_noise_Pa",
        "should be below 1/20 of the pressure range",
        seq(  # a noise above 1/20 of the window (6.5 bar) still below the weight as force: a
            # short stroke (A(z) varies less), a heavy load, and a valve 10x the reference's
            setv("controller.z_max_m", 0.2),
            setv("load.mass_kg", 200.0),
            setv("sensors.pressure_noise_Pa", 3.5e4),
            setv("valve.area_gain_m2_per_V", 4.5e-5),
        ),
    ),
    WarnCase(
        "pmax-gives-up-the-top",
        "controller.pressure_max_Pa",
        "not holding the load up to controller.z_max_m gives up stroke",
        setv("controller.pressure_max_Pa", 7.25e5),  # 6.2 bar: 90 kg held below z_max only
    ),
    WarnCase(
        "window-top-below-hold",
        "controller.pressure_max_Pa",
        "the pressure window should hold the load everywhere",
        setv("load.mass_kg", 120.0),
    ),
    WarnCase(
        "valve-linear-range-small",
        "valve.area_gain_m2_per_V",
        "should keep the pressure loop linear beyond 6 noise standard deviations",
        setv("valve.area_gain_m2_per_V", 9.0e-7),
    ),
    WarnCase(
        "tracking-poles-100-s",
        "controller.tracking_poles_per_s",
        "should give an expected closed-loop error below 1 mm",
        setv("controller.tracking_poles_per_s", [-0.01, -0.0101, -0.0102]),
    ),
    WarnCase(
        "pressure-offset-large",
        "sensors.pressure_offset_Pa",
        "should be below 1/10 of the pressure range",
        setv("sensors.pressure_offset_Pa", 7.0e4),
    ),
    WarnCase(
        "pressure-bridge-slow",
        "supervision.pressure_bridge_s",
        "should be at most 0.04 s",
        setv("supervision.pressure_bridge_s", 0.1),
    ),
    WarnCase(
        "stop-beyond-gravity",
        "supervision.stop_deceleration_m_per_s2",
        "should be below the deceleration",
        setv("supervision.stop_deceleration_m_per_s2", 15.0),
    ),
    WarnCase(
        "sample-period-coarse",
        "controller.sample_period_s",
        "should resolve the fastest continuous design rate",
        setv("controller.sample_period_s", 5.0e-3),
    ),
    WarnCase(
        "gravity-not-earth",
        "load.gravity_m_per_s2",
        "Earth's surface gravity",
        setv("load.gravity_m_per_s2", 1.62),
    ),
    WarnCase(
        "volume-not-increasing",
        "muscle.volume_coeffs",
        "should increase with z",
        setv("muscle.volume_coeffs", [2.6e-3, 0.0, 0.0, -1.0e-3]),
    ),
)

#: one file that breaks several rules at once, structural and physical
MULTI: tuple[tuple[str, str], ...] = (
    ("controller.z_maximum_m", "unknown key"),
    ("gas.T_K", "must be a number, got a string"),
    ("load.mass_kg", "must be > 0"),
    ("controller.tracking_poles_per_s", "every pole must have a negative real part"),
    ("controller.friction_comp_velocity_m_per_s", "must be > 0"),
    ("valve.safe_voltage_V", "must lie within"),
)
MULTI_MUTATION = seq(
    setv("controller.z_maximum_m", 0.3),
    setv("gas.T_K", "293 K"),
    setv("load.mass_kg", -1.0),
    setv("controller.tracking_poles_per_s[0]", 20.0),
    setv("controller.friction_comp_velocity_m_per_s", 0.0),
    setv("valve.safe_voltage_V", -9.0),
)


def violations_of(data: dict[str, Any]) -> tuple[list[str], list[str]]:
    """Error and warning messages of a parsed parameter mapping."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            params_from_dict(data)
            errors: list[str] = []
        except ParameterError as exc:
            errors = [str(v) for v in exc.violations]
    return errors, [str(w.message) for w in rec if issubclass(w.category, ParameterWarning)]
