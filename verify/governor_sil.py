"""The generated reference governor (``<prefix>_kernel_ref_governor``) against its own graph.

Seeded random points of every class the governor meets: a reference continuing the previous
governed sample (it passes), jumps in position, velocity and acceleration, derivatives beyond the
rig's kinematic bounds, positions outside the range, non-finite samples, lost governor states, a
non-finite pressure reading; and governor states anywhere in their ranges (the tracker, the
low-pass and the blend at work).  The Python side is CasADi's evaluator of the same SX graph
(:func:`pamgen.model.governor_kernels.build_governor`), the C side the compiled code through ctypes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.model import signals as sg
from pamgen.model.gains import split_gains
from pamgen.model.governor import FIT_HOLD_S
from pamgen.verify.float_flips import float_rounding_flips
from pamgen.verify.golden import Oracle
from pamgen.verify.report import CheckResult, result_of
from pamgen.verify.tolerances import (
    compare,
    compare_double,
    compare_exact,
    f32,
    float_tolerance,
)

#: seeded random points
N_POINTS = 6_000


def _ulp_moved(x: np.ndarray | float, toward: float) -> np.ndarray:
    """``x`` moved by one float32 ulp toward ``toward``, from its float32 rounding.

    The moved value is apart from ``x`` in either precision (a double ulp would round back
    onto ``x`` in the float build).
    """
    x32 = np.asarray(x, np.float32)
    return np.nextafter(x32, np.float32(toward)).astype(float)


def governor_inputs(oracle: Oracle, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Random (governor state, measurement, reference) of every class (module docstring)."""
    p = oracle.params
    c, T = p.controller, p.controller.sample_period_s
    a_pl, v_pl, j_pl, _ = split_gains(list(oracle.gains))["plaus"]
    z = rng.uniform(c.z_min_m, c.z_max_m, n)
    v = rng.uniform(-0.4, 0.4, n) * (rng.uniform(size=n) < 0.8)
    a = rng.uniform(-4.0, 4.0, n) * (rng.uniform(size=n) < 0.8)
    j = rng.uniform(-60.0, 60.0, n) * (rng.uniform(size=n) < 0.7)
    gov = np.column_stack(
        [
            z,
            v,
            a,
            z + rng.normal(0.0, 0.01, n),
            v * rng.uniform(0.0, 1.0, n),
            rng.choice([0.0, 1.0, 0.5], n) * (rng.uniform(size=n) < 0.9) + 0.0,
            rng.uniform(0.0, FIT_HOLD_S, n),
        ]
    )
    gov[:, 5] = np.clip(gov[:, 5] + rng.uniform(0.0, 0.3, n) * (gov[:, 5] < 0.5), 0.0, 1.0)
    # the reference: the governed sample carried one sample on (it passes) ...
    ref = np.column_stack(
        [
            z + T * v + 0.5 * T * T * a + T**3 / 6 * j,
            v + T * a + 0.5 * T * T * j,
            a + T * j,
            j,
        ]
    )
    kind = rng.integers(0, 10, n)
    ref[kind == 1, 0] += rng.uniform(-0.1, 0.1, np.sum(kind == 1))  # position jumps
    ref[kind == 2, 1] += rng.uniform(-0.5, 0.5, np.sum(kind == 2))  # velocity jumps
    ref[kind == 3, 2] += rng.uniform(-20.0, 20.0, np.sum(kind == 3))  # acceleration jumps
    ref[kind == 4, 3] = rng.uniform(-3.0, 3.0, np.sum(kind == 4)) * j_pl  # beyond the bounds
    ref[kind == 4, 1] *= rng.choice([1.0, 40.0], np.sum(kind == 4))
    ref[kind == 5, 0] = rng.uniform(c.z_min_m - 0.2, c.z_max_m + 0.2, np.sum(kind == 5))
    bad = kind == 6
    ref[bad, rng.integers(0, 4, np.sum(bad))] = rng.choice([np.nan, np.inf, -np.inf], np.sum(bad))
    lost = kind == 7
    gov[lost, rng.integers(0, 7, np.sum(lost))] = rng.choice([np.nan, 1e29, -5.0], np.sum(lost))
    p_meas = rng.uniform(p.gas.ambient_pressure_Pa, p.gas.supply_pressure_Pa, n)
    p_meas[kind == 8] = rng.choice([np.nan, 2e6, 0.0], np.sum(kind == 8))
    meas = np.column_stack([z + rng.normal(0.0, 1e-3, n), p_meas])
    del a_pl, v_pl
    return gov, meas, ref


