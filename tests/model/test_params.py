"""Parameter-file validation through the ``pamgen`` command line.

Every bad file is the reference rig (``params/reference_rig.toml``) with one mutation, parsed
with :mod:`tomllib`, changed, and written back with the tiny TOML writer below (or raw text /
bytes for files that must not parse).  Each one is run through ``pamgen gains --params FILE``
(in-process, :func:`tests.support.cli_support.run_pamgen`: the same ``pamgen.cli.main.main`` as the
console script, without an interpreter start-up per case); the test asserts exit code 2 and that
stderr names the offending key and the rule.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import tomllib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from pamgen.model import param_checks
from pamgen.model.param_io import ParameterError, ParameterWarning, load_params, params_from_dict
from pamgen.model.parameters import SECTIONS
from tests.support.cli_support import CliResult, run_pamgen

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "params" / "reference_rig.toml"
DOC = REPO / "docs" / "parameter-file.md"
EXIT_INVALID = 2


# ------------------------------------------------------------------------ tiny TOML writer
def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def toml_dumps(data: dict[str, Any]) -> str:
    """Top-level scalars first (TOML requires it), then one [table] per dict."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for sec, body in data.items():
        if isinstance(body, dict):
            lines += ["", f"[{sec}]", *(f"{k} = {toml_value(v)}" for k, v in body.items())]
    return "\n".join(lines) + "\n"


def reference_data() -> dict[str, Any]:
    return tomllib.loads(REFERENCE.read_text(encoding="utf-8"))


def test_toml_writer_round_trips_the_reference():
    data = reference_data()
    assert tomllib.loads(toml_dumps(data)) == data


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
        "table.pressure_points",
        "must be an integer, got a float",
        mutate=setv("table.pressure_points", 17.5),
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
    Case(
        "table-flow-points-even",
        "table.flow_points",
        "must be odd",
        mutate=setv("table.flow_points", 32),
    ),
    Case(
        "table-too-small",
        "table.pressure_points",
        "must lie in [4, 257]",
        mutate=setv("table.pressure_points", 2),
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
    # ---- the pressure reading's step and the supervision (issue 25)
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


@pytest.mark.parametrize(
    "cid,key,rule,mutate", MAGNITUDE_CASES, ids=[c[0] for c in MAGNITUDE_CASES]
)
def test_magnitude_and_precision_rules(cid, key, rule, mutate):
    data = copy.deepcopy(reference_data())
    mutate(data)
    errors, _ = violations_of(data)
    assert any(e.startswith(f"{key}: ") and rule in e for e in errors), errors
    assert len(errors) == len(set(errors))


def test_precision_rule_is_secondary():
    """A value out of its plausible range is reported once (range), not also as float-unsafe."""
    data = copy.deepcopy(reference_data())
    setv("load.mass_kg", 5e-324)(data)
    errors, _ = violations_of(data)
    assert [e for e in errors if e.startswith("load.mass_kg: ")] == [
        e for e in errors if e.startswith("load.mass_kg: must be plausible")
    ]
    assert len([e for e in errors if e.startswith("load.mass_kg: ")]) == 1


def test_precision_rule_fires_for_every_real_field():
    """Checked rule by rule (the secondary rule is hidden by any other error on the key)."""
    from pamgen.model.param_checks import _View
    from pamgen.model.param_io import load_params as _load
    from pamgen.model.parameters import flatten

    ref = _load(REFERENCE)
    prec = [r for r in param_checks.RULES if r.secondary]
    assert {r.key for r in prec} == {
        f"{s}.{f}"
        for s, c in SECTIONS.items()
        for f, fd in c.__dataclass_fields__.items()
        if not fd.metadata["integer"]
    }
    assert flatten(ref)
    for r in prec:
        sec, name = r.key.split(".")
        vals = {s: dict(vars(getattr(ref, s))) for s in SECTIONS}
        old = vals[sec][name]
        vals[sec][name] = tuple([1e-300] * len(old)) if isinstance(old, tuple) else 1e-300
        assert r.check(_View(vals)) is not None, r.key
        vals[sec][name] = tuple([3.5e38] * len(old)) if isinstance(old, tuple) else 3.5e38
        assert r.check(_View(vals)) is not None, r.key
        vals[sec][name] = old
        assert r.check(_View(vals)) is None, r.key


@dataclass(frozen=True)
class WarnCase:
    """A usable but questionable file: exit 0, the gains, and the warning on stderr."""

    id: str
    key: str
    rule: str
    mutate: Mutation


WARN_CASES: tuple[WarnCase, ...] = (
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
        "heavy-load-not-holdable-at-z-max",
        "controller.z_max_m",
        "the load should be holdable up to z_max_m",
        setv("load.mass_kg", 120.0),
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
        setv("sensors.pressure_noise_Pa", 5.0e4),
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
    ("table.flow_points", "must be odd"),
    ("valve.safe_voltage_V", "must lie within"),
)
MULTI_MUTATION = seq(
    setv("controller.z_maximum_m", 0.3),
    setv("gas.T_K", "293 K"),
    setv("load.mass_kg", -1.0),
    setv("controller.tracking_poles_per_s[0]", 20.0),
    setv("table.flow_points", 16),
    setv("valve.safe_voltage_V", -9.0),
)


def write_case(case: Case, tmp: Path) -> Path:
    if case.path == "missing":
        return tmp / "no-such-file.toml"
    if case.path == "directory":
        (tmp / "a-directory.toml").mkdir()
        return tmp / "a-directory.toml"
    f = tmp / "rig.toml"
    if case.mutate is not None:
        data = copy.deepcopy(reference_data())
        case.mutate(data)
        f.write_text(toml_dumps(data), encoding="utf-8")
    elif isinstance(case.text, bytes):
        f.write_bytes(case.text)
    else:
        f.write_text(case.text or "", encoding="utf-8")
    return f


def write_mutation(mutate: Mutation, tmp: Path) -> Path:
    data = copy.deepcopy(reference_data())
    mutate(data)
    f = tmp / "rig.toml"
    f.write_text(toml_dumps(data), encoding="utf-8")
    return f


def run_cli(*args: str) -> CliResult:
    return run_pamgen(*args, cwd=REPO)


# ------------------------------------------------------------------------------- CLI runner
@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Callable[[], CliResult]]:
    """``cli_runs[id]()`` runs ``pamgen gains --params FILE`` on the file of case ``id``."""
    jobs: dict[str, Path] = {}
    for case in CASES:
        jobs[f"bad/{case.id}"] = write_case(case, tmp_path_factory.mktemp(case.id))
    for wc in WARN_CASES:
        jobs[f"warn/{wc.id}"] = write_mutation(wc.mutate, tmp_path_factory.mktemp(wc.id))
    jobs["multi"] = write_mutation(MULTI_MUTATION, tmp_path_factory.mktemp("multi"))
    jobs["reference"] = REFERENCE
    return {
        name: functools.partial(run_cli, "gains", "--params", str(path))
        for name, path in jobs.items()
    }


