"""SIL: generated planner (pam_traj) and truth-plant step against their symbolic functions."""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model.trajectory import build_traj_eval, build_traj_plan
from pamgen.model.truth_plant import build_truth_step
from tests.sil_support import (
    PRECISIONS,
    assert_double_close,
    assert_float_close,
    c_controller,
    float_tolerance,
    prm_vector,
)

N = 10_000


def _f32(a):
    return np.asarray(a, np.float32).astype(float)


def _plans(rng, n):
    z0, z1 = rng.uniform(0.02, 0.305, n), rng.uniform(0.02, 0.305, n)
    z1[: n // 20] = z0[: n // 20]  # zero-length moves
    lim = np.column_stack(
        [rng.uniform(0.02, 0.5, n), rng.uniform(0.1, 3, n), rng.uniform(1, 50, n)]
    )
    return np.column_stack([z0, z1, lim])


@pytest.mark.parametrize("precision", PRECISIONS)
def test_traj_plan_and_eval(precision):
    rng = np.random.default_rng(123)
    args = _plans(rng, N)
    cc = c_controller(precision)
    plan_c = np.array([cc.traj_plan(*a) for a in args])
    fp = build_traj_plan().map(N)
    plan_p = np.asarray(fp(*[args[:, i][None, :] for i in range(5)])).T
    names = [f"plan[{i}]" for i in range(plan_p.shape[1])]
    t = rng.uniform(-0.5, 1.2, N) * plan_p[:, 5] + rng.uniform(-0.1, 0.1, N)
    fe = build_traj_eval().map(N)
    ref_p = np.asarray(fe(plan_p.T, t[None, :])).T
    ref_c = np.array([cc.traj_eval(plan_p[i], t[i]) for i in range(N)])
    rnames = ["z", "zdot", "zddot", "zdddot"]
    if precision == "double":
        assert_double_close(plan_c, plan_p, names)
        assert_double_close(ref_c, ref_p, rnames)
    else:
        plan_q = np.asarray(fp(*[_f32(args[:, i])[None, :] for i in range(5)])).T
        assert_float_close(plan_c, plan_p, float_tolerance(plan_p, plan_q), names)
        ref_q = np.asarray(fe(_f32(plan_p).T, _f32(t)[None, :])).T
        assert_float_close(ref_c, ref_p, float_tolerance(ref_p, ref_q), rnames)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_truth_rk4_step(precision):
    rng = np.random.default_rng(321)
    x = np.column_stack(
        [
            rng.uniform(1.1e5, 7.9e5, N),
            rng.uniform(0.02, 0.305, N),
            rng.uniform(-0.4, 0.4, N),
            rng.uniform(-5, 5, N),
        ]
    )
    u = rng.uniform(-5, 5, N)
    mass = rng.uniform(30, 120, N)
    tau = rng.uniform(1e-3, 5e-3, N)
    h = 1e-4
    prm = prm_vector()
    cc = c_controller(precision)
    x_c = np.array([cc.truth_step(x[i], u[i], prm, mass[i], tau[i], h) for i in range(N)])
    f = build_truth_step(1).map(N)
    x_p = np.asarray(f(x.T, u[None, :], prm, mass[None, :], tau[None, :], h)).T
    names = ["p", "z", "zdot", "u_spool"]
    if precision == "double":
        assert_double_close(x_c, x_p, names)
    else:
        x_q = np.asarray(
            f(
                _f32(x).T,
                _f32(u)[None, :],
                _f32(prm),
                _f32(mass)[None, :],
                _f32(tau)[None, :],
                float(np.float32(h)),
            )
        ).T
        assert_float_close(x_c, x_p, float_tolerance(x_p, x_q), names)
