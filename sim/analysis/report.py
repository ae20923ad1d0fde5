"""``pamgen analyze``: write margins.json, the Bode, Nyquist and pole PNGs, print a summary.

:func:`analyze` runs :func:`pamgen.model.loop_margins.analyze_params` on a parameter file and
writes into ``--out``:

* ``margins.json``: per operating point the margins, crossovers and the closed-loop poles next
  to the designed ones; the worst case of each margin and where; the dead-zone analysis at
  rest; whether the stated bounds (:data:`pamgen.model.loop_bounds.BOUNDS`) hold;
* ``bode.png``, ``nyquist.png``, ``poles.png`` (:data:`pamgen.core.figure_io.DPI` dots per inch)
  and ``bode.csv``, the Bode plot's data (:mod:`pamgen.sim.analysis.plots`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import logical_name
from pamgen.model.loop_bounds import BOUNDS, point_margins, within_bounds, worst_case
from pamgen.model.loop_margins import (
    LoopSettings,
    OperatingResult,
    analyze_params,
)
from pamgen.model.param_io import load_params
from pamgen.model.truth.plant import equilibrium_pressure
from pamgen.sim.analysis.margins import (
    bridge_describing_function,
    bridge_flow,
    inverse_valve_flow,
)
from pamgen.sim.analysis.plots import plot_all

#: the loop break, for margins.json and the docs
LOOP_BREAK = (
    "at the valve command: between the controller's output (after the computation delay) and "
    "the valve spool, the plant's input; L = -(delay * controller * plant), 1 + L = 0"
)
#: progress steps of :func:`analyze`
ANALYZE_STEPS = 3
#: flow amplitudes of the describing function, as multiples of the bridge's end flow
DF_AMPLITUDES = np.logspace(-2, 2, 41)


def _c(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def _point_json(r: OperatingResult) -> dict[str, Any]:
    base = point_margins(r)
    if "skipped" in base or r.loop is None:
        return base
    return {
        **base,
        "at_rest": r.loop.at_rest,
        "valve_V": r.loop.valve_V,
        "inverse_valve_gain": r.loop.inverse_valve_gain,
        "max_pole_abs": float(np.max(np.abs(r.poles))),
        "closed_loop_poles_z": [_c(z) for z in r.poles],
        "designed_vs_closed_loop": [
            {
                "group": d["group"],
                "designed_per_s": _c(d["designed_per_s"]),
                "designed_z": _c(d["designed_z"]),
                "closed_loop_z": _c(d["closed_loop_z"]),
                "closed_loop_per_s": _c(d["closed_loop_per_s"]),
                "distance_z": d["distance_z"],
            }
            for d in r.matched or []
        ],
    }


def dead_zone(params: Any, results: list[OperatingResult]) -> list[dict[str, Any]]:
    """Describing-function check of the dead-zone bridge at every analysed rest point."""
    out: list[dict[str, Any]] = []
    rest = [r for r in results if r.loop is not None and r.loop.at_rest and r.margins is not None]
    if not rest:
        return out
    flow = inverse_valve_flow(params)
    for r in rest:
        x_p = _rest_pressure(params, r.z_m)
        lo, hi = bridge_flow(params, x_p)
        scale = max(hi, -lo)
        amps = DF_AMPLITUDES * scale
        n = bridge_describing_function(params, x_p, amps, flow=flow)
        m = r.margins
        k_up = 10.0 ** (m.gain_margin_dB / 20.0) if m.gain_margin_dB is not None else math.inf
        k_low = (
            10.0 ** (m.gain_reduction_margin_dB / 20.0)
            if m.gain_reduction_margin_dB is not None
            else 0.0
        )
        i_max = int(np.argmax(n))
        entry: dict[str, Any] = {
            "z_m": r.z_m,
            "p_Pa": x_p,
            "bridge_flow_kg_per_s": [lo, hi],
            "describing_function_max": float(n[i_max]),
            "at_amplitude_kg_per_s": float(amps[i_max]),
            "describing_function_min": float(n.min()),
            "rest_loop_gain_factor_up": k_up,
            "rest_loop_gain_factor_down": k_low,
        }
        below = np.nonzero(n < k_low)[0]
        entry["large_limit_cycle_predicted"] = bool(n[i_max] >= k_up)
        if below.size and k_low > 0:
            last = below[-1]
            entry["small_limit_cycle_amplitude_kg_per_s"] = float(
                amps[min(last + 1, len(amps) - 1)]
            )
        else:
            entry["small_limit_cycle_amplitude_kg_per_s"] = None
        out.append(entry)
    return out


def _rest_pressure(params: Any, z: float) -> float:
    return equilibrium_pressure(params, z)


def analysis_report(
    params: Any,
    params_name: str,
    settings: LoopSettings | None = None,
    points: list[tuple[float, float]] | None = None,
) -> tuple[dict[str, Any], list[OperatingResult]]:
    """The margins.json content and the per-point results (no files written)."""
    settings = settings or LoopSettings()
    results = analyze_params(params, settings, points)
    pts = [_point_json(r) for r in results]
    worst = worst_case(pts)
    report = {
        "params_file": params_name,
        "sample_period_s": params.controller.sample_period_s,
        "loop_break": LOOP_BREAK,
        "settings": {
            "spool_tau_s": settings.spool_tau_s,
            "delay_samples": settings.delay_samples,
            "substeps": settings.substeps,
        },
        "bounds": BOUNDS,
        "worst": worst,
        "bounds_broken": within_bounds(worst),
        "dead_zone": dead_zone(params, results),
        "operating_points": pts,
    }
    return report, results


def summary_lines(report: dict[str, Any]) -> list[str]:
    """Human-readable summary of a margins.json report."""

    def f(x: Any, fmt: str) -> str:
        return "-" if x is None else format(x, fmt)

    lines = [
        f"{'z [mm]':>7} {'v [mm/s]':>8} {'GM [dB]':>8} {'GRM [dB]':>8} {'PM [deg]':>8} "
        f"{'wc [rad/s]':>10} {'DM [ms]':>8} {'g_inv':>7} stable"
    ]
    for p in report["operating_points"]:
        head = f"{p['z_m'] * 1e3:7.1f} {p['zdot_m_per_s'] * 1e3:8.1f}"
        if "skipped" in p:
            lines.append(f"{head}  skipped: {p['skipped']}")
            continue
        dm = None if p["delay_margin_s"] is None else p["delay_margin_s"] * 1e3
        lines.append(
            f"{head} {f(p['gain_margin_dB'], '8.1f')} {f(p['gain_reduction_margin_dB'], '8.1f')} "
            f"{f(p['phase_margin_deg'], '8.1f')} {f(p['gain_crossover_rad_per_s'], '10.1f')} "
            f"{f(dm, '8.2f')} {p['inverse_valve_gain']:7.2f} "
            f"{'yes' if p['closed_loop_stable'] else 'NO'}"
        )
    w = report["worst"]
    for key, unit in (
        ("gain_margin_dB", "dB"),
        ("phase_margin_deg", "deg"),
        ("delay_margin_s", "s"),
        ("gain_reduction_margin_dB", "dB"),
    ):
        if w.get(key):
            lines.append(
                f"worst {key}: {w[key]['value']:.4g} {unit} at z = {w[key]['z_m'] * 1e3:.1f} mm, "
                f"v = {w[key]['zdot_m_per_s'] * 1e3:+.1f} mm/s"
            )
    broken = report["bounds_broken"]
    lines.append(
        "bounds (GM >= {gain_margin_dB:g} dB, PM >= {phase_margin_deg:g} deg): ".format(**BOUNDS)
        + ("hold" if not broken else "BROKEN: " + "; ".join(broken))
    )
    return lines


def analyze(
    params_path: str | Path,
    out_dir: str | Path,
    step: StepFn = noop,
    points: list[tuple[float, float]] | None = None,
) -> dict[str, Any]:
    """``pamgen analyze``: linearise, write margins.json and the PNGs.

    Parameters
    ----------
    params_path : str or Path
        Rig parameter file.
    out_dir : str or Path
        Output directory (created).
    step : callable, optional
        Progress callback, called :data:`ANALYZE_STEPS` times.
    points : list of (float, float), optional
        Operating points (z, v); default :func:`pamgen.model.loop_margins.operating_grid`.

    Returns
    -------
    dict
        The content of margins.json.
    """
    step("read the parameter file")
    params = load_params(Path(params_path))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    step("linearise the loop at the operating points")
    report, results = analysis_report(params, logical_name(Path(params_path)), points=points)
    step("write margins.json and the plots")
    text = json.dumps(report, indent=2) + "\n"
    tmp = out / ".margins.json.tmp"
    tmp.write_text(text)
    tmp.replace(out / "margins.json")
    plot_all(results, out, logical_name(Path(params_path)))
    return report
