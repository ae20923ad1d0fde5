"""Seeded planner cases, Ruckig's answers for them, and exact peaks of a plan (test support)."""

from __future__ import annotations

from functools import cache

import numpy as np

from pamgen.model import trajectory as tj
from pamgen.verify.kernels_traj import planner_cases

N_CASES = 10_000
SEG = ["t", "z", "v", "a", "j"]


def plans(x: np.ndarray) -> np.ndarray:
    """``traj_replan`` on every row at once (CasADi map), one plan per row."""
    n = len(x)
    now = np.vstack([x[:, 0], x[:, 1], x[:, 2], np.zeros(n)])
    f = tj.build_traj_replan().map(n)
    return np.asarray(f(now, *(x[:, i][None, :] for i in range(3, 7)))).T


def segments(p: np.ndarray) -> dict[str, np.ndarray]:
    """Per-segment arrays (n, N_SEG): start t, z, v, a, jerk and duration ``d``."""
    out = {f: p[:, [tj._IDX[f"s{k}_{f}"] for k in range(tj.N_SEG)]] for f in SEG}
    ends = np.column_stack([out["t"][:, 1:], p[:, tj._IDX["T_total"]]])
    out["d"] = ends - out["t"]
    return out


def end_states(p: np.ndarray) -> np.ndarray:
    """State ``(z, v, a)`` at the end of every segment, integrated exactly: (n, N_SEG, 3)."""
    s = segments(p)
    d, z, v, a, j = s["d"], s["z"], s["v"], s["a"], s["j"]
    return np.stack(
        [z + d * (v + d * (a / 2 + d * j / 6)), v + d * (a + d * j / 2), a + d * j], axis=-1
    )


def peaks(p: np.ndarray, first: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact max |v|, |a|, |jerk| over segments ``first..`` (velocity extrema where a = 0)."""
    s = segments(p)
    d, v, a, j = s["d"][:, first:], s["v"][:, first:], s["a"][:, first:], s["j"][:, first:]
    e = end_states(p)[:, first:]
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(j != 0.0, -a / j, -1.0)
    inner = (tau > 0) & (tau < d)
    v_in = np.where(inner, v + tau * (a + tau * j / 2), 0.0)
    live = d > 0
    vmax = np.max(np.where(live, np.maximum.reduce([abs(v), abs(e[..., 1]), abs(v_in)]), 0), 1)
    amax = np.max(np.where(live, np.maximum(abs(a), abs(e[..., 2])), 0), 1)
    jmax = np.max(np.where(live, abs(j), 0), 1)
    return vmax, amax, jmax


@cache
def ruckig_reference(seed: int, n: int, moving: bool) -> tuple[np.ndarray, np.ndarray]:
    """Ruckig's duration and state after its brake for each case (ruckig: test-only)."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    x = planner_cases(seed, n, moving)
    otg, inp, tr = Ruckig(1), InputParameter(1), Trajectory(1)
    dur = np.full(n, np.nan)
    brake_t = np.zeros(n)
    for i, (z0, v0, a0, z1, vm, am, jm) in enumerate(x):
        inp.current_position, inp.current_velocity = [z0], [v0]
        inp.current_acceleration, inp.target_position = [a0], [z1]
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vm], [am], [jm]
        if otg.calculate(inp, tr) in (Result.Working, Result.Finished):
            dur[i] = tr.duration
            prof = tr.profiles[0][0]
            brake_t[i] = float(sum(prof.brake.t))
    return dur, brake_t
