"""The figures docs/reference-parameters.md quotes, computed from a parameter file.

``python -m benchmarks.reference_rig_figures [--params FILE] [--json FILE]`` evaluates the
project's own model functions on the file (the bundled ``params/reference_rig.toml`` by
default) and prints the figures as a table; ``--json`` also writes them (SI units, the unit
in each key's name), the source ``reference_rig`` of ``make docs-check``
(:mod:`tools.docs_bench_sources`).

* the valve's full-open flows: eq. (6) at the voltage limits
  (:func:`pamgen.model.experiments.mass_flow`, Saint-Venant with the choked branch,
  :mod:`pamgen.model.valve_flow`; the controller's inverse valve map scales the effective
  voltage at a limit by the commanded flow over these,
  :func:`pamgen.model.valve_inverse.effective_voltage_for_flow`), the critical ratio and the
  choked psi, the effective voltages beyond the dead zone
  (:func:`pamgen.model.valve_inverse.effective_voltage_range`);
* the hold pressures p0 + m g / A(z) (:func:`pamgen.model.experiments.hold_pressure`, eq. 8 at
  rest), the holding force (:func:`pamgen.model.muscle.muscle_force`, eq. 12), A(z), A'(z) and
  V(z) (:mod:`pamgen.model.muscle`);
* how far up the load is held at a pressure (:func:`pamgen.model.experiments.holdable_top`),
  over the range the loader's warning "holds ... up to z = ..." searches (z_max plus
  ``BEYOND_RANGE`` of the operating range, :mod:`pamgen.model.param_rules.supply`).

The evaluation points (the paper's loads 30, 90 and 120 kg, its positions 50, 150 and 300 mm,
the datasheet's 6 bar, the standard nominal flow conditions) are the doc's; everything else
comes from the file.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.resources import reference_params_file
from pamgen.model.experiments import hold_pressure, holdable_top, mass_flow
from pamgen.model.muscle import muscle_force, muscle_volume, piston_area, piston_area_slope
from pamgen.model.param_io import load_params
from pamgen.model.param_rules.supply import BEYOND_RANGE
from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import choked_psi, critical_pressure_ratio
from pamgen.model.valve_inverse import effective_voltage_range

#: 1 bar, Pa
BAR = 1.0e5
#: the datasheet's maximum operating pressure (Festo DMSP/MAS 40) and the pressure of the
#: paper's pull figure (4000 N at 6 bar), gauge, Pa
DATASHEET_MAX_GAUGE_PA = 6.0 * BAR
#: the paper's loads, kg (identified between 30 and 120 kg; the experiments at 90 kg)
LOADS_KG = (30.0, 90.0, 120.0)
#: the paper's positions, m: the end of the Fig. 5 move, Fig. 6, the start of Fig. 5
FIG5_END_M, FIG6_M, FIG5_START_M = 0.05, 0.15, 0.30
#: muscle pressures of the valve's capacity table, gauge, Pa (plus the hold at the Fig. 5 end)
CAPACITY_GAUGES_PA = (0.0, 1.0 * BAR, 2.0 * BAR, 4.0 * BAR, 6.0 * BAR, 6.5 * BAR)
#: standard nominal flow conditions of a pneumatic valve: 6 bar to 5 bar gauge, full open
NOMINAL_UP_GAUGE_PA, NOMINAL_DOWN_GAUGE_PA = 6.0 * BAR, 5.0 * BAR
#: the reference state the nominal flow's litres are counted at: 0 °C and 1.01325 bar
NORMAL_T_K, NORMAL_P_PA = 273.15, 101325.0
#: the paper's rated muscle length, m
RATED_LENGTH_M = 1.2


def _key(x: float) -> str:
    """A JSON key for a position or a gauge pressure: ``0.305`` -> ``"0_305"``."""
    return f"{x:g}".replace(".", "_")


def _held_up_to_m(params: RigParams, p_abs: float) -> float:
    """Highest z at which ``p_abs`` holds the file's load (over the loader's search range), m."""
    lo, hi = params.controller.z_min_m, params.controller.z_max_m
    m = params.load.mass_kg
    if hold_pressure(params, lo, m) > p_abs:
        return math.nan
    return holdable_top(params, m, p_abs, lo, hi + BEYOND_RANGE * (hi - lo))


def _flows(params: RigParams, p_abs: float) -> tuple[float, float]:
    """Full-open inflow and exhaust (both >= 0) at the muscle pressure ``p_abs``, kg/s."""
    v = params.valve
    p = np.array([p_abs])
    inflow = float(mass_flow(params, p, v.voltage_max_V)[0])
    exhaust = -float(mass_flow(params, p, v.voltage_min_V)[0])
    return inflow, abs(exhaust)  # abs: -0.0 at ambient


def _profile(params: RigParams, view: Any) -> dict[str, dict[str, Any]]:
    """A(z), A'(z), V(z), the pull at the datasheet's pressure and the hold pressures."""
    p0 = params.gas.ambient_pressure_Pa
    c = params.controller
    out: dict[str, dict[str, Any]] = {}
    for z in (0.0, c.z_min_m, FIG5_END_M, FIG6_M, FIG5_START_M, c.z_max_m):
        out[_key(z)] = {
            "z_m": z,
            "area_m2": float(piston_area(z, view)),
            "area_slope_m": float(piston_area_slope(z, view)),
            "volume_m3": float(muscle_volume(z, view)),
            "pull_at_6bar_N": float(muscle_force(p0 + DATASHEET_MAX_GAUGE_PA, z, view)),
            "hold_gauge_Pa": {f"{m:g}kg": hold_pressure(params, z, m) - p0 for m in LOADS_KG},
        }
    return out


def _valve(params: RigParams) -> dict[str, Any]:
    """The opening, the flow function's constants and the nominal flow of the valve."""
    g, v = params.gas, params.valve
    p0, ps = g.ambient_pressure_Pa, g.supply_pressure_Pa
    e_out, e_in = effective_voltage_range(params)
    a_in, a_out = v.area_gain_m2_per_V * e_in, v.area_gain_m2_per_V * abs(e_out)
    b = float(critical_pressure_ratio(g.heat_capacity_ratio))
    choked_in, _ = _flows(params, p0)
    nominal_rig = params.replace(gas__supply_pressure_Pa=p0 + NOMINAL_UP_GAUGE_PA)
    nominal, _ = _flows(nominal_rig, p0 + NOMINAL_DOWN_GAUGE_PA)
    normal_density = NORMAL_P_PA / (g.R_J_per_kgK * NORMAL_T_K)
    return {
        "effective_voltage_in_V": e_in,
        "effective_voltage_out_V": abs(e_out),
        "opening_in_m2": a_in,
        "opening_out_m2": a_out,
        "orifice_diameter_in_m": math.sqrt(4.0 * a_in / math.pi),
        "orifice_diameter_out_m": math.sqrt(4.0 * a_out / math.pi),
        "critical_pressure_ratio": b,
        "choked_psi_s_per_m": float(choked_psi(g.heat_capacity_ratio, g.R_J_per_kgK, g.T_K)),
        "exhaust_choked_above_Pa": p0 / b,
        "inflow_choked_below_Pa": b * ps,
        "inflow_choked_per_volt_kg_per_s_per_V": choked_in / e_in,
        "nominal_flow_kg_per_s": nominal,
        "nominal_flow_normal_l_per_min": nominal / normal_density * 1.0e3 * 60.0,
    }


