"""Metrics, CSV and paper-style plots of closed-loop runs."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pamgen.model.signals import STATUS_BITS
from pamgen.simulate import SimResult

SATURATED_BIT = dict((n, b) for n, b, _ in STATUS_BITS)["VALVE_SATURATED"]
#: the static error is taken over this final window, s
STATIC_WINDOW_S = 1.0


def metrics(res: SimResult, sample_period_s: float, duration_s: float) -> dict[str, float]:
    """Tracking metrics of one run (errors from the true position).

    Parameters
    ----------
    res : SimResult
        The run.
    sample_period_s : float
        Control period, s.
    duration_s : float
        Simulated time, s.

    Returns
    -------
    dict
        ``max_dynamic_error_m`` (max |e| while the reference moves; over the whole run when it
        never moves), ``static_error_m`` (max |e| over the last second), ``rms_error_m``,
        ``max_error_m``, ``fdis_final_N``, ``valve_saturated_fraction``, ``fault_steps``,
        ``realtime_factor`` (simulated over wall time of the loop).
    """
    e = res.col("z_m") - res.col("z_ref_m")
    moving = res.col("zdot_ref_m_per_s") != 0.0
    n_static = int(round(STATIC_WINDOW_S / sample_period_s))
    status = res.col("status").astype(int)
    return {
        "max_dynamic_error_m": float(np.max(np.abs(e[moving] if moving.any() else e))),
        "static_error_m": float(np.max(np.abs(e[-n_static:]))),
        "rms_error_m": float(np.sqrt(np.mean(e**2))),
        "max_error_m": float(np.max(np.abs(e))),
        "fdis_final_N": float(res.col("dist_est_N")[-1]),
        "valve_saturated_fraction": float(np.mean((status & SATURATED_BIT) != 0)),
        "fault_steps": int(np.sum(status >= 4)),
        "realtime_factor": float(duration_s / max(res.wall_time_s, 1e-9)),
    }


def write_csv(res: SimResult, path: Path) -> None:
    """All recorded signals, one row per sample, header with units in the names."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(res.columns)
        for row in res.data:
            w.writerow([f"{v:.9g}" for v in row])


def _axes(n: int, title: str):  # noqa: ANN202 - matplotlib types
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(n, 1, figsize=(7.0, 2.3 * n), sharex=True)
    fig.suptitle(title)
    return fig, ax


def plot_tracking(res: SimResult, path: Path, title: str, p0_Pa: float) -> None:
    """Paper Fig. 5 layout: desired and actual position, tracking error, relative pressure."""
    fig, ax = _axes(3, title)
    t = res.col("t_s")
    ax[0].plot(t, res.col("z_ref_m") * 1e3, "--", label="desired $z_d$")
    ax[0].plot(t, res.col("z_m") * 1e3, label="actual $z$")
    ax[0].set_ylabel("position [mm]")
    ax[0].legend(loc="best")
    ax[1].plot(t, (res.col("z_m") - res.col("z_ref_m")) * 1e3)
    ax[1].set_ylabel("error $z - z_d$ [mm]")
    ax[2].plot(t, (res.col("p_Pa") - p0_Pa) * 1e-5)
    ax[2].set_ylabel("rel. pressure [bar]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_disturbance(off: SimResult, on: SimResult, path: Path, title: str) -> None:
    """Paper Fig. 6 layout: position with control off, on, and the estimated disturbance."""
    fig, ax = _axes(3, title)
    for a, res, label in ((ax[0], off, "control off"), (ax[1], on, "control on")):
        a.plot(res.col("t_s"), res.col("z_ref_m") * 1e3, "--", label="desired")
        a.plot(res.col("t_s"), res.col("z_m") * 1e3, label=label)
        a.set_ylabel("position [mm]")
        a.legend(loc="best")
    ax[2].plot(on.col("t_s"), on.col("dist_est_N"))
    ax[2].set_ylabel(r"$\hat F_{dis}$ [N]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
