"""The keys of the experiment file: each one's rule, unit, meaning and derived default.

:data:`KEYS` declares every key once (docs/experiments.md prints :func:`keys_markdown`); a
default is a function of the parameter file and of the keys resolved before it, so the order of
:data:`KEYS` is the order of resolution.  :mod:`pamgen.model.experiment_file` reads and
validates the file against it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pamgen.model import experiments as ex
from pamgen.model.experiment_log import EXPERIMENTS
from pamgen.model.experiment_rules import fitting_speed
from pamgen.model.parameters import RigParams

__all__ = ["EXPERIMENTS", "KEYS", "TABLES", "Key", "keys_markdown"]

Default = Callable[[RigParams, dict[str, dict[str, Any]]], Any]


@dataclass(frozen=True)
class Key:
    """One key of the experiment file.

    Attributes
    ----------
    table, key : str
        ``[table]`` and the key in it.
    rule : str
        A :func:`~pamgen.core.toml_values.check_value` rule; ``"list <rule>"`` is a non-empty
        array whose every element obeys ``<rule>``.
    unit, doc : str
        Unit and meaning.
    derived : str
        How the default follows from the parameter file (the docs' table).
    default : callable
        ``default(params, resolved)`` (``resolved`` holds the keys of earlier tables).
    """

    table: str
    key: str
    rule: str
    unit: str
    doc: str
    derived: str
    default: Default

    @property
    def name(self) -> str:
        """``table.key``, as in messages."""
        return f"{self.table}.{self.key}"


def _beyond(p: RigParams, direction: int, openings: tuple[float, ...]) -> list[float]:
    """Voltages ``openings`` beyond the file's dead-zone edge in ``direction``, within limits."""
    v = p.valve
    edge = v.zero_shift_V + direction * v.deadzone_halfwidth_V
    limit = v.voltage_max_V if direction > 0 else v.voltage_min_V
    out = [round(edge + direction * d, 3) for d in openings if direction * (limit - edge) > d]
    if not out or abs(limit - out[-1]) > 0.2:
        out.append(limit)
    return out


def _loads(p: RigParams, lo: float, hi: float, n: int) -> list[float]:
    return [round(float(x), 1) for x in np.linspace(lo * p.load.mass_kg, hi * p.load.mass_kg, n)]


def _volume_voltage(p: RigParams, r: dict[str, dict[str, Any]]) -> float:
    """The fill voltage whose clamped fill (mid-range, to the volume pressure) is nearest 1.5 s."""
    c = p.controller
    z = 0.5 * (c.z_min_m + c.z_max_m)
    p_to = p.gas.ambient_pressure_Pa + 1.5e5
    times = [ex.clamped_fill_time(p, u, z, p_to) for u in r["valve"]["fill_voltages_V"]]
    return float(r["valve"]["fill_voltages_V"][int(np.argmin([abs(t - 1.5) for t in times]))])


def _friction_top(p: RigParams, r: dict[str, dict[str, Any]]) -> float:
    c = p.controller
    m = max(r["friction"]["loads_kg"])
    p_lim = p.gas.ambient_pressure_Pa + 0.75 * (c.pressure_max_Pa - p.gas.ambient_pressure_Pa)
    top = ex.holdable_top(p, m, p_lim, c.z_min_m, c.z_max_m - 0.02)
    return math.floor(top * 1000.0) / 1000.0  # whole mm, on the holdable side


def _friction_speeds(p: RigParams, r: dict[str, dict[str, Any]]) -> list[float]:
    f = r["friction"]
    out: list[float] = []
    for v in (0.02, 0.05, 0.10, 0.15):
        fit = fitting_speed(
            p,
            f["loads_kg"],
            v,
            f["accel_m_per_s2"],
            f["jerk_m_per_s3"],
            f["z_low_m"],
            f["z_high_m"],
        )
        if fit > 0.0 and fit not in out:
            out.append(fit)
    return out or [0.02]


def _ramp_timeout(p: RigParams, r: dict[str, dict[str, Any]]) -> float:
    a = r["area"]
    t = max(
        ex.ramp_time(p, m, a["opening_V"], a["z_top_m"], a["pressure_top_Pa"])
        for m in a["loads_kg"]
    )
    return float(round(min(max(3.0 * t + 20.0, 60.0), 600.0)))


def _threshold(p: RigParams, r: dict[str, dict[str, Any]]) -> float:
    sigma = ex.rate_noise(p, r["creep"]["filter_bandwidth_rad_per_s"])
    return float(round(max(8.0 * sigma, 500.0), -1))


def _k(table: str, key: str, rule: str, unit: str, doc: str, derived: str, default: Any) -> Key:
    fn = default if callable(default) else (lambda p, r, v=default: v)
    return Key(table, key, rule, unit, doc, derived, fn)


_P0 = "gas.ambient_pressure_Pa"
#: every key, in resolution order (a default may use the keys above it)
KEYS: tuple[Key, ...] = (
    _k(
        "log",
        "link_baud",
        "int>0",
        "baud",
        "serial link the log must fit (8N1: 10 bits per byte)",
        "115200",
        115200,
    ),
    _k(
        "creep",
        "filter_bandwidth_rad_per_s",
        ">0",
        "rad/s",
        "bandwidth of the pressure-rate estimate (second-order state-variable filter)",
        "20",
        20.0,
    ),
    _k(
        "creep",
        "threshold_Pa_per_s",
        ">0",
        "Pa/s",
        "change of the pressure rate that means the valve flows",
        "8 x the estimate's noise from sensors.pressure_noise_Pa, >= 500",
        _threshold,
    ),
    _k("creep", "rate_V_per_s", ">0", "V/s", "speed of the creep out of the dead zone", "0.1", 0.1),
    _k(
        "creep",
        "baseline_s",
        ">0",
        "s",
        "time at the shifted zero before a creep (the rate without flow: leakage)",
        "0.5",
        0.5,
    ),
    _k(
        "creep",
        "doubt",
        ">=0",
        "1",
        "how far the file's dead-zone half-width may be off; the "
        "creep gives up beyond h (1 + doubt) + opening",
        "0.5",
        0.5,
    ),
    _k(
        "limits",
        "pressure_abort_Pa",
        ">0",
        "Pa",
        "a reading above aborts (absolute)",
        "min(supply + 50 kPa, controller.pressure_valid_max_Pa)",
        lambda p, r: min(p.gas.supply_pressure_Pa + 5e4, p.controller.pressure_valid_max_Pa),
    ),
    _k("limits", "z_abort_low_m", "any", "m", "a position below aborts", "-0.005", -0.005),
    _k(
        "limits",
        "z_abort_high_m",
        "any",
        "m",
        "a position above aborts",
        "controller.z_max_m + 0.045",
        lambda p, r: round(p.controller.z_max_m + 0.045, 4),
    ),
    _k(
        "limits",
        "tracking_abort_m",
        ">0",
        "m",
        "a tracking error above aborts a move",
        "0.02",
        0.02,
    ),
    _k(
        "limits",
        "start_hold_band",
        ">0",
        "1",
        "the controller's start check at a friction hand-over: the measured force (p - p0) A(z) "
        "within this share of the load's weight (supervision.hold_band, widened for a first "
        "guess: a 30 % wrong area, the trolley still rising out of the lift)",
        "max(0.5, supervision.hold_band)",
        lambda p, r: max(0.5, p.supervision.hold_band),
    ),
    _k(
        "limits",
        "flow_uncertainty",
        ">0",
        "1",
        "the controller's supervision.flow_uncertainty during the friction moves (widened for a "
        "first guess: its valve and volume may be 30 % off)",
        "max(0.6, supervision.flow_uncertainty)",
        lambda p, r: max(0.6, p.supervision.flow_uncertainty),
    ),
    _k(
        "limits",
        "pressure_drift_Pa_per_s",
        ">0",
        "Pa/s",
        "the controller's supervision.pressure_drift_Pa_per_s during the friction moves (widened "
        "for a first guess: its dead zone may be 30 % off)",
        "max(6e4, supervision.pressure_drift_Pa_per_s)",
        lambda p, r: max(6e4, p.supervision.pressure_drift_Pa_per_s),
    ),
    _k(
        "limits",
        "jerk_uncertainty_m_per_s3",
        ">0",
        "m/s^3",
        "the controller's supervision.jerk_uncertainty_m_per_s3 during the friction moves (the "
        "encoder's gate, widened for a first guess: a 30 % wrong area or mass is a force the "
        "prediction misses)",
        "20 x supervision.jerk_uncertainty_m_per_s3",
        lambda p, r: 20.0 * p.supervision.jerk_uncertainty_m_per_s3,
    ),
    _k(
        "limits",
        "vent_margin_Pa",
        ">0",
        "Pa",
        "a vent is done below ambient + this, once the pressure has stopped falling",
        "30e3",
        30e3,
    ),
    _k(
        "limits",
        "operator_timeout_s",
        ">=0",
        "s",
        "an operator step not acknowledged within this aborts (0: wait)",
        "0",
        0.0,
    ),
    _k("valve", "enabled", "bool", "", "run the closed-vessel valve experiment", "true", True),
    _k(
        "valve", "vessel_volume_m3", ">0", "m^3", "inner volume of the rigid vessel", "10e-3", 10e-3
    ),
    _k(
        "valve",
        "fill_openings_V",
        "list >0",
        "V",
        "filling runs beyond the file's dead-zone "
        "edge u0 + h (used when fill_voltages_V is not given)",
        "0.3, 0.5, 0.8, 1.5, 3.0",
        [0.3, 0.5, 0.8, 1.5, 3.0],
    ),
    _k(
        "valve",
        "vent_openings_V",
        "list >0",
        "V",
        "emptying runs beyond u0 - h (used when vent_voltages_V is not given)",
        "0.3, 0.5, 0.8, 1.5, 3.0",
        [0.3, 0.5, 0.8, 1.5, 3.0],
    ),
    _k(
        "valve",
        "fill_voltages_V",
        "list any",
        "V",
        "filling runs (from ambient)",
        "u0 + h + each of fill_openings_V below voltage_max_V, and voltage_max_V",
        lambda p, r: _beyond(p, 1, tuple(r["valve"]["fill_openings_V"])),
    ),
    _k(
        "valve",
        "vent_voltages_V",
        "list any",
        "V",
        "emptying runs (from near supply)",
        "u0 - h - each of vent_openings_V above voltage_min_V, and voltage_min_V",
        lambda p, r: _beyond(p, -1, tuple(r["valve"]["vent_openings_V"])),
    ),
    _k(
        "valve",
        "inside_voltages_V",
        "list any",
        "V",
        "runs inside the dead zone (from ambient): they check it",
        "u0",
        lambda p, r: [p.valve.zero_shift_V],
    ),
    _k(
        "valve",
        "run_time_s",
        ">0",
        "s",
        "longest run (a run ends earlier within 2 % of supply or 3 % of ambient)",
        "12",
        12.0,
    ),
    _k("valve", "min_run_time_s", ">0", "s", "shortest run", "2", 2.0),
    _k("valve", "settle_s", ">=0", "s", "wait after venting or charging the vessel", "1", 1.0),
    _k("valve", "log_rate_Hz", ">0", "Hz", "logging rate", "200", 200.0),
    _k("volume", "enabled", "bool", "", "run the clamped-volume experiment", "true", True),
    _k(
        "volume",
        "positions_m",
        "list any",
        "m",
        "clamp positions",
        "6 from z_min - 0.01 to z_max + 0.01",
        lambda p, r: [
            round(float(z), 4)
            for z in np.linspace(p.controller.z_min_m - 0.01, p.controller.z_max_m + 0.01, 6)
        ],
    ),
    _k("volume", "fills_per_position", "int>0", "1", "fills at each clamp position", "2", 2),
    _k(
        "volume",
        "voltage_V",
        "any",
        "V",
        "fill voltage: one of valve.fill_voltages_V (the vessel run at it is the reference)",
        "the fill voltage whose clamped fill takes nearest 1.5 s",
        _volume_voltage,
    ),
    _k(
        "volume",
        "pressure_max_Pa",
        ">0",
        "Pa",
        "a fill ends here (absolute; the clamp holds (p - p0) A(z))",
        f"{_P0} + 1.5 bar",
        lambda p, r: p.gas.ambient_pressure_Pa + 1.5e5,
    ),
    _k("volume", "run_time_s", ">0", "s", "longest fill", "6", 6.0),
    _k("volume", "log_rate_Hz", ">0", "Hz", "logging rate", "500", 500.0),
    _k("area", "enabled", "bool", "", "run the slow pressure ramps", "true", True),
    _k(
        "area",
        "loads_kg",
        "list >0",
        "kg",
        "loads m_s (total moving mass)",
        "7 from load.mass_kg / 3 to 4/3 load.mass_kg",
        lambda p, r: _loads(p, 1 / 3, 4 / 3, 7),
    ),
    _k(
        "area",
        "opening_V",
        ">0",
        "V",
        "the ramp's voltage beyond the edge the creep found",
        "0.1",
        0.1,
    ),
    _k(
        "area",
        "z_top_m",
        ">0",
        "m",
        "an up ramp ends above",
        "z_max + 0.015",
        lambda p, r: round(p.controller.z_max_m + 0.015, 4),
    ),
    _k(
        "area",
        "z_bottom_m",
        ">0",
        "m",
        "a down ramp ends below",
        "z_min - 0.015",
        lambda p, r: round(max(p.controller.z_min_m - 0.015, 0.002), 4),
    ),
    _k(
        "area",
        "pressure_top_Pa",
        ">0",
        "Pa",
        "an up ramp ends above (absolute)",
        "controller.pressure_max_Pa",
        lambda p, r: p.controller.pressure_max_Pa,
    ),
    _k(
        "area",
        "run_time_s",
        ">0",
        "s",
        "time-out of one ramp",
        "3 x the file's ramp time + 20 s, in [60, 600]",
        _ramp_timeout,
    ),
    _k("area", "log_rate_Hz", ">0", "Hz", "logging rate", "100", 100.0),
    _k("friction", "enabled", "bool", "", "run the constant-velocity moves", "true", True),
    _k(
        "friction",
        "loads_kg",
        "list >0",
        "kg",
        "loads",
        "2/3 and 4/3 load.mass_kg",
        lambda p, r: _loads(p, 2 / 3, 4 / 3, 2),
    ),
    _k(
        "friction",
        "z_low_m",
        "any",
        "m",
        "lower end of the moves",
        "z_min + 0.02",
        lambda p, r: round(p.controller.z_min_m + 0.02, 4),
    ),
    _k(
        "friction",
        "z_high_m",
        "any",
        "m",
        "upper end of the moves",
        "the highest z <= z_max - "
        "0.02 where the heaviest load is held below p0 + 0.75 (pressure_max - p0)",
        _friction_top,
    ),
    _k("friction", "accel_m_per_s2", ">0", "m/s^2", "planner acceleration limit", "0.5", 0.5),
    _k("friction", "jerk_m_per_s3", ">0", "m/s^3", "planner jerk limit", "5", 5.0),
    _k(
        "friction",
        "speeds_m_per_s",
        "list >0",
        "m/s",
        "cruise speeds, each up and down",
        "0.02, 0.05, 0.10, 0.15, each capped to the largest whose moves fit the file's envelope "
        "at every load",
        _friction_speeds,
    ),
    _k("friction", "pre_s", ">=0", "s", "logged before a move", "0.3", 0.3),
    _k("friction", "post_s", ">=0", "s", "logged after a move", "0.4", 0.4),
    _k(
        "friction", "settle_s", ">=0", "s", "hold after the hand-over to the controller", "1.5", 1.5
    ),
    _k("friction", "log_rate_Hz", ">0", "Hz", "logging rate", "200", 200.0),
)
TABLES = tuple(dict.fromkeys(k.table for k in KEYS))


def keys_markdown() -> str:
    """The schema as a Markdown table (docs/experiments.md shows it; a test keeps it equal)."""
    rows = [
        "| key | rule | unit | meaning | default (derived from the parameter file) |",
        "|---|---|---|---|---|",
    ]
    for k in KEYS:
        rule = k.rule.replace("list ", "array, each ")
        rows.append(f"| `{k.name}` | {rule} | {k.unit} | {k.doc} | {k.derived} |")
    return "\n".join(rows)