def _py(oracle: Oracle, prm: np.ndarray, gains: np.ndarray, *pts: np.ndarray) -> np.ndarray:
    gov = oracle.rc.governor.step.map(len(pts[0]))
    ref_g, st, status = (np.asarray(x, float) for x in gov(prm, gains, *(a.T for a in pts)))
    return np.column_stack([ref_g.T, st.T, status.T])


def check_ref_governor(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 26
) -> CheckResult:
    """``<prefix>_kernel_ref_governor``: the governed reference, the governor state, the status."""
    rng = np.random.default_rng(seed)
    gov, meas, ref = governor_inputs(oracle, rng, n)
    prm, gains = oracle.prm, oracle.gains
    g = cc.gains_struct(prm, gains)
    rows = [cc.governor(prm, gains, gov[i], meas[i], ref[i], g) for i in range(n)]
    got = np.array([np.concatenate([r[0], r[1], [r[2]]]) for r in rows])
    want = _py(oracle, prm, gains, gov, meas, ref)
    names = [f"ref_gov.{s.name}" for s in sg.REF] + [s.name for s in sg.GOVERNOR_STATE]
    status = want[:, -1].astype(int)
    props: dict[str, float | int | str] = {
        "points": n,
        **{
            f"exercised.{b}": int(np.sum(status & sg.status_bit(b) != 0))
            for b in ("REF_LIMITED", "STATE_RESET")
        },
        "passed_through": int(np.sum(status == 0)),
    }
    name = f"sil.{precision}.ref_governor"
    # a non-finite sample is passed on as it is: NaN on both sides, compared as equal
    fin = np.isfinite(want[:, :-1])
    same_nan = np.array_equal(fin, np.isfinite(got[:, :-1]))
    g, w = np.where(fin, got[:, :-1], 0.0), np.where(fin, want[:, :-1], 0.0)
    if precision == "double":
        parts = {
            "outputs": compare_double(g, w, names),
            "status": compare_exact(got[:, -1], want[:, -1], "status"),
        }
        res = result_of(name, parts, props, label_single=True)
    else:
        q = _py(oracle, f32(prm), f32(gains), f32(gov), f32(meas), f32(ref))
        same = q[:, -1] == want[:, -1]  # points within rounding of a decision may flip it
        tol = float_tolerance(w, np.where(fin, q[:, :-1], 0.0))
        props["status_flips_from_input_rounding"] = int(np.sum(~same))
        both = (np.column_stack([g, got[:, -1]]), np.column_stack([w, want[:, -1]]), tol)
        step = oracle.rc.governor.step
        flips = float_rounding_flips(step, (prm, gains), (gov, meas, ref), both, same, (0, 1, 2))
        props["flips_from_float_rounding"] = int(np.sum(flips))
        same &= ~flips
        parts = {
            "outputs": compare(g[same], w[same], tol[same], names, "C(float)"),
            "status": compare_exact(got[same, -1], want[same, -1], "status"),
        }
        res = result_of(name, parts, props, label_single=True)
        if same.mean() <= 0.995:
            res.passed = False
            res.message = f"{np.sum(~same)} of {n} points flip a decision under input rounding"
    if not same_nan:
        res.passed = False
        res.message = "the C and the Python disagree on which outputs are finite; " + res.message
    return res


def _moved_in_one_field(
    rng: np.random.Generator, c: Any, gov: np.ndarray, ref: np.ndarray, own: list[Any]
) -> None:
    """Half the points moved in one field each, in place.

    The field is one of the sample's derivatives or its position beyond an end, the governed
    velocity or acceleration (small, signed zero, non-finite), or one of ``own`` (a class's
    own fields: ``(array, column, values)``).
    """
    off = [
        (ref, 1, [1e-6, -1e-3, -0.0, np.nan]),
        (ref, 2, [1e-6, -0.0, np.inf]),
        (ref, 3, [-1e-6, -0.0, np.nan]),
        (ref, 0, [c.z_min_m - 1e-3, c.z_max_m + 1e-3, np.nan]),
        (gov, 1, [1e-7, -0.0, np.nan]),
        (gov, 2, [1e-7, -0.0, np.nan]),
        *own,
    ]
    for i in np.flatnonzero(rng.uniform(size=len(gov)) < 0.5):
        arr, col, values = off[rng.integers(0, len(off))]
        arr[i, col] = rng.choice(values)


def _governed_one_ulp_away(rng: np.random.Generator, gov: np.ndarray, z: np.ndarray) -> None:
    """A twentieth of the points with the governed position one ulp from the sample's."""
    moved = np.flatnonzero(rng.uniform(size=len(gov)) < 0.05)
    gov[moved, 0] = _ulp_moved(z[moved], np.inf)


