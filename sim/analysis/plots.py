"""The figures of ``pamgen analyze``: Bode, Nyquist and z-plane poles of every operating point.

:func:`plot_all` draws ``bode.png``, ``nyquist.png`` and ``poles.png`` of the analysed points
(:func:`pamgen.model.loop_margins.analyze_params`), each line coloured by the point's velocity
(the legend names the colours), and writes the Bode plot's data beside it (``bode.csv``,
:func:`bode_table`). The margins are marked the way python-control's ``bode_plot`` does: the
gain margin as a vertical bar from |L| to 0 dB at the phase crossover, the phase margin as a
bar from -180 deg to the phase at the gain crossover, for the worst point of each; the Nyquist
plot marks the same two points (the real-axis crossing at -1/GM, the unit-circle crossing at
the phase margin).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.figure_io import bare_figure, save_png
from pamgen.model.loop_margins import OperatingResult, frequency_response, omega_grid

#: the PNGs :func:`plot_all` writes
PLOT_NAMES = ("bode.png", "nyquist.png", "poles.png")
#: the Bode plot's data, beside it
BODE_TABLE = "bode.csv"
#: the margin labels' arrows
ARROW = {"arrowstyle": "->", "lw": 0.6}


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


def _phase_deg(lw: np.ndarray) -> np.ndarray:
    """Unwrapped phase of L in degrees, shifted by whole turns to lie in (-360, 0] at |L| = 1."""
    phase = np.degrees(np.unwrap(np.angle(lw)))
    at_crossing = phase[np.argmin(np.abs(np.abs(lw) - 1.0))]
    return phase - 360.0 * np.ceil(at_crossing / 360.0)


def _label(r: OperatingResult) -> str:
    return f"z{r.z_m * 1e3:.0f}mm_v{r.zdot_m_per_s * 1e3:+.0f}mm/s"


def bode_table(done: list[OperatingResult], omega: np.ndarray) -> dict[str, np.ndarray]:
    """The data of ``bode.png``: the grid and, per point, |L| in dB and its phase in degrees.

    Parameters
    ----------
    done : list of OperatingResult
        The analysed points (each with its loop).
    omega : numpy.ndarray
        Frequencies, rad/s.

    Returns
    -------
    dict
        ``omega_rad_per_s``, then ``mag_dB_<point>`` and ``phase_deg_<point>`` for every point
        (``<point>`` = ``z<mm>mm_v<mm/s>mm/s``).
    """
    table = {"omega_rad_per_s": omega}
    for r, lw in zip(done, _responses(done, omega), strict=True):
        table[f"mag_dB_{_label(r)}"] = 20.0 * np.log10(np.abs(lw))
        table[f"phase_deg_{_label(r)}"] = _phase_deg(lw)
    return table


def _worst(done: list[OperatingResult], key: str) -> OperatingResult | None:
    """The point of the smallest margin ``key`` (None: no point has one)."""
    have = [r for r in done if r.margins is not None and getattr(r.margins, key) is not None]
    return min(have, key=lambda r: getattr(r.margins, key)) if have else None


def _at(r: OperatingResult, w: float) -> complex:
    """L(e^{j w Ts}) of one point at one frequency."""
    return complex(frequency_response(r.loop.open_loop(), r.loop.sample_period_s, np.array([w]))[0])


def _legend_colours(ax: Any, colour: dict[float, Any], **kw: Any) -> None:
    for v in colour:
        ax.plot([], [], color=colour[v], label=f"v = {v * 1e3:+.0f} mm/s")
    ax.legend(**kw)


def _bode(
    done: list[OperatingResult],
    colour: Any,
    omega: np.ndarray,
    title: str,
    table: dict[str, np.ndarray] | None = None,
) -> Any:
    # deferred: importing it at the top would load Matplotlib with this module
    from matplotlib.ticker import FuncFormatter

    fig = _figure(7.0, 6.0, left=0.11, right=0.97, bottom=0.09, top=0.9, hspace=0.12)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    table = bode_table(done, omega) if table is None else table
    for r in done:
        c = colour[r.zdot_m_per_s]
        ax_m.semilogx(omega, table[f"mag_dB_{_label(r)}"], color=c, lw=0.7)
        ax_p.semilogx(omega, table[f"phase_deg_{_label(r)}"], color=c, lw=0.7)
    ax_m.axhline(0.0, color="k", lw=0.6)
    ax_p.axhline(-180.0, color="k", lw=0.6)
    marks = []
    gm = _worst(done, "gain_margin_dB")
    if gm is not None:
        w, g = gm.margins.phase_crossover_rad_per_s, gm.margins.gain_margin_dB
        ax_m.plot([w, w], [-g, 0.0], "k-", lw=1.6)
        ax_m.plot([w], [-g], "ko", ms=3)
        marks.append(f"GM {g:.1f} dB at {w:.0f} rad/s")
    pm = _worst(done, "phase_margin_deg")
    if pm is not None:
        w, p = pm.margins.gain_crossover_rad_per_s, pm.margins.phase_margin_deg
        ax_p.plot([w, w], [-180.0, -180.0 + p], "k-", lw=1.6)
        ax_p.plot([w], [-180.0 + p], "ko", ms=3)
        marks.append(f"PM {p:.1f}° at {w:.0f} rad/s")
    ax_m.set_ylim(-60, 80)
    ax_m.set_ylabel("|L| [dB]")
    _legend_colours(ax_m, colour, fontsize=7, ncol=3)
    ax_p.set_ylim(-450, 90)
    ax_p.set_yticks(np.arange(-450, 91, 90))
    ax_p.set_ylabel("phase of L [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    # decade labels as plain text (10⁻², 10³): the default mathtext labels build Matplotlib's
    # TeX parser, 0.3 s
    ax_p.xaxis.set_major_formatter(FuncFormatter(_decade_label))
    for a in (ax_m, ax_p):
        a.grid(True, which="both", alpha=0.3)
    worst = "worst: " + ", ".join(marks) + " (the bars)" if marks else "no margin"
    fig.suptitle(
        f"{title}: loop transfer at the valve command, all operating points\n{worst}",
        fontsize=9,
    )
    return fig


def _nyquist(done: list[OperatingResult], colour: Any, omega: np.ndarray, title: str) -> Any:
    fig = _figure(6.0, 6.0, left=0.12, right=0.96, bottom=0.09, top=0.93)
    ax_n = fig.subplots()
    for r, lw in zip(done, _responses(done, omega), strict=True):
        ax_n.plot(lw.real, lw.imag, color=colour[r.zdot_m_per_s], lw=0.7)
    t = np.linspace(0, 2 * np.pi, 400)
    ax_n.plot(np.cos(t), np.sin(t), "k:", lw=0.6)
    ax_n.plot([-1], [0], "r+", ms=12)
    gm = _worst(done, "gain_margin_dB")
    if gm is not None:
        x = -(10.0 ** (-gm.margins.gain_margin_dB / 20.0))
        ax_n.plot([x], [0.0], "ks", ms=5, mfc="none")
        ax_n.annotate(
            f"GM {gm.margins.gain_margin_dB:.1f} dB: L = {x:.2f}",
            (x, 0.0),
            (x - 0.6, 0.6),
            fontsize=7,
            arrowprops=ARROW,
        )
    pm = _worst(done, "phase_margin_deg")
    if pm is not None:
        lw = _at(pm, pm.margins.gain_crossover_rad_per_s)
        ax_n.plot([0.0, lw.real], [0.0, lw.imag], "k--", lw=0.8)
        ax_n.plot([lw.real], [lw.imag], "ko", ms=5, mfc="none")
        ax_n.annotate(
            f"PM {pm.margins.phase_margin_deg:.1f}°: |L| = 1",
            (lw.real, lw.imag),
            (-2.2, -0.4),
            fontsize=7,
            arrowprops=ARROW,
        )
    ax_n.set_xlim(-3, 1.5)
    ax_n.set_ylim(-2.25, 2.25)
    ax_n.set_aspect("equal")
    ax_n.grid(True, alpha=0.3)
    ax_n.set_xlabel("Re L")
    ax_n.set_ylabel("Im L")
    _legend_colours(ax_n, colour, fontsize=7, loc="upper right")
    ax_n.set_title(f"{title}: Nyquist near -1 (worst margins marked)", fontsize=9)
    return fig


def _poles(done: list[OperatingResult], colour: Any, _omega: np.ndarray, title: str) -> Any:
    fig = _figure(6.0, 6.0, left=0.12, right=0.96, bottom=0.09, top=0.93)
    ax_z = fig.subplots()
    zoom = ax_z.inset_axes((0.05, 0.56, 0.4, 0.4))
    t = np.linspace(0, 2 * np.pi, 400)
    near = []
    for ax in (ax_z, zoom):
        ax.plot(np.cos(t), np.sin(t), "k:", lw=0.6)
        for r in done:
            ax.plot(r.poles.real, r.poles.imag, "x", color=colour[r.zdot_m_per_s], ms=4)
        for d in done[0].matched or []:
            ax.plot(d["designed_z"].real, d["designed_z"].imag, "ko", mfc="none", ms=7)
    for r in done:
        near += [z for z in r.poles if abs(z - 1.0) < 0.12]
    near += [d["designed_z"] for d in done[0].matched or [] if abs(d["designed_z"] - 1.0) < 0.12]
    if near:
        re = [z.real for z in near]
        im = [abs(z.imag) for z in near]
        half = max(1.2 * max(1.0 - min(re), max(im)), 2e-3)
        zoom.set_xlim(1.0 - 1.1 * half, 1.0 + 0.1 * half)
        zoom.set_ylim(-0.6 * half, 0.6 * half)
        zoom.set_title("near z = 1", fontsize=7)
        zoom.tick_params(labelsize=6)
        zoom.grid(True, alpha=0.3)
        ax_z.indicate_inset_zoom(zoom, edgecolor="0.4")
    else:
        zoom.set_visible(False)
    ax_z.plot([], [], "ko", mfc="none", label="designed: z = exp(p·Ts) (eq. 27, 33)")
    ax_z.plot([], [], "kx", label="closed loop, coloured by the point's velocity")
    _legend_colours(ax_z, colour, fontsize=7, loc="lower left")
    ax_z.set_xlim(0.4, 1.05)
    ax_z.set_ylim(-0.35, 0.35)
    ax_z.set_aspect("equal")
    ax_z.grid(True, alpha=0.3)
    ax_z.set_xlabel("Re z")
    ax_z.set_ylabel("Im z")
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
    """Bode, Nyquist and pole-zero PNGs of every analysed point, and the Bode plot's data.

    Parameters
    ----------
    results : list of OperatingResult
        The analysed points.
    out : Path
        Directory of the PNGs.
    title : str
        What the figures' titles name.
    names : tuple of str
        The PNGs to draw (of :data:`PLOT_NAMES`; two processes may share them). With
        ``bode.png``, its data are written as ``bode.csv`` (:func:`bode_table`).

    Returns
    -------
    list of Path
        The files written.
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
        table = bode_table(done, omega) if name == "bode.png" else None
        fig = (
            _bode(done, colour, omega, title, table)
            if table
            else _PLOTS[name](done, colour, omega, title)
        )
        save_png(fig, out / name)
        paths.append(out / name)
        if table is not None:  # the plot's data, computed once for both
            head = "# the data of bode.png (pamgen analyze)\n" + ",".join(table)
            np.savetxt(
                out / BODE_TABLE,
                np.column_stack(list(table.values())),
                fmt="%.9g",
                delimiter=",",
                header=head,
                comments="",
            )
            paths.append(out / BODE_TABLE)
    return paths


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade_label(x: float, _pos: Any = None) -> str:
    """A log axis' tick label: ``10`` and the exponent in superscript digits at a decade."""
    e = math.log10(x) if x > 0 else math.nan
    if not math.isfinite(e) or abs(e - round(e)) > 1e-9:
        return ""
    return "10" + str(round(e)).translate(_SUPERSCRIPT)
