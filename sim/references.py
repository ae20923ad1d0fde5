"""Reference signals for closed-loop runs besides planned moves (REF layout: z and its derivatives).

A planner's move (:mod:`pamgen.model.trajectory`) is what the rig is meant to follow; these are
the references one tests a governor and a loop with: what a user's own generator might send.
"""

from __future__ import annotations

import numpy as np


def sine_reference(
    n: int,
    center: float,
    amp: float,
    freq: float,
    t0: float = 0.5,
    phase: float = 0.0,
    *,
    ts: float,
) -> np.ndarray:
    """A sine from ``t0`` on, with consistent velocity, acceleration and jerk.

    ``z = center + amp (sin(w t + phase) - sin(phase))`` for ``t >= t0`` (``t`` counted from
    ``t0``), ``z = center`` before: the velocity jumps at ``t0``; a phase shifts the swing off
    ``center``.

    Parameters
    ----------
    n : int
        Number of samples.
    center : float
        Position at ``t0``, m.
    amp : float
        Amplitude, m.
    freq : float
        Frequency, Hz.
    t0 : float
        Start of the sine, s.
    phase : float
        Phase at ``t0``, rad.
    ts : float
        Sample period, s.

    Returns
    -------
    numpy.ndarray
        ``(n, 4)``: position (m), velocity (m/s), acceleration (m/s^2), jerk (m/s^3).
    """
    t = np.maximum(np.arange(n) * ts - t0, 0.0)
    on = (np.arange(n) * ts >= t0).astype(float)
    w = 2.0 * np.pi * freq
    ph = w * t + phase
    return np.column_stack(
        [
            center + on * amp * (np.sin(ph) - np.sin(phase)),
            on * amp * w * np.cos(ph),
            -on * amp * w * w * np.sin(ph),
            -on * amp * w**3 * np.cos(ph),
        ]
    )
