"""Rules of a schedule as a whole: what the experiments and ``pamgen identify`` need.

Each rule names the key it blames (docs/experiments.md lists them).  A rule whose inputs are
already broken (``broken``: keys with a value error) is skipped, so one pass reports what can be
said about a file.  The rules use the parameter file: its voltage range and dead zone, its
operating range, its hold pressure (:mod:`pamgen.model.experiments`) and its envelope
(:func:`pamgen.model.move_check.check_move`, the planner limits at each friction load).
"""

from __future__ import annotations

import math
from typing import Any

from pamgen.model import experiments as ex
from pamgen.model.move_check import FITS, SLOWER, check_move
from pamgen.model.param_errors import Violation
from pamgen.model.parameters import RigParams
from pamgen.model.trajectory import KinematicLimits, plan_move

#: bytes of one log sample record (the generated <prefix>_exp_log.h; docs/experiments.md)
SAMPLE_RECORD_BYTES = 16
#: what ``pamgen identify`` needs (docs/identification.md)
MIN_LOADS, MIN_LOAD_SPAN_KG = 3, 30.0
MIN_VOLUME_POINTS, MIN_VOLUME_POSITIONS = 8, 4
MIN_FLOWING_VOLTAGES = 2


def link_bytes_per_s(baud: int) -> float:
    """Payload bytes per second of an 8N1 serial link (10 bits per byte)."""
    return baud / 10.0


def log_bytes_per_s(rate_hz: float) -> float:
    """Bytes per second of the sample records at one logging rate."""
    return SAMPLE_RECORD_BYTES * rate_hz


def schedule_violations(
    v: dict[str, dict[str, Any]], params: RigParams, broken: set[str]
) -> list[Violation]:
    """Every rule of the schedule ``v`` that is broken.

    Parameters
    ----------
    v : dict
        ``{table: {key: value}}``, every key resolved.
    params : RigParams
        The rig.
    broken : set of str
        ``table.key`` of values that already broke their own rule (rules on them are skipped).

    Returns
    -------
    list of Violation
        The broken rules.
    """
    errs: list[Violation] = []

    def ok(*names: str) -> bool:
        return not any(n in broken for n in names)

    def err(key: str, rule: str) -> None:
        errs.append(Violation(key, rule))

    va, c = params.valve, params.controller
    loop_hz = 1.0 / c.sample_period_s
    link = link_bytes_per_s(v["log"]["link_baud"])
    for t in ("valve", "volume", "area", "friction"):
        rate = v[t]["log_rate_Hz"]
        if not ok(f"{t}.log_rate_Hz"):
            continue
        n = loop_hz / rate
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            err(f"{t}.log_rate_Hz", f"must divide the loop rate {loop_hz:g} Hz, got {rate:g}")
        elif log_bytes_per_s(rate) > link:
            err(
                f"{t}.log_rate_Hz",
                f"{rate:g} Hz needs {log_bytes_per_s(rate):g} B/s, more than the "
                f"{link:g} B/s of the {v['log']['link_baud']} baud link (log.link_baud)",
            )
    inside = (va.zero_shift_V - va.deadzone_halfwidth_V, va.zero_shift_V + va.deadzone_halfwidth_V)
    volt_keys = (
        ("fill_voltages_V", va.zero_shift_V, va.voltage_max_V, "above the shifted zero"),
        ("vent_voltages_V", va.voltage_min_V, va.zero_shift_V, "below the shifted zero"),
        ("inside_voltages_V", inside[0], inside[1], "inside the file's dead zone"),
    )
    for key, lo, hi, where in volt_keys:
        if not ok(f"valve.{key}"):
            continue
        for i, u in enumerate(v["valve"][key]):
            if not lo <= u <= hi:
                err(f"valve.{key}[{i}]", f"must lie {where}, in [{lo:g}, {hi:g}] V, got {u:g}")
        if len(set(v["valve"][key])) != len(v["valve"][key]):
            err(f"valve.{key}", "must not repeat a voltage")
    for key in ("fill_voltages_V", "vent_voltages_V"):
        if ok(f"valve.{key}") and len(set(v["valve"][key])) < MIN_FLOWING_VOLTAGES:
            err(
                f"valve.{key}",
                "needs at least 2 voltages (identify separates c from the dead zone)",
            )
    if ok("valve.min_run_time_s", "valve.run_time_s") and (
        v["valve"]["min_run_time_s"] > v["valve"]["run_time_s"]
    ):
        err("valve.min_run_time_s", "must not exceed valve.run_time_s")
    vol = v["volume"]
    if vol["enabled"] and ok("volume.voltage_V", "valve.fill_voltages_V"):
        if not v["valve"]["enabled"]:
            err("volume.enabled", "needs the valve experiment: its vessel fill is the reference")
        elif vol["voltage_V"] not in v["valve"]["fill_voltages_V"]:
            err(
                "volume.voltage_V",
                f"must be one of valve.fill_voltages_V, got {vol['voltage_V']:g}",
            )
    if vol["enabled"] and ok("volume.positions_m", "volume.fills_per_position"):
        pos = vol["positions_m"]
        lo, hi = v["limits"]["z_abort_low_m"], v["limits"]["z_abort_high_m"]
        for i, z in enumerate(pos):
            if not lo < z < hi:
                err(
                    f"volume.positions_m[{i}]",
                    f"must lie inside the abort limits ({lo:g}, {hi:g}) m",
                )
        if len(set(pos)) < MIN_VOLUME_POSITIONS or len(pos) * vol["fills_per_position"] < (
            MIN_VOLUME_POINTS
        ):
            err("volume.positions_m", "identify needs at least 8 points at 4 distinct positions")
        if min(pos) > c.z_min_m + 0.005 or max(pos) < c.z_max_m - 0.005:
            err(
                "volume.positions_m",
                f"must cover the operating range [{c.z_min_m:g}, {c.z_max_m:g}] m",
            )
    if (
        vol["enabled"]
        and ok("volume.pressure_max_Pa")
        and not (
            params.gas.ambient_pressure_Pa + 2e4
            < vol["pressure_max_Pa"]
            < params.gas.supply_pressure_Pa
        )
    ):
        err("volume.pressure_max_Pa", "must lie between ambient + 20 kPa and the supply")
    ar = v["area"]
    if ar["enabled"] and ok("area.loads_kg"):
        loads = ar["loads_kg"]
        if len(set(loads)) < MIN_LOADS or max(loads) - min(loads) < MIN_LOAD_SPAN_KG:
            err("area.loads_kg", "identify needs at least 3 distinct loads spanning 30 kg")
    if ar["enabled"] and ok("area.z_top_m", "area.z_bottom_m", "limits.z_abort_high_m"):
        if ar["z_top_m"] < c.z_max_m + 0.005 or ar["z_top_m"] >= v["limits"]["z_abort_high_m"]:
            err("area.z_top_m", "must lie above z_max + 5 mm and below limits.z_abort_high_m")
        if not 0.0 < ar["z_bottom_m"] <= c.z_min_m - 0.005:
            err("area.z_bottom_m", "must lie in (0, z_min - 5 mm]: the fit must cover the range")
    if (
        ar["enabled"]
        and ok("area.pressure_top_Pa", "limits.pressure_abort_Pa")
        and (ar["pressure_top_Pa"] >= v["limits"]["pressure_abort_Pa"])
    ):
        err("area.pressure_top_Pa", "must lie below limits.pressure_abort_Pa")
    errs += _friction(v, params, ok)
    return errs


