"""Golden vectors: the Python reference's inputs and expected outputs of the whole step.

Two parts, both for the rig's default parameters and gains (``<prefix>_default_params`` and
``_gains``):

- **trajectory**: ``init`` + ``step`` over the recorded closed-loop run
  (:mod:`pamgen.verify.trajectory`), the state carried from sample to sample;
- **cases**: single steps from a recorded state with non-finite and out-of-range inputs (NaN,
  +-Inf, +-3e38, 1e31 and values outside the operating range in every measurement and
  reference entry), a NaN or infinite entry in the state (re-initialised, ``STATE_RESET``), and
  ``init`` from a NaN/Inf measurement.  A build that drops the NaN tests (``-ffast-math``)
  fails these.

Tolerances per precision (docs/verification.md): double ``1e-12 |e| + 1e-12 scale``; float the
trajectory tolerance (:func:`pamgen.verify.tolerances.float_trajectory_tolerance`) on the
trajectory (for the valve voltage per sample, through the dead-zone crossing:
:func:`valve_tolerance_float`) and the pointwise
:func:`~pamgen.verify.tolerances.float_tolerance` on the cases, at the float rounding and both
float neighbours of every input.
Status words must match exactly.

One format carries them to C: the header of :mod:`pamgen.verify.vectors_c` (``pamgen vectors``),
checked by its portable runner on the host (the tests), on the Cortex-M4F under QEMU
(:mod:`pamgen.verify.pil`: ``pamgen verify --pil``, ``make pil``) and on a user's own target;
the SIL checks (:mod:`pamgen.verify.steps`) run the same vectors through ctypes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.parameters import RigParams
from pamgen.model.reference import ReferenceController
from pamgen.model.valve_inverse import crossing_inverse, crossing_of
from pamgen.verify.tolerances import (
    EPS_F,
    REL_D,
    double_tolerance,
    f32,
    f32_neighbours,
    float_tolerance,
    float_trajectory_tolerance,
    scale_of,
)
from pamgen.verify.trajectory import RoundedInputs, Trajectory, record, replay

#: output columns of a step record: the valve voltage, then the state fields
COLUMNS = ("valve_V", *(s.name for s in sg.CONTROLLER_STATE))
#: input columns: the measurement, then the reference
INPUTS = (*(f"meas.{s.name}" for s in sg.MEAS), *(f"ref.{s.name}" for s in sg.REF))
#: the bad values of the cases (finite in float: 3e38 < FLT_MAX, 1e31 above the 1e30 bound)
BAD_VALUES = (np.nan, np.inf, -np.inf, 3e38, -3e38, 1e31, -1e31, -5.0, 0.0, 10.0)
#: sample of the recorded run whose state starts the cases (mid-move)
CASE_SAMPLE = 500


class Oracle:
    """The Python reference for one rig: controller, recorded run, float-rounded replays.

    Parameters
    ----------
    params : RigParams
        The rig.
    """

    def __init__(self, params: RigParams) -> None:
        self.params = params
        self.rc = ReferenceController(params)
        self.prm = self.rc.prm
        self.gains = self.rc.gains

    def fresh(self) -> ReferenceController:
        """A new reference controller sharing the built kernels."""
        return ReferenceController(self.params, self.gains, self.rc.kernels)

    @cached_property
    def trajectory(self) -> Trajectory:
        """The recorded closed-loop run of the reference (1500 samples)."""
        return record(self.fresh(), self.params)

    @cached_property
    def float_replay(self) -> tuple[np.ndarray, np.ndarray]:
        """The reference replayed on the recorded inputs rounded to float."""
        rc = self.fresh()
        return replay(rc, self.trajectory, prm=rc.prm, gains=rc.gains, cast=f32)

    @cached_property
    def float_closed_loop(self) -> Trajectory:
        """The closed loop of the reference seeing float-rounded inputs."""
        return record(RoundedInputs(self.fresh()), self.params)

    @cached_property
    def golden(self) -> GoldenVectors:
        """The golden vectors of this rig."""
        return golden_vectors(self)


@dataclass(frozen=True)
class GoldenVectors:
    """Inputs, expected outputs and tolerances of the whole step (module docstring).

    Arrays: ``*_in`` rows are :data:`INPUTS` (6 values); outputs are :data:`COLUMNS`
    (valve voltage and state); tolerances ``|c - e| <= rel |e| + abs``.
    """

    init_in: np.ndarray  # (6,)
    init_state: np.ndarray  # (n_state,)
    steps_in: np.ndarray  # (n, 6)
    steps_out: np.ndarray  # (n, 1 + n_state)
    steps_status: np.ndarray  # (n,) int
    tol_rel_double: float
    tol_abs_double: np.ndarray  # (1 + n_state,)
    tol_abs_float: np.ndarray  # (1 + n_state,); valve_V: the largest of steps_valve_tol_float
    steps_valve_tol_float: np.ndarray  # (n,) float tolerance of each step's valve voltage
    case_state: np.ndarray  # (m, n_state) state before the step
    case_in: np.ndarray  # (m, 6)
    case_out: np.ndarray  # (m, 1 + n_state)
    case_status: np.ndarray  # (m,) int
    case_tol_double: np.ndarray  # (m, 1 + n_state) absolute
    case_tol_float: np.ndarray  # (m, 1 + n_state) absolute
    init_case_in: np.ndarray  # (k, 6)
    init_case_state: np.ndarray  # (k, n_state)
    init_case_tol_double: np.ndarray  # (k, n_state)
    init_case_tol_float: np.ndarray  # (k, n_state)
    what: tuple[str, ...]  # (m,) description of each case
    init_what: tuple[str, ...]  # (k,)

    @property
    def n_records(self) -> int:
        """Records a runner checks: the init, every step, every case, every init case."""
        return 1 + len(self.steps_in) + len(self.case_in) + len(self.init_case_in)


def _case_inputs(tr: Trajectory) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """State, inputs and descriptions of the single-step cases."""
    st0 = tr.state[CASE_SAMPLE]
    good = np.concatenate([tr.meas[CASE_SAMPLE + 1], tr.ref[CASE_SAMPLE + 1]])
    states, inputs, what = [], [], []
    for j, name in enumerate(INPUTS):
        for bad in BAD_VALUES:
            x = good.copy()
            x[j] = bad
            states.append(st0)
            inputs.append(x)
            what.append(f"{name} = {bad!r}")
    x = good.copy()
    x[:2] = np.nan
    states.append(st0)
    inputs.append(x)
    what.append("every measurement NaN")
    for i, s in enumerate(sg.CONTROLLER_STATE):
        for bad in (np.nan, np.inf):
            st = np.array(st0, float)
            st[i] = bad
            states.append(st)
            inputs.append(good)
            what.append(f"state.{s.name} = {bad!r}")
    return np.array(states), np.array(inputs), what


def _run_cases(rc: ReferenceController, states: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    out = []
    for st, x in zip(states, inputs, strict=True):
        res = rc.step(st, x[:2], x[2:])
        out.append([res.voltage_V, *res.state, res.status])
    return np.array(out)


def _init_case_inputs(tr: Trajectory) -> tuple[np.ndarray, list[str]]:
    good = np.concatenate([tr.meas[0], tr.ref[0]])
    rows, what = [], []
    for j in range(2):
        for bad in (np.nan, np.inf):
            x = good.copy()
            x[j] = bad
            rows.append(x)
            what.append(f"init with {INPUTS[j]} = {bad!r}")
    return np.array(rows), what


def _init_floor(params: RigParams, n: int) -> np.ndarray:
    """Float floor of the state columns whose error is set by another quantity's scale.

    * ``rho_force`` cancels two ~m g terms at an init (``(p - p0) A(z) - m g - H4 zdot_d``):
      64 roundings of the weight;
    * the pressure allowance and the rate envelope are made of the predicted step
      ``|p_next - p_used|``, a difference of two pressures each rounded at the pressure's
      scale (the supply pressure bounds both), not at the step's: 8 unit roundoffs of it,
      times ``supervision.flow_uncertainty`` in the allowance and per sample period in the
      envelope (``model.supervision.pressure_allowance_next``; the SIL's
      :func:`pamgen.verify.kernels.update_tolerance` has the same rule).
    """
    floor = np.zeros(n)
    floor[sg.index(sg.CONTROLLER_STATE, "rho_force_N")] = (
        64 * EPS_F * params.load.mass_kg * params.load.gravity_m_per_s2
    )
    step = 8 * EPS_F * params.gas.supply_pressure_Pa
    floor[sg.index(sg.CONTROLLER_STATE, "p_allow_Pa")] = params.supervision.flow_uncertainty * step
    floor[sg.index(sg.CONTROLLER_STATE, "p_rate_env_Pa_per_s")] = (
        step / params.controller.sample_period_s
    )
    return floor


def valve_tolerance_float(params: RigParams, u: np.ndarray, u_q: np.ndarray) -> np.ndarray:
    """Float tolerance of each sample's valve voltage, carried through the dead-zone crossing.

    Parameters
    ----------
    params : RigParams
        The rig (its dead zone and crossing).
    u, u_q : numpy.ndarray
        The reference's valve voltages along a trajectory, and the same replayed at
        float-rounded inputs, V.

    Returns
    -------
    numpy.ndarray
        Tolerance per sample, V.

    Notes
    -----
    The command is U = X(E) (:func:`pamgen.model.valve_inverse.crossing_voltage`), and X is
    steep inside the dead zone (w / e0 = 150 V/V on the reference rig), where no flow follows
    either voltage.  So the trajectory rule is applied to E = X^-1(U), which is smooth, and
    each sample's tolerance is the image of [E - tol_E, E + tol_E] under X: the moving samples
    keep the tight tolerance, the samples inside the dead zone get the crossing's slope.
    """
    e, e_q = crossing_inverse(u, params), crossing_inverse(u_q, params)
    tol_e = float(float_trajectory_tolerance(e[:, None], e_q[:, None])[0, 0])
    reach = np.maximum(crossing_of(e + tol_e, params) - u, u - crossing_of(e - tol_e, params))
    return reach + 64.0 * EPS_F * float(scale_of(u[:, None])[0])


def _trajectory_part(oracle: Oracle) -> dict[str, object]:
    """Init and recorded run with the per-column tolerances and the valve's per step."""
    tr = oracle.trajectory
    expected = np.column_stack([tr.voltage, tr.state])
    uq, sq = oracle.float_replay
    tol_f = float_trajectory_tolerance(expected, np.column_stack([uq, sq]))[0].copy()
    tol_f[1:] = np.maximum(tol_f[1:], _init_floor(oracle.params, len(sg.CONTROLLER_STATE)))
    valve_tol_f = valve_tolerance_float(oracle.params, expected[:, 0], uq)
    tol_f[0] = float(np.max(valve_tol_f))
    return {
        "init_in": np.concatenate([tr.meas[0], tr.ref[0]]),
        "init_state": tr.state0,
        "steps_in": np.column_stack([tr.meas, tr.ref]),
        "steps_out": expected,
        "steps_status": tr.status.astype(int),
        "tol_rel_double": REL_D,
        "tol_abs_double": REL_D * scale_of(expected),
        "tol_abs_float": tol_f,
        "steps_valve_tol_float": valve_tol_f,
    }


