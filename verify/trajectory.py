"""A realistic measurement sequence for whole-step checks, golden vectors and the closed loop.

A controller (the Python reference, or the generated C through :class:`CStepController`) drives
the plant of eq. (15) (RK4, 10 substeps per sample) through a smooth septic move 300 -> 250 mm,
with 1 um encoder quantisation and seeded 200 Pa pressure noise.  The recorded measurements and
references are replayed open-loop through the C step (both implementations see identical
inputs); the same loop closed around the C step is the closed-loop check.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import casadi as ca
import numpy as np

from pamgen.model import signals as sg
from pamgen.model.plant import plant_rhs
from pamgen.model.reference import ReferenceController, StepResult
from pamgen.model.symbols import numeric_view
from pamgen.model.truth.plant import equilibrium_state
from pamgen.verify.tolerances import f32

if TYPE_CHECKING:
    from pamgen.codegen.cbuild import GeneratedController


#: encoder quantisation of the recorded run, m
ENCODER_COUNT_M = 1e-6


class Controller(Protocol):
    """What :func:`record` drives: the reference controller's interface."""

    def init_state(self, meas: np.ndarray, ref: np.ndarray) -> np.ndarray: ...  # noqa: D102

    def step(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray) -> StepResult: ...  # noqa: D102


class CStepController:
    """The generated ``<prefix>_ctrl_init``/``_ctrl_step`` behind the reference's interface.

    Parameters
    ----------
    cc : GeneratedController
        The compiled C.
    prm, gains : numpy.ndarray
        Flat parameter and gain vectors.
    """

    def __init__(self, cc: GeneratedController, prm: np.ndarray, gains: np.ndarray) -> None:
        self.cc, self.prm, self.gains = cc, np.asarray(prm, float), np.asarray(gains, float)

    def init_state(self, meas: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``<prefix>_ctrl_init``."""
        return self.cc.init(self.prm, self.gains, meas, ref)

    def step(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray) -> StepResult:
        """``<prefix>_ctrl_step``."""
        u, st, diag, status = self.cc.step(self.prm, self.gains, state, meas, ref)
        return StepResult(u, st, diag, status)


class RoundedInputs:
    """A reference controller that sees its inputs rounded to float (the float build's view).

    Parameters
    ----------
    rc : ReferenceController
        The controller; its parameters and gains are rounded here.
    """

    def __init__(self, rc: ReferenceController) -> None:
        self.rc = rc
        rc.prm = f32(rc.prm)
        rc.gains = f32(rc.gains)

    def init_state(self, meas: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The reference init at float-rounded inputs."""
        return self.rc.init_state(f32(meas), f32(ref))

    def step(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray) -> StepResult:
        """The reference step at float-rounded inputs."""
        return self.rc.step(state, f32(meas), f32(ref))


@dataclass(frozen=True)
class Trajectory:
    """A recorded run: inputs, outputs and states per sample."""

    meas: np.ndarray  # (n, 2)
    ref: np.ndarray  # (n, 4)
    voltage: np.ndarray  # (n,)
    state: np.ndarray  # (n, 5) after each step
    diag: np.ndarray  # (n, 8)
    status: np.ndarray  # (n,)
    state0: np.ndarray


def septic_move(t: np.ndarray, t0: float, duration: float, z0: float, z1: float) -> np.ndarray:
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


def record(rc: Controller, params: object, n_steps: int = 1500, seed: int = 5) -> Trajectory:
    """Close the loop of ``rc`` around the plant of eq. (15) over the septic move.

    Parameters
    ----------
    rc : Controller
        Reference controller or :class:`CStepController`.
    params : RigParams
        The rig (plant and sample period).
    n_steps : int
        Samples.
    seed : int
        Seed of the pressure noise.

    Returns
    -------
    Trajectory
        The run.
    """
    p = params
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

    xs = equilibrium_state(p, 0.300)[:3]  # at rest, holding the load
    meas = np.zeros((n_steps, 2))
    out_u, out_s, out_d, out_st = (
        np.zeros(n_steps),
        np.zeros((n_steps, len(sg.CONTROLLER_STATE))),
        np.zeros((n_steps, len(sg.DIAG))),
        np.zeros(n_steps, int),
    )
    state = None
    for k in range(n_steps):
        meas[k] = [
            np.round(xs[1] / ENCODER_COUNT_M) * ENCODER_COUNT_M,
            xs[0] + rng.normal(0, 200.0),
        ]
        if state is None:
            state = rc.init_state(meas[k], ref[k])
            state0 = state.copy()
        res = rc.step(state, meas[k], ref[k])
        state = res.state
        out_u[k], out_s[k], out_d[k], out_st[k] = res.voltage_V, res.state, res.diag, res.status
        xs = np.asarray(sample(xs, res.voltage_V), float).ravel()
    return Trajectory(meas, ref, out_u, out_s, out_d, out_st, state0)


def replay(
    rc: ReferenceController,
    traj: Trajectory,
    prm: np.ndarray | None = None,
    gains: np.ndarray | None = None,
    cast: Callable[[object], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Re-run the Python reference on recorded inputs (optionally rounded by ``cast``).

    Returns
    -------
    tuple of numpy.ndarray
        Valve voltages and states per sample.
    """
    cast = cast or (lambda a: np.asarray(a, float))
    if prm is not None:
        rc.prm = cast(prm)
    if gains is not None:
        rc.gains = cast(gains)
    st = rc.init_state(cast(traj.meas[0]), cast(traj.ref[0]))
    u, s = np.zeros(len(traj.meas)), np.zeros((len(traj.meas), len(sg.CONTROLLER_STATE)))
    for k in range(len(traj.meas)):
        res = rc.step(st, cast(traj.meas[k]), cast(traj.ref[k]))
        st = res.state
        u[k], s[k] = res.voltage_V, st
    return u, s
