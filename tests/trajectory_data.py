"""A realistic measurement sequence for whole-step SIL checks and golden vectors.

The Python reference controller drives the plant of eq. (15) (RK4, 10 substeps per sample)
through a smooth septic move 300 -> 250 mm and back part-way, with 1 um encoder quantisation
and seeded 200 Pa pressure noise.  The recorded measurements and references are then replayed
open-loop through the C step, so both implementations see identical inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from pamgen.model import signals as sg
from pamgen.model.plant import plant_rhs
from pamgen.model.reference import ReferenceController
from pamgen.model.symbols import numeric_view


@dataclass(frozen=True)
class Trajectory:
    meas: np.ndarray  # (n, 2)
    ref: np.ndarray  # (n, 4)
    voltage: np.ndarray  # (n,)
    state: np.ndarray  # (n, 5) after each step
    diag: np.ndarray  # (n, 8)
    status: np.ndarray  # (n,)
    state0: np.ndarray


def septic_move(t, t0, duration, z0, z1):
    """Rest-to-rest polynomial move with continuous jerk: position and 3 derivatives."""
    tau = np.clip((t - t0) / duration, 0.0, 1.0)
    c = np.array([0, 0, 0, 0, 35, -84, 70, -20], float)
    out = []
    for k in range(4):
        ck = np.polynomial.polynomial.polyder(c, k) if k else c
        out.append(np.polynomial.polynomial.polyval(tau, ck) / duration**k)
    d = z1 - z0
    inside = (t > t0) & (t < t0 + duration)
    return np.array(
        [z0 + d * out[0], d * out[1] * inside, d * out[2] * inside, d * out[3] * inside]
    )


def record(rc: ReferenceController, n_steps: int = 1500, seed: int = 5) -> Trajectory:
    p = rc.params
    Ts = p.controller.sample_period_s
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u")
    f = ca.Function("f", [x, u], [plant_rhs(x, u, numeric_view(p))])
    # one CasADi call per sample: 10 classical RK4 substeps of h, inlined (the Python <-> CasADi
    # crossing, not the arithmetic, is what a call costs)
    h = Ts / 10
    xk = x
    for _ in range(10):
        k1 = f(xk, u)
        k2 = f(xk + h / 2 * k1, u)
        k3 = f(xk + h / 2 * k2, u)
        k4 = f(xk + h * k3, u)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    sample = ca.Function("sample", [x, u], [xk])
    t = np.arange(n_steps) * Ts
    ref = septic_move(t, 0.1, 0.8, 0.300, 0.250).T
    rng = np.random.default_rng(seed)
    from pamgen.model.truth_plant import equilibrium_state

    xs = equilibrium_state(p, 0.300)[:3]  # at rest, holding the load
    meas = np.zeros((n_steps, 2))
    out_u, out_s, out_d, out_st = (
        np.zeros(n_steps),
        np.zeros((n_steps, len(sg.STATE))),
        np.zeros((n_steps, len(sg.DIAG))),
        np.zeros(n_steps, int),
    )
    state = None
    for k in range(n_steps):
        meas[k] = [np.round(xs[1] / 1e-6) * 1e-6, xs[0] + rng.normal(0, 200.0)]
        if state is None:
            state = rc.init_state(meas[k], ref[k])
            state0 = state.copy()
        res = rc.step(state, meas[k], ref[k])
        state = res.state
        out_u[k], out_s[k], out_d[k], out_st[k] = res.voltage_V, res.state, res.diag, res.status
        xs = np.asarray(sample(xs, res.voltage_V), float).ravel()
    return Trajectory(meas, ref, out_u, out_s, out_d, out_st, state0)


def replay(rc: ReferenceController, traj: Trajectory, prm=None, gains=None, cast=None):
    """Re-run the Python reference on recorded inputs (optionally rounded by ``cast``)."""
    cast = cast or (lambda a: np.asarray(a, float))
    if prm is not None:
        rc.prm = cast(prm)
    if gains is not None:
        rc.gains = cast(gains)
    st = rc.init_state(cast(traj.meas[0]), cast(traj.ref[0]))
    u, s = np.zeros(len(traj.meas)), np.zeros((len(traj.meas), len(sg.STATE)))
    for k in range(len(traj.meas)):
        res = rc.step(st, cast(traj.meas[k]), cast(traj.ref[k]))
        st = res.state
        u[k], s[k] = res.voltage_V, st
    return u, s
