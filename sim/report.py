"""Metrics and CSV of closed-loop runs; the paper-style plots are in :mod:`pamgen.sim.plots`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pamgen.model.signals import FAULT_MASK, STATUS_BITS, SUPERVISION_MASK, status_bit
from pamgen.sim.csv_text import format_rows
from pamgen.sim.plots import DPI, plot_disturbance, plot_tracking  # re-exported: the plots
from pamgen.sim.result import SimResult

SATURATED_BIT = dict((n, b) for n, b, _ in STATUS_BITS)["VALVE_SATURATED"]
#: an alarm of the sensor supervision: a supervision bit, or a sample replaced by its prediction
ALARM_MASK = SUPERVISION_MASK | status_bit("Z_IMPLAUSIBLE") | status_bit("P_IMPLAUSIBLE")
#: the static error is taken over this final window, s
STATIC_WINDOW_S = 1.0
#: a run whose static error exceeds this did not settle, m
SETTLED_STATIC_M = 1.0e-3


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
        ``max_error_m`` (whole run: max |e| before, during and after the move),
        ``max_dynamic_error_m`` (max |e| while the reference moves; the whole run when it
        never moves), ``static_error_m`` (max |e| over the last :data:`STATIC_WINDOW_S`),
        ``rms_error_m``, ``fdis_final_N``, ``valve_saturated_fraction``, ``fault_steps``,
        ``alarm_steps`` (samples with an :data:`ALARM_MASK` bit),
        ``diverged`` (1 if the plant left its physical domain or a value is not finite, else
        0), ``settled`` (1 if the static error is within :data:`SETTLED_STATIC_M`, else 0),
        ``realtime_factor`` (simulated over wall time of the loop).
    """
    e = res.col("z_m") - res.col("z_ref_m")
    moving = res.col("zdot_ref_m_per_s") != 0.0
    n_static = int(round(STATIC_WINDOW_S / sample_period_s))
    status = res.col("status").astype(int)
    expected = int(round(duration_s / sample_period_s))
    static = float(np.max(np.abs(e[-n_static:]))) if e.size else math.inf
    finite = bool(np.all(np.isfinite(res.data)))
    diverged = res.plant_status != 0 or len(e) < expected or not finite
    return {
        "max_error_m": float(np.max(np.abs(e))) if e.size else math.inf,
        "max_dynamic_error_m": float(np.max(np.abs(e[moving] if moving.any() else e)))
        if e.size
        else math.inf,
        "static_error_m": static,
        "rms_error_m": float(np.sqrt(np.mean(e**2))) if e.size else math.inf,
        "fdis_final_N": float(res.col("dist_est_N")[-1]) if e.size else math.nan,
        "valve_saturated_fraction": float(np.mean((status & SATURATED_BIT) != 0)),
        "fault_steps": int(np.sum((status & FAULT_MASK) != 0)),
        "alarm_steps": int(np.sum((status & ALARM_MASK) != 0)),
        "diverged": int(diverged),
        "settled": int(not diverged and static <= SETTLED_STATIC_M),
        "realtime_factor": float(duration_s / max(res.wall_time_s, 1e-9)),
    }


#: metrics summarised over noise seeds (median and max)
SEED_KEYS: tuple[str, ...] = (
    "max_error_m",
    "max_dynamic_error_m",
    "static_error_m",
    "rms_error_m",
    "fdis_final_N",
)


def median(v: np.ndarray) -> float:
    """The median of a 1-D array, as :func:`numpy.median` computes it (NaN if any is NaN).

    :func:`numpy.median` imports :mod:`numpy.ma` on its first call (60 ms of ``pamgen
    simulate``); this sorts instead: the middle value, or the mean of the two middle values.
    """
    s = np.sort(np.asarray(v, float).ravel())
    if s.size == 0 or np.isnan(s[-1]):  # np.sort puts NaNs last
        return math.nan
    n = s.size
    return float(s[n // 2]) if n % 2 else float((s[n // 2 - 1] + s[n // 2]) / 2.0)


def seed_summary(runs: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Median and max of :data:`SEED_KEYS` over runs that differ only in the noise seed.

    Parameters
    ----------
    runs : list of dict
        :func:`metrics` of each run.

    Returns
    -------
    dict
        ``{"median": {...}, "max": {...}}`` (for ``fdis_final_N`` "max" is the largest
        magnitude, sign kept), plus the counts ``diverged``, ``unsettled`` and ``alarmed``
        (runs with a supervision alarm) in both.
    """
    med: dict[str, float] = {}
    mx: dict[str, float] = {}
    for k in SEED_KEYS:
        v = np.array([r[k] for r in runs], float)
        med[k] = median(v)
        mx[k] = float(v[np.argmax(np.abs(v))]) if k == "fdis_final_N" else float(np.max(v))
    n_div = sum(int(r["diverged"]) for r in runs)
    n_uns = sum(1 - int(r["settled"]) for r in runs)
    n_alarm = sum(int(r["alarm_steps"] > 0) for r in runs)
    med["diverged"] = mx["diverged"] = n_div
    med["unsettled"] = mx["unsettled"] = n_uns
    med["alarmed"] = mx["alarmed"] = n_alarm
    return {"median": med, "max": mx}


def write_csv(res: SimResult, path: Path) -> None:
    """All recorded signals, one row per sample, header with units in the names.

    The format of :mod:`csv`'s default dialect (comma, CRLF), each value as ``%.9g``; the rows
    are formatted in C (:func:`pamgen.sim.csv_text.format_rows`, the same bytes as Python's
    ``%`` formatting, ~7 times faster).
    """
    path.write_bytes((",".join(res.columns) + "\r\n").encode("ascii") + format_rows(res.data))


__all__ = ["DPI", "metrics", "plot_disturbance", "plot_tracking", "seed_summary", "write_csv"]