def assert_names(stderr: str, key: str, rule: str) -> None:
    """stderr has one message line ``- key: ...rule...``."""
    lines = [ln.strip() for ln in stderr.splitlines()]
    hits = [ln for ln in lines if ln.startswith(f"- {key}: ") and rule in ln]
    assert hits, f"no message naming {key!r} with rule {rule!r} in:\n{stderr}"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_file_exits_2_naming_key_and_rule(case: Case, cli_runs):
    res = cli_runs[f"bad/{case.id}"]()
    assert res.returncode == EXIT_INVALID, res.stderr
    assert res.stdout == ""
    # warnings about other keys may come first; then the error header and one line per problem
    lines = [ln for ln in res.stderr.splitlines() if not ln.startswith("warning: ")]
    assert lines[0].startswith("error: invalid parameter file "), res.stderr
    assert all(ln.startswith("  - ") for ln in lines[1:]), res.stderr
    for key, rule in ((case.key, case.rule), *case.extra):
        assert_names(res.stderr, key, rule)


def test_at_least_18_kinds_of_bad_file():
    assert len({c.id for c in CASES}) == len(CASES) >= 18


def test_reference_file_loads_without_warnings(cli_runs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_params(REFERENCE)
    res = cli_runs["reference"]()
    assert res.returncode == 0
    assert res.stderr == ""


@pytest.mark.parametrize("case", WARN_CASES, ids=[c.id for c in WARN_CASES])
def test_warning_only_file_exits_0_and_prints_warning(case: WarnCase, cli_runs):
    res = cli_runs[f"warn/{case.id}"]()
    assert res.returncode == 0, res.stderr
    warn_lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert any(ln.startswith(f"warning: {case.key}: ") and case.rule in ln for ln in warn_lines), (
        res.stderr
    )
    assert "error" not in res.stderr
    assert res.stdout.startswith("K ")  # the gains are printed as usual


def test_several_violations_are_all_reported(cli_runs):
    res = cli_runs["multi"]()
    assert res.returncode == EXIT_INVALID
    assert f"({len(MULTI)} problems)" in res.stderr, res.stderr
    for key, rule in MULTI:
        assert_names(res.stderr, key, rule)


# ---------------------------------------------------------------- in-process rule coverage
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


def test_every_physical_rule_is_exercised():
    """Each rule of model.param_checks fires for at least one of the cases above."""
    fired: set[str] = set()
    mutations = [c.mutate for c in CASES if c.mutate] + [w.mutate for w in WARN_CASES]
    for mutate in mutations + [m[3] for m in MAGNITUDE_CASES]:
        data = copy.deepcopy(reference_data())
        mutate(data)
        errors, warns = violations_of(data)
        fired.update(errors + warns)
    missing = [
        f"{r.key}: {r.text}"
        for r in param_checks.RULES
        if not r.secondary  # test_precision_rule_fires_for_every_real_field
        and not any(m.startswith(f"{r.key}: {r.text} (") for m in fired)
    ]
    assert not missing, "rules never exercised:\n" + "\n".join(missing)


def test_each_bad_case_is_reported_once_per_rule():
    """No rule is reported twice for one file (one message per violation)."""
    for case in CASES:
        if case.mutate is None:
            continue
        data = copy.deepcopy(reference_data())
        case.mutate(data)
        errors, _ = violations_of(data)
        assert errors, case.id
        assert len(errors) == len(set(errors)), (case.id, errors)


def test_structural_error_does_not_hide_physical_ones():
    data = copy.deepcopy(reference_data())
    setv("gas.T_K", "warm")(data)
    setv("load.mass_kg", -5.0)(data)
    errors, _ = violations_of(data)
    assert any(e.startswith("gas.T_K: must be a number") for e in errors)
    assert any(e.startswith("load.mass_kg: must be > 0") for e in errors)


def test_rules_depending_on_a_broken_value_are_skipped():
    """A missing z_max_m skips the polynomial rules rather than crashing or guessing."""
    data = copy.deepcopy(reference_data())
    delete("controller", "z_max_m")(data)
    errors, warns = violations_of(data)
    assert errors == ["controller.z_max_m: missing key (upper end of the operating range, m)"]
    assert warns == []


def test_integer_valued_floats_and_int_for_float_are_accepted():
    data = copy.deepcopy(reference_data())
    data["load"]["mass_kg"] = 90  # TOML integer for a real parameter
    params = params_from_dict(data)
    assert params.load.mass_kg == 90.0 and isinstance(params.load.mass_kg, float)


# ------------------------------------------------------------------------ documentation sync
def test_parameter_doc_lists_every_field_with_its_unit():
    doc = DOC.read_text(encoding="utf-8")
    for sec, cls in SECTIONS.items():
        assert f"[{sec}]" in doc
        for f in cls.__dataclass_fields__.values():
            row = next((ln for ln in doc.splitlines() if ln.startswith(f"| `{f.name}` |")), None)
            assert row is not None, f"{sec}.{f.name} missing from {DOC.name}"
            assert f"| {f.metadata['unit']} |" in row, f"unit of {sec}.{f.name}"


def test_parameter_doc_generated_block_is_current():
    doc = DOC.read_text(encoding="utf-8")
    m = re.search(r"<!-- BEGIN GENERATED[^\n]*-->\n(.*?)<!-- END GENERATED -->", doc, re.S)
    assert m, "generated block markers missing"
    assert m.group(1).strip() == param_checks.schema_markdown().strip(), (
        "docs/parameter-file.md is stale: regenerate with `python -m pamgen.model.param_checks`"
    )


def test_reference_doc_mentions_every_key():
    doc = (REPO / "docs" / "reference-parameters.md").read_text(encoding="utf-8")
    for sec, cls in SECTIONS.items():
        for name in cls.__dataclass_fields__:
            assert f"`{name}`" in doc, f"{sec}.{name} has no rationale in reference-parameters.md"


def test_a_rule_that_cannot_evaluate_is_an_error_not_a_traceback(monkeypatch):
    from pamgen.model.param_rules.base import ERROR, Rule

    def boom(p):
        raise ZeroDivisionError("1 / 0")

    rules = [*param_checks.RULES, Rule("load.mass_kg", "a fragile rule", ERROR, boom)]
    monkeypatch.setattr(param_checks, "RULES", rules)
    errors, _ = violations_of(copy.deepcopy(reference_data()))
    assert errors == [
        "load.mass_kg: a fragile rule: could not be evaluated (ZeroDivisionError: 1 / 0)"
    ]
    data = copy.deepcopy(reference_data())
    setv("gas.T_K", 20.0)(data)  # another error refuses the file: the crash is not repeated
    errors, _ = violations_of(data)
    assert [e.split(":")[0] for e in errors] == ["gas.T_K"]
