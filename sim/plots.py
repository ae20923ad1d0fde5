"""Paper-style plots of closed-loop runs (``pamgen simulate``, ``pamgen reidentify``).

Every figure: one column of panels on shared time axes, the title wrapped to the figure's
width, :data:`DPI` dots per inch, and a panel with the valve voltage (the control input).
The tracking error is drawn in micrometres (at the paper's scale the desired and the actual
position lie on top of each other), in millimetres where it exceeds a millimetre.  Labels are
plain text (``z_d``, not ``$z_d$``): the first
mathtext label builds Matplotlib's TeX parser, about 0.2 s of every command that draws.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.sim.result import SimResult

#: resolution of every saved figure, dots per inch
DPI = 150
#: zlib level of the saved PNG files (0-9)
PNG_COMPRESS_LEVEL = 3
#: characters per title line (the figure is 7 in wide)
TITLE_WIDTH = 88


def _figure(n: int, title: str) -> tuple[Any, Any, Any]:
    # a bare Figure on an Agg canvas: no pyplot (its backend selection and global figure
    # registry cost import time, and its figures need closing)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    # deferred: importing it at the top would load Matplotlib with this module
    from matplotlib.figure import Figure

    height = 1.9 * n + 0.6
    text = textwrap.fill(title, TITLE_WIDTH)
    lines = text.count("\n") + 1
    fig = Figure(figsize=(7.0, height))
    FigureCanvasAgg(fig)  # attaches itself: draw() and the renderer without pyplot
    ax = fig.subplots(n, 1, sharex=True)
    fig.suptitle(text, fontsize=10, y=1.0 - 0.08 / height, va="top")
    # fixed margins in inches (a constrained layout measures every text: half the figure's
    # cost); room for the wrapped title, the y labels and the shared time axis
    fig.subplots_adjust(
        left=0.85 / 7.0,
        right=1.0 - 0.15 / 7.0,
        top=1.0 - (0.2 + 0.18 * lines) / height,
        bottom=0.5 / height,
        hspace=0.12,
    )
    return fig, ax, None


def _finish(fig: Any, ax: Any, _plt: Any, path: Path, dpi: int) -> None:
    for a in ax:
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("time [s]")
    # zlib level 3 instead of PIL's 6: the same pixels, 17 % more bytes, 30 ms less per figure
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})


#: window of the moving mean drawn over the valve voltage, s (the command's chatter, a few
#: tenths of a volt from sample to sample, hides its course)
VALVE_MEAN_WINDOW_S = 0.02


def moving_mean(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving mean of ``x`` over ``window_s`` seconds (shorter at the ends)."""
    dt = float(np.median(np.diff(t))) if t.size > 1 else window_s
    n = max(1, int(round(window_s / dt)))
    kernel = np.ones(n)
    return np.convolve(x, kernel, "same") / np.convolve(np.ones_like(x), kernel, "same")


def _valve_panel(a: Any, res: SimResult, label: str = "") -> None:
    t, u = res.col("t_s"), res.col("valve_V")
    a.plot(t, u, lw=0.4, color="0.7", label="per sample")
    mean_ms = VALVE_MEAN_WINDOW_S * 1e3
    a.plot(t, moving_mean(t, u, VALVE_MEAN_WINDOW_S), lw=1.0, label=f"{mean_ms:.0f} ms mean")
    a.set_ylabel(f"valve U [V]{chr(10) + label if label else ''}")
    a.legend(loc="upper right", fontsize=7)


#: errors up to this are drawn in micrometres, larger ones in millimetres, m
MICROMETRE_ERRORS_UP_TO_M = 1.0e-3


def error_unit(err_m: np.ndarray) -> tuple[float, str]:
    """Scale and unit of a tracking-error axis: µm up to 1 mm of error, else mm."""
    finite = err_m[np.isfinite(err_m)]
    big = finite.size and float(np.max(np.abs(finite))) > MICROMETRE_ERRORS_UP_TO_M
    return (1e3, "mm") if big else (1e6, "µm")


def plot_tracking(res: SimResult, path: Path, title: str, p0_Pa: float, dpi: int = DPI) -> None:
    """Paper Fig. 5 layout plus the control input.

    Panels: desired and actual position [mm], tracking error z - z_d (µm, or mm where it exceeds
    1 mm: a robustness campaign's worst plant), relative pressure [bar], valve voltage [V].

    Parameters
    ----------
    res : SimResult
        The run.
    path : Path
        PNG to write.
    title : str
        Figure title (wrapped).
    p0_Pa : float
        Ambient pressure, Pa (the pressure panel is relative to it).
    dpi : int
        Resolution.
    """
    fig, ax, plt = _figure(4, title)
    t = res.col("t_s")
    ax[0].plot(t, res.col("z_ref_m") * 1e3, "--", label="desired z_d")
    ax[0].plot(t, res.col("z_m") * 1e3, lw=1.0, label="actual z")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="best")
    err = res.col("z_m") - res.col("z_ref_m")
    scale, unit = error_unit(err)
    ax[1].plot(t, err * scale, lw=0.8)
    ax[1].axhline(0.0, color="k", lw=0.5)
    ax[1].set_ylabel(f"error z − z_d [{unit}]")
    ax[2].plot(t, (res.col("p_Pa") - p0_Pa) * 1e-5)
    ax[2].set_ylabel("rel. pressure [bar]")
    _valve_panel(ax[3], res)
    _finish(fig, ax, plt, path, dpi)


#: the two runs of the paper's Fig. 6: "control off" is the outer loop off (the inner force loop
#: holds the static compensation F_com), "control on" the whole cascade
RUN_LABELS = {
    "off": "outer loop off (force loop holds F_com)",
    "on": "outer loop on (whole cascade)",
}


def plot_disturbance(
    off: SimResult,
    on: SimResult,
    path: Path,
    title: str,
    dpi: int = DPI,
    true_dis_N: float | None = None,
) -> None:
    """Paper Fig. 6 layout plus the control input of each run.

    Panels: position with the outer loop off [mm], with it on [mm], the disturbance force
    estimated in the run with the outer loop on [N] (with the true one where it is known), the
    valve voltage of each run [V] (per sample and its moving mean).

    Parameters
    ----------
    off, on : SimResult
        The runs without and with the outer loop.
    path : Path
        PNG to write.
    title : str
        Figure title (wrapped).
    dpi : int
        Resolution.
    true_dis_N : float, optional
        The true disturbance force after the load step (``-delta_m g``), N; drawn as a line.
    """
    fig, ax, plt = _figure(5, title)
    for a, res, run in ((ax[0], off, "off"), (ax[1], on, "on")):
        a.plot(res.col("t_s"), res.col("z_ref_m") * 1e3, "--", label="desired z_d")
        a.plot(res.col("t_s"), res.col("z_m") * 1e3, label=RUN_LABELS[run])
        a.set_ylabel("position [mm]")
        a.legend(loc="best", fontsize=8)
    ax[2].plot(on.col("t_s"), on.col("dist_est_N"), label="estimated, outer loop on")
    if true_dis_N is not None:
        ax[2].axhline(true_dis_N, color="k", ls=":", lw=1.0, label=f"true {true_dis_N:.1f} N")
    ax[2].set_ylabel("F_dis [N]")
    ax[2].legend(loc="best", fontsize=8)
    _valve_panel(ax[3], off, "loop off")
    _valve_panel(ax[4], on, "loop on")
    _finish(fig, ax, plt, path, dpi)
