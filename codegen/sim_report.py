"""Metrics and CSV of closed-loop runs; the paper-style plots are in :mod:`pamgen.sim_plots`."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pamgen.model.signals import STATUS_BITS
from pamgen.sim_plots import DPI, plot_disturbance, plot_tracking  # re-exported: the plots
from pamgen.simulate import COLUMNS, SimResult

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
        w.writerow(COLUMNS)
        for row in res.data:
            w.writerow([f"{v:.9g}" for v in row])


__all__ = ["DPI", "metrics", "plot_disturbance", "plot_tracking", "write_csv"]