def figures(params: RigParams) -> dict[str, Any]:
    """Every figure of docs/reference-parameters.md that follows from ``params``.

    Parameters
    ----------
    params : RigParams
        The parameter file (the reference rig's in the doc).

    Returns
    -------
    dict
        SI values, the unit in each key (``_Pa`` absolute, ``gauge_Pa`` above p0): the top
        level the supply, load and pressure-limit figures; ``profile`` per position (key
        ``0_305`` for 0.305 m) A(z), A'(z), V(z), the pull at 6 bar gauge and the hold
        pressures; ``capacity`` per gauge pressure (and ``fig5_end``, the hold of 90 kg at
        50 mm) the full-open flows; ``valve``, ``air`` (the Fig. 5 move's air inventory),
        ``area_root_m``.
    """
    g, c, ld = params.gas, params.controller, params.load
    p0, ps, pmax = g.ambient_pressure_Pa, g.supply_pressure_Pa, c.pressure_max_Pa
    view = numeric_view(params)
    weight = ld.mass_kg * ld.gravity_m_per_s2
    p_top = hold_pressure(params, FIG5_START_M, ld.mass_kg)
    p_end = hold_pressure(params, FIG5_END_M, ld.mass_kg)
    p_light = hold_pressure(params, c.z_min_m, min(LOADS_KG))
    held = _held_up_to_m(params, pmax)
    reserve_N = float(muscle_force(pmax, FIG5_START_M, view)) - float(
        muscle_force(p_top, FIG5_START_M, view)
    )
    rt = g.R_J_per_kgK * g.T_K
    air_top = p_top * float(muscle_volume(FIG5_START_M, view)) / rt
    air_end = p_end * float(muscle_volume(FIG5_END_M, view)) / rt
    capacity = {}
    for name, gauge in [*((_key(x / BAR), x) for x in CAPACITY_GAUGES_PA), ("fig5_end", None)]:
        p = p_end if gauge is None else p0 + gauge
        inflow, exhaust = _flows(params, p)
        capacity[name] = {
            "gauge_Pa": p - p0,
            "inflow_kg_per_s": inflow,
            "exhaust_kg_per_s": exhaust,
        }
    roots = np.roots(list(reversed(params.muscle.area_coeffs)))
    real = sorted(float(r.real) for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    return {
        "hold_gauge_Pa_at_fig5_start": p_top - p0,
        "inflow_at_hold_fig5_start_kg_per_s": _flows(params, p_top)[0],
        "inflow_at_pressure_max_kg_per_s": _flows(params, pmax)[0],
        "inflow_choked_kg_per_s": _flows(params, p0)[0],
        "pressure_ratio_at_hold_fig5_start": p_top / ps,
        "pressure_ratio_at_pressure_max": pmax / ps,
        "mass_limit_at_z_max_kg": float(muscle_force(pmax, c.z_max_m, view)) / ld.gravity_m_per_s2,
        "held_up_to_at_pressure_max_m": held,
        "tracking_margin_m": held - c.z_max_m,
        "pressure_reserve_at_fig5_start_Pa": pmax - p_top,
        "force_reserve_at_fig5_start_N": reserve_N,
        "force_reserve_share_of_weight": reserve_N / weight,
        "held_up_to_at_datasheet_max_m": _held_up_to_m(params, p0 + DATASHEET_MAX_GAUGE_PA),
        "hold_gauge_Pa_light_load_at_z_min": p_light - p0,
        "exhaust_at_hold_light_load_z_min_kg_per_s": _flows(params, p_light)[1],
        "area_root_m": real[0] if real else math.nan,
        "area_root_share_of_rated_length": (real[0] if real else math.nan) / RATED_LENGTH_M,
        "profile": _profile(params, view),
        "capacity": capacity,
        "valve": _valve(params),
        "air": {
            "fig5_start_kg": air_top,
            "fig5_end_kg": air_end,
            "difference_kg": air_top - air_end,
        },
    }


def _print(f: dict[str, Any]) -> None:
    """Print the figures as Markdown tables (the units the doc uses)."""
    gs, bar = 1.0e3, 1.0e-5
    rows = [
        ("hold pressure, 90 kg at 300 mm", f["hold_gauge_Pa_at_fig5_start"] * bar, "bar rel"),
        ("full inflow at that pressure", f["inflow_at_hold_fig5_start_kg_per_s"] * gs, "g/s"),
        ("full inflow at pressure_max", f["inflow_at_pressure_max_kg_per_s"] * gs, "g/s"),
        ("full inflow, choked", f["inflow_choked_kg_per_s"] * gs, "g/s"),
        ("p/ps at the hold pressure", f["pressure_ratio_at_hold_fig5_start"], ""),
        ("p/ps at pressure_max", f["pressure_ratio_at_pressure_max"], ""),
        ("load held at z_max by pressure_max", f["mass_limit_at_z_max_kg"], "kg"),
        ("load held up to (pressure_max)", f["held_up_to_at_pressure_max_m"], "m"),
        ("margin beyond z_max", f["tracking_margin_m"] * 1e3, "mm"),
        ("pressure_max above the hold at 300 mm", f["pressure_reserve_at_fig5_start_Pa"] * bar,
         "bar"),
        ("its force at 300 mm", f["force_reserve_at_fig5_start_N"], "N"),
        ("share of the weight", 100.0 * f["force_reserve_share_of_weight"], "%"),
        ("load held up to (6 bar rel)", f["held_up_to_at_datasheet_max_m"], "m"),
        ("hold pressure, 30 kg at z_min", f["hold_gauge_Pa_light_load_at_z_min"] * bar, "bar rel"),
        ("full exhaust there", f["exhaust_at_hold_light_load_z_min_kg_per_s"] * gs, "g/s"),
        ("A(z) = 0 at", f["area_root_m"], "m"),
    ]  # fmt: skip
    print("| figure | value | unit |")
    print("|---|---|---|")
    for name, value, unit in rows:
        print(f"| {name} | {value:.6g} | {unit} |")
    print("\n| muscle pressure (bar rel) | full inflow (g/s) | full exhaust (g/s) |")
    print("|---|---|---|")
    for row in f["capacity"].values():
        print(
            f"| {row['gauge_Pa'] * bar:.4g} | {row['inflow_kg_per_s'] * gs:.4g} | "
            f"{row['exhaust_kg_per_s'] * gs:.4g} |"
        )
    print("\n| z (m) | A (cm^2) | V (L) | hold 30 / 90 / 120 kg (bar rel) |")
    print("|---|---|---|---|")
    for row in f["profile"].values():
        holds = " / ".join(f"{x * bar:.4g}" for x in row["hold_gauge_Pa"].values())
        print(
            f"| {row['z_m']:g} | {row['area_m2'] * 1e4:.4g} | {row['volume_m3'] * 1e3:.4g} | "
            f"{holds} |"
        )


def main() -> None:
    """Print the figures; ``--json`` also writes them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=reference_params_file())
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = ap.parse_args()
    f = {"params": args.params.name, **figures(load_params(args.params))}
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(f, indent=1, sort_keys=True) + "\n")
    _print(f)


if __name__ == "__main__":
    main()
