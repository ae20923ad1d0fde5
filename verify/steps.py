"""The whole step through ctypes: golden vectors (trajectory, non-finite cases), closed loop."""

from __future__ import annotations

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.model import signals as sg
from pamgen.verify.golden import COLUMNS, GoldenVectors, Oracle
from pamgen.verify.report import CheckResult
from pamgen.verify.tolerances import (
    EPS_F,
    compare,
    compare_exact,
    double_tolerance,
    float_trajectory_tolerance,
    scale_of,
)
from pamgen.verify.trajectory import ENCODER_COUNT_M, CStepController, record


def _merge(name: str, parts: dict[str, object], extra: dict | None = None) -> CheckResult:
    """One result from several comparisons (all must pass)."""
    props: dict[str, float | int | str] = dict(extra or {})
    msgs, ok = [], True
    for label, cmp in parts.items():
        props.update(cmp.properties(f"{label}."))
        ok = ok and cmp.ok
        msgs.append(f"{label}: {cmp.message}")
    bad = [m for m, c in zip(msgs, parts.values(), strict=True) if not c.ok]
    return CheckResult(name, ok, "; ".join(bad or msgs), props, "\n".join(msgs))


def c_run_golden(
    cc: GeneratedController, v: GoldenVectors, prm: np.ndarray, gains: np.ndarray
) -> dict[str, np.ndarray]:
    """Run the golden vectors through the C step (init, trajectory, cases, init cases)."""
    st = cc.init(prm, gains, v.init_in[:2], v.init_in[2:])
    init_state = st.copy()
    out = np.zeros_like(v.steps_out)
    status = np.zeros(len(v.steps_in), int)
    for k, x in enumerate(v.steps_in):
        u, st, _, status[k] = cc.step(prm, gains, st, x[:2], x[2:])
        out[k] = [u, *st]
    case_out = np.zeros_like(v.case_out)
    case_status = np.zeros(len(v.case_in), int)
    for k, (s0, x) in enumerate(zip(v.case_state, v.case_in, strict=True)):
        u, st, _, case_status[k] = cc.step(prm, gains, s0, x[:2], x[2:])
        case_out[k] = [u, *st]
    init_cases = np.array([cc.init(prm, gains, x[:2], x[2:]) for x in v.init_case_in])
    return {
        "init": init_state,
        "steps": out,
        "status": status,
        "cases": case_out,
        "case_status": case_status,
        "init_cases": init_cases,
    }


def _tol(v: GoldenVectors, expected: np.ndarray, abs_col: np.ndarray, precision: str) -> np.ndarray:
    rel = v.tol_rel_double if precision == "double" else 0.0
    return rel * np.abs(expected) + abs_col


def check_golden_trajectory(
    cc: GeneratedController, v: GoldenVectors, oracle: Oracle, precision: str, got: dict
) -> CheckResult:
    """The recorded trajectory: init state, valve voltage and state of every sample, status."""
    abs_col = v.tol_abs_double if precision == "double" else v.tol_abs_float
    names = list(COLUMNS)
    tol_steps = np.array(_tol(v, v.steps_out, abs_col, precision), float)
    if precision == "float":  # the valve voltage per sample (golden._valve_tolerance_float)
        tol_steps[:, 0] = v.steps_valve_tol_float
    parts = {
        "init": compare(
            got["init"][None],
            v.init_state[None],
            _tol(v, v.init_state, abs_col[1:], precision),
            names[1:],
        ),
        "steps": compare(got["steps"], v.steps_out, tol_steps, names),
        "status": compare_exact(got["status"], v.steps_status, "status"),
    }
    return _merge(
        f"sil.{precision}.step_trajectory",
        parts,
        {
            "samples": len(v.steps_in),
            "valve_V.tol": float(np.max(tol_steps[:, 0])),
            "valve_V.tol_median": float(np.median(tol_steps[:, 0])),
        },
    )