def _friction(v: dict[str, dict[str, Any]], params: RigParams, ok: Any) -> list[Violation]:
    """The friction moves: inside the range, holdable at every load, within the envelope."""
    f, c = v["friction"], params.controller
    if not f["enabled"] or not ok(
        "friction.z_low_m", "friction.z_high_m", "friction.loads_kg", "friction.speeds_m_per_s"
    ):
        return []
    out: list[Violation] = []
    if not c.z_min_m <= f["z_low_m"] < f["z_high_m"] <= c.z_max_m:
        out.append(
            Violation(
                "friction.z_high_m",
                f"the moves must lie in the operating range "
                f"[{c.z_min_m:g}, {c.z_max_m:g}] m with z_low_m < z_high_m",
            )
        )
        return out
    for m in f["loads_kg"]:
        p_hold = ex.hold_pressure(params, f["z_high_m"], m)
        if p_hold >= c.pressure_max_Pa:
            out.append(
                Violation(
                    "friction.z_high_m",
                    f"{m:g} kg needs {p_hold:.0f} Pa there, above "
                    f"controller.pressure_max_Pa {c.pressure_max_Pa:g}",
                )
            )
            continue
        rig = params.replace(load__mass_kg=m)
        for speed in f["speeds_m_per_s"]:
            lim = KinematicLimits(speed, f["accel_m_per_s2"], f["jerk_m_per_s3"])
            for z0, z1 in ((f["z_low_m"], f["z_high_m"]), (f["z_high_m"], f["z_low_m"])):
                chk = check_move(rig, plan_move(z0, z1, lim))
                if chk.verdict != FITS:
                    out.append(
                        Violation(
                            "friction.speeds_m_per_s",
                            f"{speed:g} m/s at {m:g} kg from "
                            f"{z0:g} to {z1:g} m: {chk.text} the rig's envelope",
                        )
                    )
                    return out
    return out


def fitting_speed(
    params: RigParams, loads: list[float], v: float, a: float, j: float, z_lo: float, z_hi: float
) -> float:
    """The largest speed up to ``v`` whose moves fit the rig's envelope at every load, m/s.

    The moves go from ``z_lo`` to ``z_hi`` and back with the planner limits ``a``, ``j``;
    :func:`pamgen.model.move_check.check_move` on the parameter file with each load.  ``v``
    itself when they fit; else ``v`` divided by the check's slowdown (and 2 % more), in whole
    mm/s, until they do; 0 when no speed fits.
    """
    for _ in range(20):
        worst = 1.0
        for m in loads:
            rig = params.replace(load__mass_kg=m)
            for z0, z1 in ((z_lo, z_hi), (z_hi, z_lo)):
                chk = check_move(rig, plan_move(z0, z1, KinematicLimits(v, a, j)))
                if chk.verdict not in (FITS, SLOWER):
                    return 0.0
                worst = max(worst, chk.slowdown)
        if worst <= 1.0:
            return v
        v = math.floor(1000.0 * v / (1.02 * worst)) / 1000.0
        if v < 0.005:
            return 0.0
    return 0.0