def _float_reference(oracle: Oracle) -> ReferenceController:
    """A reference controller whose parameters and gains are rounded to float."""
    rq = oracle.fresh()
    rq.prm, rq.gains = f32(rq.prm), f32(rq.gains)
    return rq


def _case_part(oracle: Oracle, rq: ReferenceController) -> dict[str, object]:
    """The single-step cases, with the float tolerance over the input roundings."""
    states, inputs, what = _case_inputs(oracle.trajectory)
    exact = _run_cases(oracle.fresh(), states, inputs)
    case_out = exact[:, :-1]
    # the float rounding and both neighbours of every input (f32_neighbours)
    lo_s, hi_s = f32_neighbours(states)
    lo_i, hi_i = f32_neighbours(inputs)
    tol_f = np.zeros_like(case_out)
    for st_r, in_r in ((f32(states), f32(inputs)), (lo_s, lo_i), (hi_s, hi_i)):
        with np.errstate(over="ignore", invalid="ignore"):
            pert = _run_cases(rq, st_r, in_r)
        tol_f = np.maximum(tol_f, float_tolerance(case_out, pert[:, :-1]))
    tol_f[:, 1:] = np.maximum(tol_f[:, 1:], _init_floor(oracle.params, len(sg.CONTROLLER_STATE)))
    return {
        "case_state": states,
        "case_in": inputs,
        "case_out": case_out,
        "case_status": exact[:, -1].astype(int),
        "case_tol_double": double_tolerance(case_out),
        "case_tol_float": tol_f,
        "what": tuple(what),
    }


def _init_case_part(oracle: Oracle, rq: ReferenceController) -> dict[str, object]:
    """The inits from non-finite measurements."""
    init_in, init_what = _init_case_inputs(oracle.trajectory)
    rc = oracle.fresh()
    exact = np.array([rc.init_state(x[:2], x[2:]) for x in init_in])
    pert = np.array([rq.init_state(f32(x[:2]), f32(x[2:])) for x in init_in])
    floor = _init_floor(oracle.params, len(sg.CONTROLLER_STATE))
    return {
        "init_case_in": init_in,
        "init_case_state": exact,
        "init_case_tol_double": double_tolerance(exact),
        "init_case_tol_float": np.maximum(float_tolerance(exact, pert), floor),
        "init_what": tuple(init_what),
    }


def golden_vectors(oracle: Oracle) -> GoldenVectors:
    """Compute the golden vectors of a rig (module docstring).

    Parameters
    ----------
    oracle : Oracle
        The Python reference of the rig.

    Returns
    -------
    GoldenVectors
        Trajectory and cases with their tolerances.
    """
    rq = _float_reference(oracle)
    return GoldenVectors(
        **_trajectory_part(oracle), **_case_part(oracle, rq), **_init_case_part(oracle, rq)
    )