def check_golden_nonfinite(
    cc: GeneratedController, v: GoldenVectors, precision: str, got: dict
) -> CheckResult:
    """Non-finite and out-of-range inputs, a NaN/Inf state, init from NaN/Inf measurements."""
    tol_c = v.case_tol_double if precision == "double" else v.case_tol_float
    tol_i = v.init_case_tol_double if precision == "double" else v.init_case_tol_float
    parts = {
        "cases": compare(got["cases"], v.case_out, tol_c, list(COLUMNS)),
        "case_status": compare_exact(got["case_status"], v.case_status, "status"),
        "init_cases": compare(
            got["init_cases"], v.init_case_state, tol_i, [s.name for s in sg.CONTROLLER_STATE]
        ),
    }
    res = _merge(
        f"sil.{precision}.step_nonfinite",
        parts,
        {
            "cases": len(v.case_in),
            "fault_cases": int(np.sum((v.case_status & sg.FAULT_MASK) != 0)),
            "state_reset_cases": int(np.sum((v.case_status & sg.status_bit("STATE_RESET")) != 0)),
            "init_cases": len(v.init_case_in),
        },
    )
    if not parts["case_status"].ok:
        bad = np.flatnonzero(got["case_status"] != v.case_status)
        lines = [
            f"{v.what[k]}: status C {got['case_status'][k]} vs Python {v.case_status[k]}"
            for k in bad[:8]
        ]
        res.details += "\n" + "\n".join(lines)
        res.message += f" (first: {lines[0]})"
    return res


#: closed-loop comparison floors: one encoder count of position, the rounding of the noisy
#: pressure; compared columns: measured position, measured pressure, valve voltage
CLOSED_LOOP_COLUMNS = ("z_meas_m", "p_meas_Pa", "valve_V")


def check_closed_loop(
    cc: GeneratedController, oracle: Oracle, precision: str, n_steps: int = 1500
) -> CheckResult:
    """The loop closed around the C step (same plant, noise and move) against the reference's.

    Double: the double tolerance (bit-identical arithmetic). Float: the trajectory rule of
    :func:`~pamgen.verify.tolerances.float_trajectory_tolerance` applied to the reference's own
    closed loop with float-rounded inputs, floored at one encoder count for the position.
    """
    ctrl = CStepController(cc, oracle.prm, oracle.gains)
    c_run = record(ctrl, oracle.params, n_steps=n_steps)
    py = oracle.trajectory
    n = min(n_steps, len(py.meas))
    ref = np.column_stack([py.meas[:n], py.voltage[:n]])
    got = np.column_stack([c_run.meas[:n], c_run.voltage[:n]])
    if precision == "double":
        tol = double_tolerance(ref)
    else:
        q = oracle.float_closed_loop
        pert = np.column_stack([q.meas[:n], q.voltage[:n]])
        tol = float_trajectory_tolerance(ref, pert).copy()
        tol[:, 0] = np.maximum(tol[:, 0], ENCODER_COUNT_M + 4 * EPS_F * scale_of(ref)[0])
    cmp = compare(got, ref, tol, list(CLOSED_LOOP_COLUMNS))
    status = compare_exact(c_run.status[:n], py.status[:n], "status")
    props = {
        "samples": n,
        **cmp.properties(),
        "z_max_abs_err_m": float(np.max(np.abs(got[:, 0] - ref[:, 0]))),
        "valve_max_abs_err_V": float(np.max(np.abs(got[:, 2] - ref[:, 2]))),
        "z_tol_m": float(np.max(tol[:, 0])),
        "valve_tol_V": float(np.max(tol[:, 2])),
        "status_mismatches": status.n_outside,
    }
    ok = cmp.ok and (status.ok or precision == "float")
    msg = cmp.message if ok else f"{cmp.message}; status: {status.message}"
    return CheckResult(f"closed_loop.{precision}", ok, msg, props)