def rest_inputs(oracle: Oracle, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Samples at rest where the governed sample rests, and each with one field moved off it.

    Half are at rest (every governor state of that kind, the fit time at its hold in a third),
    the other half moved in one field: a derivative of the sample, its position beyond an end,
    the governed sample's position, velocity or acceleration, the low-pass, the blend or the
    fit time out of its range, by a small amount or a non-finite value; or set to a signed
    zero, which is still at rest.
    """
    c = oracle.params.controller
    z = rng.uniform(c.z_min_m, c.z_max_m, n)
    z[:2] = c.z_min_m, c.z_max_m
    gov = np.column_stack(
        [
            z,
            0 * z,
            0 * z,
            z + rng.uniform(-0.05, 0.05, n),
            rng.uniform(-0.2, 0.2, n),
            rng.choice([0.0, 0.5, 1.0], n),
            rng.uniform(0.0, FIT_HOLD_S, n),
        ]
    )
    # the fit time at its hold, the steady value at rest (the test's closed end)
    gov[rng.uniform(size=n) < 0.3, 6] = FIT_HOLD_S
    ref = np.column_stack([z, 0 * z, 0 * z, 0 * z])
    own = [
        (gov, 3, [c.z_max_m + 1e3, np.nan]),
        (gov, 4, [1e3, np.inf]),
        (gov, 5, [-0.1, 1.1, np.nan]),
        (gov, 6, [-0.1, 2.0 * FIT_HOLD_S, np.nan]),
    ]
    _moved_in_one_field(rng, c, gov, ref, own)
    _governed_one_ulp_away(rng, gov, z)
    return gov, ref


def _flags(
    cc_flag: Callable[..., float],
    graph: Any,
    oracle: Oracle,
    precision: str,
    gov: np.ndarray,
    ref: np.ndarray,
    struct: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """A governor test's flag at every point, the C's and its graph's.

    In float the graph is evaluated at the float-rounded inputs.
    """
    prm, gains = oracle.prm, oracle.gains
    m = len(gov)
    c = np.array([cc_flag(prm, gains, gov[i], ref[i], struct) for i in range(m)])
    cast = f32 if precision == "float" else (lambda x: x)
    py = np.asarray(graph.map(m)(cast(prm), cast(gains), cast(gov).T, cast(ref).T), float)
    return c, py.ravel()


def _against_step(
    oracle: Oracle, precision: str, got: np.ndarray, pts: tuple[np.ndarray, ...], where: str
) -> dict[str, CheckResult | Any]:
    """Outputs against the graph of the governor's whole step.

    ``got`` holds the governed reference, the governor state and the status at the points
    ``pts`` (state, measurement, reference): compared exactly in double, within the float
    rounding of the inputs in float.
    """
    prm, gains = oracle.prm, oracle.gains
    want = _py(oracle, prm, gains, *pts)
    names = [f"ref_gov.{s.name}" for s in sg.REF] + [s.name for s in sg.GOVERNOR_STATE]
    if precision == "double":
        outputs = compare_double(got[:, :-1], want[:, :-1], names)
    else:
        q = _py(oracle, f32(prm), f32(gains), *(f32(a) for a in pts))
        tol = float_tolerance(want[:, :-1], q[:, :-1])
        outputs = compare(got[:, :-1], want[:, :-1], tol, names, "C(float)")
    return {
        f"outputs {where}": outputs,
        f"status {where}": compare_exact(got[:, -1], want[:, -1], "status"),
    }


def check_ref_governor_rest(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 27
) -> CheckResult:
    """``<prefix>_kernel_ref_governor_rest`` and ``_at_rest`` against the governor's step.

    The test at rest equals its graph at every point (:func:`rest_inputs` and
    :func:`governor_inputs`); where it holds, the at-rest kernel's outputs equal those of the
    governor's whole step (``pam_ctrl_step`` runs the one instead of the other there).
    """
    rng = np.random.default_rng(seed)
    gov_r, ref_r = rest_inputs(oracle, rng, n)
    gov_m, meas_m, ref_m = governor_inputs(oracle, rng, n)
    gov, ref = np.vstack([gov_r, gov_m]), np.vstack([ref_r, ref_m])
    meas = np.vstack([np.column_stack([ref_r[:, 0], meas_m[:n, 1]]), meas_m])
    g = cc.gains_struct(oracle.prm, oracle.gains)
    rest_c, rest_py = _flags(
        cc.governor_rest, oracle.rc.governor.rest, oracle, precision, gov, ref, g
    )
    at = np.flatnonzero(rest_py != 0.0)
    rows = [cc.governor_at_rest(oracle.prm, gov[i], ref[i]) for i in at]
    got = np.array([np.concatenate([r[0], r[1], [r[2]]]) for r in rows])
    m = len(gov)
    props: dict[str, float | int | str] = {"points": m, "at_rest": len(at)}
    parts = {
        "rest": compare_exact(rest_c, rest_py, "rest"),
        **_against_step(oracle, precision, got, (gov[at], meas[at], ref[at]), "at rest"),
    }
    res = result_of(f"sil.{precision}.ref_governor_rest", parts, props)
    if not 0.2 * m < len(at) < 0.5 * m:  # the points exercise both outcomes
        res.passed = False
        res.message = f"{len(at)} of {m} points at rest: the sweep misses a class; " + res.message
    return res


def idle_inputs(oracle: Oracle, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Samples where the governor is idle, and each with one field moved off it.

    Idle: the sample and the governed sample at rest at one position anywhere in the range
    (its ends included), the low-pass resting there, the blend 1, the fit time at its hold.
    Half are moved in one field: a derivative of the sample, its position beyond an end, the
    governed sample's velocity or acceleration, the low-pass's position one ulp or 1 mm away
    or its velocity, the blend or the fit time one ulp or more below their steady values, or
    a non-finite value; or set to a signed zero, which is still idle.  A twentieth has the
    governed sample one ulp away from the caller's.
    """
    c = oracle.params.controller
    z = rng.uniform(c.z_min_m, c.z_max_m, n)
    z[:2] = c.z_min_m, c.z_max_m
    gov = np.column_stack([z, 0 * z, 0 * z, z, 0 * z, 1.0 + 0 * z, FIT_HOLD_S + 0 * z])
    ref = np.column_stack([z, 0 * z, 0 * z, 0 * z])
    below_hold = float(_ulp_moved(FIT_HOLD_S, 0.0))
    own = [
        (gov, 4, [1e-7, -1e-3, -0.0, np.nan]),
        (gov, 5, [float(_ulp_moved(1.0, 0.0)), 0.5, 0.0, np.nan]),
        (gov, 6, [below_hold, 0.0, 2.0 * FIT_HOLD_S, np.nan]),
    ]
    _moved_in_one_field(rng, c, gov, ref, own)
    lp = np.flatnonzero(rng.uniform(size=n) < 0.1)
    gov[lp, 3] = np.where(rng.uniform(size=len(lp)) < 0.5, _ulp_moved(z[lp], -np.inf), z[lp] + 1e-3)
    _governed_one_ulp_away(rng, gov, z)
    return gov, ref


def check_ref_governor_idle(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 29
) -> CheckResult:
    """``<prefix>_kernel_ref_governor_idle`` against its graph and the governor's step.

    The test equals its graph at every point (:func:`idle_inputs`, :func:`rest_inputs` and
    :func:`governor_inputs`); where it holds, the governor's whole step gives the caller's
    sample, the state itself and no status (``pam_ctrl_step`` then runs no governor kernel
    but the test): exactly in double, within the float rounding of the step's inputs in float.
    """
    rng = np.random.default_rng(seed)
    gov_i, ref_i = idle_inputs(oracle, rng, n)
    gov_r, ref_r = rest_inputs(oracle, rng, n // 2)
    gov_m, meas_m, ref_m = governor_inputs(oracle, rng, n // 2)
    gov, ref = np.vstack([gov_i, gov_r, gov_m]), np.vstack([ref_i, ref_r, ref_m])
    p_meas = rng.uniform(0.0, 2.0e6, n + n // 2)
    meas = np.vstack([np.column_stack([np.vstack([ref_i, ref_r])[:, 0], p_meas]), meas_m])
    g = cc.gains_struct(oracle.prm, oracle.gains)
    idle_c, idle_py = _flags(
        cc.governor_idle, oracle.rc.governor.idle, oracle, precision, gov, ref, g
    )
    at = np.flatnonzero(idle_py != 0.0)
    kept = np.column_stack([ref[at], gov[at], np.zeros(len(at))])
    m = len(gov)
    props: dict[str, float | int | str] = {"points": m, "idle": len(at)}
    # and the C step itself there: exactly the sample, the state and no status
    rows = [cc.governor(oracle.prm, oracle.gains, gov[i], meas[i], ref[i], g) for i in at]
    c_step = np.array([np.concatenate([r[0], r[1], [r[2]]]) for r in rows]).reshape(len(at), -1)
    kept_c = f32(kept) if precision == "float" else kept
    parts = {
        "idle": compare_exact(idle_c, idle_py, "idle"),
        **_against_step(oracle, precision, kept, (gov[at], meas[at], ref[at]), "where idle"),
        "C step where idle": compare_exact(c_step.ravel(), kept_c.ravel(), "C step"),
    }
    res = result_of(f"sil.{precision}.ref_governor_idle", parts, props)
    if not 0.15 * m < len(at) < 0.5 * m:  # the points exercise both outcomes
        res.passed = False
        res.message = f"{len(at)} of {m} points idle: the sweep misses a class; " + res.message
    return res
