"""``pamgen analyze``: write margins.json, the Bode, Nyquist and pole PNGs, print a summary.

:func:`analyze` runs :func:`pamgen.model.loop_margins.analyze_params` on a parameter file and
writes into ``--out``:

* ``margins.json``: per operating point the margins, crossovers and the closed-loop poles next
  to the designed ones; the worst case of each margin and where; the dead-zone analysis at
  rest; whether the stated bounds (:data:`pamgen.model.loop_bounds.BOUNDS`) hold;
* ``bode.png``, ``nyquist.png``, ``poles.png`` (:data:`pamgen.core.figure_io.DPI` dots per inch).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.figure_io import bare_figure, save_png
from pamgen.core.progress import StepFn, noop
from pamgen.core.resources import logical_name
from pamgen.model.loop_bounds import BOUNDS, point_margins, within_bounds, worst_case
from pamgen.model.loop_margins import (
    LoopSettings,
    OperatingResult,
    analyze_params,
    frequency_response,
    omega_grid,
)
from pamgen.model.param_io import load_params
from pamgen.model.truth.plant import equilibrium_pressure
from pamgen.model.valve_inverse import build_valve_table, forward_flow_function
from pamgen.sim.analysis.margins import bridge_describing_function, bridge_flow

#: the loop break, for margins.json and the docs
LOOP_BREAK = (
    "at the valve command: between the controller's output (after the computation delay) and "
    "the valve spool, the plant's input; L = -(delay * controller * plant), 1 + L = 0"
)
#: progress steps of :func:`analyze`
ANALYZE_STEPS = 3
#: the PNGs :func:`plot_all` writes
PLOT_NAMES = ("bode.png", "nyquist.png", "poles.png")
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
        "table_valve_gain": r.loop.table_valve_gain,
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
    tables = (build_valve_table(params), forward_flow_function(params))
    for r in rest:
        x_p = _rest_pressure(params, r.z_m)
        lo, hi = bridge_flow(params, x_p)
        scale = max(hi, -lo)
        amps = DF_AMPLITUDES * scale
        n = bridge_describing_function(params, x_p, amps, tables=tables)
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


def _figure(w: float, h: float, **adjust: float) -> Any:
    """A bare Agg figure (:mod:`pamgen.core.figure_io`), margins given as fractions of its size."""
    return bare_figure(
        w,
        h,
        left=adjust["left"] * w,
        right=(1.0 - adjust["right"]) * w,
        top=(1.0 - adjust["top"]) * h,
        bottom=adjust["bottom"] * h,
        hspace=adjust.get("hspace"),
    )


def _responses(done: list[OperatingResult], omega: np.ndarray) -> list[np.ndarray]:
    """L of every point on the plots' grid (every fourth point of the margin search's)."""
    Ts = done[0].loop.sample_period_s
    full = omega_grid(Ts).size
    return [
        r.response[::4]  # the margin search's response on the same grid
        if r.response is not None and r.response.size == full
        else frequency_response(r.loop.open_loop(), Ts, omega)
        for r in done
    ]


def _bode(done: list[OperatingResult], colour: Any, omega: np.ndarray, title: str) -> Any:
    # deferred: importing it at the top would load Matplotlib with this module
    from matplotlib.ticker import FuncFormatter

    fig = _figure(7.0, 6.0, left=0.11, right=0.97, bottom=0.09, top=0.92, hspace=0.12)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for r, lw in zip(done, _responses(done, omega), strict=True):
        c = colour[r.zdot_m_per_s]
        ax_m.semilogx(omega, 20 * np.log10(np.abs(lw)), color=c, lw=0.7)
        phase = np.degrees(np.unwrap(np.angle(lw)))
        phase -= 360.0 * np.round(phase[np.argmin(np.abs(np.abs(lw) - 1.0))] / 360.0)
        ax_p.semilogx(omega, phase, color=c, lw=0.7)
    for v in colour:
        ax_m.plot([], [], color=colour[v], label=f"v = {v * 1e3:+.0f} mm/s")
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_m.set_ylim(-60, 80)
    ax_m.set_ylabel("|L| [dB]")
    ax_m.legend(fontsize=7, ncol=3)
    ax_p.set_ylim(-450, 90)
    ax_p.set_yticks(np.arange(-450, 91, 90))
    ax_p.set_ylabel("phase of L [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    # decade labels as plain text (10⁻², 10³): the default mathtext labels build Matplotlib's
    # TeX parser, 0.3 s
    ax_p.xaxis.set_major_formatter(FuncFormatter(_decade_label))
    for a in (ax_m, ax_p):
        a.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{title}: loop transfer at the valve command, all operating points", fontsize=9)
    return fig


def _nyquist(done: list[OperatingResult], colour: Any, omega: np.ndarray, title: str) -> Any:
    fig = _figure(6.0, 6.0, left=0.12, right=0.96, bottom=0.09, top=0.93)
    ax_n = fig.subplots()
    for r, lw in zip(done, _responses(done, omega), strict=True):
        ax_n.plot(lw.real, lw.imag, color=colour[r.zdot_m_per_s], lw=0.7)
    t = np.linspace(0, 2 * np.pi, 400)
    ax_n.plot(np.cos(t), np.sin(t), "k:", lw=0.6)
    ax_n.plot([-1], [0], "r+", ms=12)
    ax_n.set_xlim(-3, 1.5)
    ax_n.set_ylim(-2.25, 2.25)
    ax_n.set_aspect("equal")
    ax_n.grid(True, alpha=0.3)
    ax_n.set_xlabel("Re L")
    ax_n.set_ylabel("Im L")
    ax_n.set_title(f"{title}: Nyquist (near -1), colour = velocity", fontsize=9)
    return fig


def _poles(done: list[OperatingResult], colour: Any, _omega: np.ndarray, title: str) -> Any:
    fig = _figure(6.0, 6.0, left=0.12, right=0.96, bottom=0.09, top=0.93)
    ax_z = fig.subplots()
    t = np.linspace(0, 2 * np.pi, 400)
    ax_z.plot(np.cos(t), np.sin(t), "k:", lw=0.6)
    for r in done:
        ax_z.plot(r.poles.real, r.poles.imag, "x", color=colour[r.zdot_m_per_s], ms=4)
    for d in done[0].matched or []:
        ax_z.plot(d["designed_z"].real, d["designed_z"].imag, "ko", mfc="none", ms=7)
    ax_z.plot([], [], "ko", mfc="none", label="designed (e^{p Ts})")
    ax_z.plot([], [], "kx", label="closed loop")
    ax_z.legend(fontsize=8)
    ax_z.set_xlim(0.4, 1.05)
    ax_z.set_ylim(-0.35, 0.35)
    ax_z.set_aspect("equal")
    ax_z.grid(True, alpha=0.3)
    ax_z.set_title(f"{title}: closed-loop poles (z plane)", fontsize=9)
    return fig


#: the figure of each PNG of :func:`plot_all`
_PLOTS = dict(zip(PLOT_NAMES, (_bode, _nyquist, _poles), strict=True))


def plot_all(
    results: list[OperatingResult],
    out: Path,
    title: str,
    names: tuple[str, ...] = PLOT_NAMES,
) -> list[Path]:
    """Bode, Nyquist and pole-zero PNGs of every analysed point.

    Parameters
    ----------
    results : list of OperatingResult
        The analysed points.
    out : Path
        Directory of the PNGs.
    title : str
        What the figures' titles name.
    names : tuple of str
        The PNGs to draw (of :data:`PLOT_NAMES`; two processes may share them).

    Returns
    -------
    list of Path
        The PNGs written.
    """
    # deferred: importing it at the top would load Matplotlib with this module
    import matplotlib

    done = [r for r in results if r.loop is not None]
    if not done:
        return []
    omega = omega_grid(done[0].loop.sample_period_s)[::4]  # 100 points per decade: plenty
    vs = sorted({r.zdot_m_per_s for r in done})
    cmap = matplotlib.colormaps["coolwarm"]
    colour = {v: cmap(0.5 if len(vs) == 1 else i / (len(vs) - 1)) for i, v in enumerate(vs)}
    paths = []
    for name in names:
        fig = _PLOTS[name](done, colour, omega, title)
        save_png(fig, out / name)
        paths.append(out / name)
    return paths


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade_label(x: float, _pos: Any = None) -> str:
    """A log axis' tick label: ``10`` and the exponent in superscript digits at a decade."""
    e = math.log10(x) if x > 0 else math.nan
    if not math.isfinite(e) or abs(e - round(e)) > 1e-9:
        return ""
    return "10" + str(round(e)).translate(_SUPERSCRIPT)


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
        f"{'wc [rad/s]':>10} {'DM [ms]':>8} {'g_table':>7} stable"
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
            f"{f(dm, '8.2f')} {p['table_valve_gain']:7.2f} "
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
