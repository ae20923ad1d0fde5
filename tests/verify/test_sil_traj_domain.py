"""The planner over its whole documented input domain, in both precisions (issue 31).

``pamgen.model.traj_domain`` draws 20,648 seeded inputs: every input uniform over its documented
range, the limits log-uniform, rig moves, and every corner of the ranges.  Inside the ranges
a start far outside small limits brakes over astronomic distances (10 km/s at 1e-4 m/s^2: 5e11 m
in 1e8 s): such plans do not fit a float (before the fix, a float plan of this class reached
1.2e25 s or overflowed to inf).  Such a plan is invalid and holds (the brake must end within
``BRAKE_LIMIT``).  Checked here: no plan of either precision overflows; the class, told by
Ruckig's own brake, holds in Python, C double and C float alike; every other plan agrees with
the double planner (C double to its rounding, C float within its precision) and is never slower
than Ruckig's.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from pamgen.model import trajectory as tj
from pamgen.model.traj_domain import domain_cases
from pamgen.verify.kernels_traj import ROW_ULPS
from tests.support import traj_cases as tc
from tests.support.sil_support import EPS_F, assert_double_close, c_controller

SEED = 2024
#: no entry of a valid plan exceeds this (docs/trajectory.md "Validity": positions within the
#: brake limit plus a stop from V = 1e4 at A = 1e-4, 5e11 m; times within 1e6 m / 1e-4 m/s)
PLAN_BOUND = 1.0e13
#: the float plan's duration on the classes beyond a rig's moves: limits apart by up to 8
#: decades make ``a2^2 = a^2/2 + j v`` cancel (A^2 / (j V) up to 1e12); measured 0.96 %
FLOAT_T_REL = 2.0e-2


@cache
def domain() -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    rows, labels = domain_cases(SEED)
    rows32 = rows.astype(np.float32).astype(float)

    def c_plans(precision: str) -> np.ndarray:
        cc = c_controller(precision)
        return np.array([cc.traj_replan([r[0], r[1], r[2], 0.0], *r[3:]) for r in rows])

    plans = {
        "python": tc.plans(rows),
        "python_f32_inputs": tc.plans(rows32),
        "double": c_plans("double"),
        "float": c_plans("float"),
    }
    return rows, labels, plans


@cache
def ruckig_brake_end() -> np.ndarray:
    """Where Ruckig's brake ends for each row (NaN where Ruckig gives no profile)."""
    import ruckig
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    rows, _, _ = domain()
    otg, inp, tr = Ruckig(1), InputParameter(1), Trajectory(1)
    out = np.full(len(rows), np.nan)
    for i, (z0, v0, a0, z1, vm, am, jm) in enumerate(rows):
        inp.current_position, inp.current_velocity = [z0], [v0]
        inp.current_acceleration, inp.target_position = [a0], [z1]
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vm], [am], [jm]
        try:
            ok = otg.calculate(inp, tr) in (Result.Working, Result.Finished)
        except ruckig.RuckigError:
            ok = False
        if ok:
            b = tr.profiles[0][0].brake
            z, v, a = z0, v0, a0  # integrate its two constant-jerk phases from the start
            for t, j in zip(b.t, b.j, strict=True) if b.duration > 0.0 else ():
                z, v, a = z + t * (v + t * (a / 2 + t * j / 6)), v + t * (a + t * j / 2), a + t * j
            out[i] = z
    return out


@pytest.mark.parametrize("name", ["python", "double", "float"])
def test_no_plan_overflows_in_either_precision(name):
    _, _, plans = domain()
    p = plans[name]
    assert np.isfinite(p).all()
    assert np.abs(p).max() <= PLAN_BOUND, np.abs(p).max()


def test_brakes_beyond_the_limit_hold_in_every_precision():
    """Ruckig's brake (where Ruckig solves the case) tells the class: beyond BRAKE_LIMIT the
    plan is invalid, inside it valid; every invalid plan holds in all three precisions."""
    rows, _, plans = domain()
    z_b = ruckig_brake_end()
    known = np.isfinite(z_b)
    beyond = known & (np.abs(z_b) > tj.BRAKE_LIMIT * (1 + 1e-6))
    inside = known & (np.abs(z_b) < tj.BRAKE_LIMIT * (1 - 1e-6))
    assert beyond.sum() > 400 and inside.sum() > 10000  # both are well represented
    held = plans["python"][:, -1] == 0.0
    assert held[beyond].all() and not held[inside].any()
    assert held.sum() > 5000  # with the cases Ruckig does not solve (astronomic brakes)
    for name in ("python", "double", "float"):
        p = plans[name]
        np.testing.assert_array_equal(p[:, -1] == 0.0, held, err_msg=name)
        assert (p[held, -2] == 0.0).all(), name  # T_total: at rest from the start
        s = tc.segments(p[held])
        assert (s["v"] == 0.0).all() and (s["a"] == 0.0).all() and (s["d"] == 0.0).all()
        z0 = rows[held, 0].astype(np.float32) if name == "float" else rows[held, 0]
        np.testing.assert_array_equal(p[held, tj._IDX["z1"]], z0)


def test_valid_plans_agree_with_the_double_planner():
    rows, labels, plans = domain()
    names = [f[0] for f in tj.PLAN_FIELDS]
    assert_double_close(plans["double"], plans["python"], names)
    ref, pf = plans["python_f32_inputs"], plans["float"]
    both = (ref[:, -1] == 1.0) & (pf[:, -1] == 1.0)
    rig = both & (labels == "rig")
    # a rig's moves: every entry within 1024 float ulps of its plan's own magnitudes
    kinds = [f[0].split("_")[-1] for f in tj.PLAN_FIELDS[:-3]] + ["z", "t", "valid"]
    for kind in set(kinds):
        cols = [i for i, k in enumerate(kinds) if k == kind]
        mag = np.max(np.abs(ref[rig][:, cols]), axis=1, keepdims=True)
        err = np.abs(pf[rig][:, cols] - ref[rig][:, cols])
        assert np.all(err <= ROW_ULPS * EPS_F * mag), kind
    other = both & (labels != "rig")
    rel = np.abs(pf[other, -2] - ref[other, -2]) / np.maximum(ref[other, -2], 1e-30)
    assert other.sum() > 5000 and rel.max() <= FLOAT_T_REL, rel.max()


def test_valid_plans_are_never_slower_than_ruckig():
    import ruckig
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    rows, labels, plans = domain()
    p = plans["python"]
    otg, inp, tr = Ruckig(1), InputParameter(1), Trajectory(1)
    checked = 0
    for i in np.nonzero(p[:, -1] == 1.0)[0]:
        z0, v0, a0, z1, vm, am, jm = rows[i]
        inp.current_position, inp.current_velocity = [z0], [v0]
        inp.current_acceleration, inp.target_position = [a0], [z1]
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vm], [am], [jm]
        try:
            if otg.calculate(inp, tr) not in (Result.Working, Result.Finished):
                continue
        except ruckig.RuckigError:
            continue
        mine, theirs = p[i, -2], tr.duration
        assert mine <= theirs * (1 + 1e-6) + 1e-6, (rows[i], mine, theirs)
        if labels[i] == "rig":  # both time-optimal: the same duration
            assert mine == pytest.approx(theirs, rel=1e-6, abs=1e-6)
        checked += 1
    assert checked > 10000
