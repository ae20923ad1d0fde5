"""Identification report: residuals, R^2, exclusions, effects, checks, and a PNG of every fit.

``report.json`` (machine-readable), ``report.md`` (the same for people) and ``area.png``,
``volume.png``, ``valve.png``, ``friction.png`` (each fit against its data, residuals below)
and ``residuals.png`` (the residuals the adequacy checks bin: against z, p - p0, load and
direction, and the valve's against the pressure ratio).
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.core.figure_io import bare_figure, save_png
from pamgen.core.resources import logical_name
from pamgen.identify.pipeline import Identification, PlantFits
from pamgen.identify.report_effects import effects_dict, plot_residuals
from pamgen.identify.valve import flow_model

#: at most this many points per scatter plot (evenly thinned)
_MAX_POINTS = 4000
#: resolution of every report figure, dots per inch
DPI = 150


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def _lists(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def report_dict(ident: Identification) -> dict[str, Any]:
    """JSON-ready summary of an identification.

    Parameters
    ----------
    ident : Identification
        The result of :func:`pamgen.identify.identify_dir`.

    Returns
    -------
    dict
        ``identified`` (key -> value), ``base`` (key -> base value), ``fits`` (per experiment:
        file, stats, counts), ``warnings``, ``data_sha256``.
    """
    base = ident.base
    vals = ident.identified_values()
    base_vals = {k: _lists(getattr(getattr(base, k.split(".")[0]), k.split(".")[1])) for k in vals}
    a, v, vv, f = ident.area, ident.volume, ident.valve, ident.friction
    fits: dict[str, Any] = {
        "area": {
            "file": str(a.source),
            **a.stats.as_dict(),
            "unit": "m^2",
            "loads_kg": list(a.loads_kg),
            "excluded_p_le_p0": a.n_below_p0,
            "excluded_standstill": a.n_standstill,
            "pressure_offset_Pa": a.offset_Pa,
            "pressure_offset_stderr_Pa": a.offset_se_Pa,
        },
        "volume": {"file": str(v.source), **v.stats.as_dict(), "unit": "m^3"},
        "valve": {
            "file": str(vv.source),
            **vv.stats.as_dict(),
            "unit": "kg/s",
            "stderr": vv.stderr,
            "runs": [
                {"run": r.run, "U_V": r.U_V, "direction": r.direction, "points": int(r.p_Pa.size)}
                for r in vv.runs
            ],
        },
    }
    if f is not None:
        fits["friction"] = {
            "file": str(f.source),
            **f.stats.as_dict(),
            "unit": "N",
            "identified": list(f.identified),
            "stderr": f.stderr,
            "speeds_m_per_s": list(f.speeds_m_per_s),
        }
    fits["valve"]["flow"] = vv.flow
    fits["valve"]["saint_venant_rms_kg_per_s"] = vv.sv_rms_kg_per_s
    if vv.iso is not None:
        fits["valve"]["iso6358_rms_kg_per_s"] = vv.iso.rms_kg_per_s
    return {
        "data_dir": logical_name(ident.data_dir),
        "data_sha256": ident.digest,
        "identified": {k: _lists(x) for k, x in vals.items()},
        "base": base_vals,
        "effects": effects_dict(ident),
        "checks": [fd.as_dict() for fd in ident.findings],
        "fits": fits,
        "warnings": list(ident.notes),
    }


def _offset_line(a: dict[str, Any]) -> str:
    off, se = a.get("pressure_offset_Pa"), a.get("pressure_offset_stderr_Pa")
    if off is None:
        return "Pressure at zero force (sensor offset): not estimable from these data."
    return (
        f"Pressure at zero force (sensor offset, docs/identification.md): {off:+.0f} +- "
        f"{se:.0f} Pa."
    )


def _markdown(rep: dict[str, Any]) -> str:
    out = [
        f"# Identification report: `{rep['data_dir']}`",
        "",
        f"Data SHA-256 `{rep['data_sha256']}`.",
        "",
        "## Identified values",
        "",
        "| key | identified | base |",
        "|---|---|---|",
    ]
    for k, x in rep["identified"].items():

        def fmt(y: Any) -> str:
            return ", ".join(f"{e:.6g}" for e in y) if isinstance(y, list) else f"{y:.6g}"

        out.append(f"| `{k}` | {fmt(x)} | {fmt(rep['base'][k])} |")
    out += [
        "",
        "## Fits",
        "",
        "| experiment | file | points | RMS residual | max residual | R^2 |",
        "|---|---|---|---|---|---|",
    ]
    for name, f in rep["fits"].items():
        out.append(
            f"| {name} | `{f['file']}` | {f['n']} | {f['rms']:.4g} {f['unit']} | "
            f"{f['max_abs']:.4g} {f['unit']} | {f['r2']:.6f} |"
        )
    a = rep["fits"]["area"]
    out += [
        "",
        f"Area: loads {', '.join(f'{x:g}' for x in a['loads_kg'])} kg; "
        f"{a['excluded_p_le_p0']} sample(s) with p <= p0 excluded (eq. 13), "
        f"{a['excluded_standstill']} near standstill excluded.",
        "",
        _offset_line(a),
        "",
        "## Warnings",
        "",
    ]
    out += [f"* {w}" for w in rep["warnings"]] or ["none"]
    out += [
        "",
        "## Effects",
        "",
        "| effect | value | std. error | kind | note |",
        "|---|---|---|---|---|",
    ]
    for k, e in rep["effects"].items():
        v = e["value"]
        shown = f"{v:.6g}" if isinstance(v, float) else str(v)
        se = e.get("stderr")
        out.append(
            f"| `{k}` | {shown} {e.get('unit', '')} | {'' if se is None else f'{se:.3g}'} | "
            f"{e['kind']} | {e.get('note', '')} |"
        )
    out += [
        "",
        "## Adequacy checks",
        "",
        "| check | result | value | limit | finding |",
        "|---|---|---|---|---|",
    ]
    for c in rep["checks"]:
        out.append(
            f"| `{c['name']}` | {'ok' if c['ok'] else '**WARNING**'} | {c['value']:.4g} | "
            f"{c['threshold']:.4g} | {c['message']} |"
        )
    out += [
        "",
        "Plots: `area.png`, `volume.png`, `valve.png`, `friction.png`, `residuals.png`.",
        "",
    ]
    return "\n".join(out)


def _figure(title: str):  # noqa: ANN202 - matplotlib types

    # fixed margins in inches (a constrained layout measures every text three times: half
    # of a figure's cost); a colour bar takes its room from both panels alike, so the shared
    # x-axes of the two panels stay aligned
    fig = bare_figure(7.0, 6.0, left=0.9, right=0.2, top=0.45, bottom=0.5, hspace=0.06)
    ax = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    fig.suptitle(title)
    return fig, ax


def _save(fig: Any, path: Path) -> None:
    for a in fig.axes[:2]:  # the panels, not a colour bar
        a.grid(True, alpha=0.3)
    save_png(fig, path)


def _plot_area(ident: Identification | PlantFits, path: Path) -> None:
    a = ident.area
    fig, ax = _figure(f"A(z), eq. 13/14: {a.source.name}")
    s = _thin(a.z_m.size)
    sc = ax[0].scatter(a.z_m[s], a.A_m2[s] * 1e3, c=a.load_kg[s], s=2, cmap="viridis")
    fig.colorbar(sc, ax=list(ax), label="load [kg]", aspect=40)
    zz = np.linspace(a.z_m.min(), a.z_m.max(), 200)
    ax[0].plot(zz, npoly.polyval(zz, a.coeffs) * 1e3, "r", label="5th-order fit")
    ax[0].set_ylabel("A [1e-3 m^2]")
    ax[0].legend()
    ax[1].scatter(a.z_m[s], (a.A_m2[s] - npoly.polyval(a.z_m[s], a.coeffs)) * 1e6, s=2)
    ax[1].set_ylabel("residual [mm^2]")
    ax[1].set_xlabel("z [m]")
    _save(fig, path)


def _plot_volume(ident: Identification | PlantFits, path: Path) -> None:
    v = ident.volume
    fig, ax = _figure(f"V(z), eq. 7: {v.source.name}")
    zz = np.linspace(v.z_m.min(), v.z_m.max(), 200)
    ax[0].plot(v.z_m, v.V_m3 * 1e3, "o", ms=3, label="measured")
    ax[0].plot(zz, npoly.polyval(zz, v.coeffs) * 1e3, "r", label="cubic fit")
    ax[0].set_ylabel("V [L]")
    ax[0].legend()
    ax[1].plot(v.z_m, (v.V_m3 - npoly.polyval(v.z_m, v.coeffs)) * 1e6, "o", ms=3)
    ax[1].set_ylabel("residual [mL]")
    ax[1].set_xlabel("z [m]")
    _save(fig, path)


def _plot_valve(ident: Identification, path: Path) -> None:
    """Valve fit: every run coloured by its set-point voltage, residuals below.

    A colour map rather than the colour cycle: there are more runs than the cycle has colours.
    """
    # deferred: importing it at the top would load Matplotlib with this module
    import matplotlib as mpl

    vv = ident.valve
    fig, ax = _figure(f"phi(p, U), eq. 6: {vv.source.name}")
    volts = [r.U_V for r in vv.runs]
    lim = max(abs(min(volts)), abs(max(volts)))
    norm = mpl.colors.Normalize(vmin=-lim, vmax=lim)
    cmap = mpl.colormaps["viridis"]  # no pale centre: small voltages stay visible
    for r in vv.runs:
        s = _thin(r.p_Pa.size * len(vv.runs))
        model = np.asarray(
            flow_model(ident.base.gas, r.p_Pa.size)(
                r.p_Pa[None, :],
                r.U_V,
                vv.area_gain_m2_per_V,
                vv.zero_shift_V,
                vv.deadzone_halfwidth_V,
            ),
            float,
        ).ravel()
        color = cmap(norm(r.U_V))
        ax[0].plot(r.p_Pa[s] * 1e-5, r.mdot_kg_per_s[s] * 1e3, ".", ms=1, color=color)
        ax[0].plot(r.p_Pa * 1e-5, model * 1e3, "-", color=color, lw=1)
        ax[1].plot(r.p_Pa[s] * 1e-5, (r.mdot_kg_per_s[s] - model[s]) * 1e3, ".", ms=1, color=color)
    fig.colorbar(
        mpl.cm.ScalarMappable(norm=norm, cmap=cmap),
        ax=list(ax),
        label="set-point voltage U [V] (dots: data, lines: fit)",
        aspect=40,
    )
    ax[0].set_ylabel("mass flow [g/s]")
    ax[1].set_ylabel("residual [g/s]")
    ax[1].set_xlabel("p [bar abs]")
    _save(fig, path)


def _tanh_velocity(ident: Identification | PlantFits) -> float:
    if isinstance(ident, PlantFits):
        return ident.friction_tanh_velocity_m_per_s
    return ident.params.load.friction_tanh_velocity_m_per_s


def _plot_friction(ident: Identification | PlantFits, path: Path) -> None:
    f = ident.friction
    if f is None:
        return
    fig, ax = _figure(f"friction, eq. 9: {f.source.name}")
    s = _thin(f.zdot_m_per_s.size)
    eps = _tanh_velocity(ident)
    vv = np.linspace(f.zdot_m_per_s.min(), f.zdot_m_per_s.max(), 400)
    ax[0].plot(f.zdot_m_per_s[s], f.force_N[s], ".", ms=1, label="cruising samples")
    ax[0].plot(
        vv,
        f.coulomb_N * np.tanh(vv / eps) + f.viscous_Ns_per_m * vv,
        "r",
        label=f"f_c = {f.coulomb_N:.3g} N, f_v = {f.viscous_Ns_per_m:.3g} N s/m",
    )
    ax[0].set_ylabel("friction force [N]")
    ax[0].legend()
    fit = f.coulomb_N * np.tanh(f.zdot_m_per_s / eps) + f.viscous_Ns_per_m * f.zdot_m_per_s
    ax[1].plot(f.zdot_m_per_s[s], f.force_N[s] - fit[s], ".", ms=1)
    ax[1].set_ylabel("residual [N]")
    ax[1].set_xlabel("zdot [m/s]")
    _save(fig, path)


def plot_plant_fits(fits: Identification | PlantFits, out_dir: str | Path) -> PlantFits:
    """Write ``area.png``, ``volume.png`` and ``friction.png`` into ``out_dir`` (created).

    They need only the muscle's and the load's fits: ``pamgen reidentify`` draws them while
    the valve is fitted.

    Parameters
    ----------
    fits : PlantFits or Identification
        The fits.
    out_dir : str or Path
        Report directory.

    Returns
    -------
    PlantFits
        What was drawn (for :func:`write_report`'s ``drawn``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _plot_area(fits, out / "area.png")
    _plot_volume(fits, out / "volume.png")
    _plot_friction(fits, out / "friction.png")
    if isinstance(fits, PlantFits):
        return fits
    return PlantFits(fits.area, fits.volume, fits.friction, _tanh_velocity(fits))


def _same_plant_fits(a: PlantFits, ident: Identification) -> bool:
    """The fits drawn are the identification's own: equal contents (also across processes)."""
    mine = PlantFits(ident.area, ident.volume, ident.friction, _tanh_velocity(ident))
    return pickle.dumps(a) == pickle.dumps(mine)


def write_report(
    ident: Identification, out_dir: str | Path, drawn: PlantFits | None = None
) -> dict[str, Any]:
    """Write ``report.json``, ``report.md`` and the PNGs into ``out_dir`` (created).

    Parameters
    ----------
    ident : Identification
        The identification.
    out_dir : str or Path
        Report directory.
    drawn : PlantFits, optional
        Fits whose figures :func:`plot_plant_fits` already drew into ``out_dir``: not drawn
        again when they are the identification's own (else they are).

    Returns
    -------
    dict
        The content of ``report.json``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = report_dict(ident)
    (out / "report.json").write_text(json.dumps(rep, indent=2) + "\n")
    (out / "report.md").write_text(_markdown(rep))
    if drawn is None or not _same_plant_fits(drawn, ident):
        plot_plant_fits(ident, out)
    _plot_valve(ident, out / "valve.png")
    plot_residuals(ident, out / "residuals.png")
    return rep
