"""SIL: generated planner (pam_traj) and truth-plant step against their symbolic functions."""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model.trajectory import PLAN_FIELDS, build_traj_eval, build_traj_replan
from pamgen.model.truth.plant import build_truth_step
from pamgen.verify.kernels_traj import ROW_ULPS, replan_args, row_tolerance
from tests.support.sil_support import (
    EPS_F,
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


@pytest.mark.parametrize("precision", PRECISIONS)
def test_traj_replan_and_eval(precision):
    x = replan_args(N)
    cc = c_controller(precision)
    now = np.column_stack([x[:, :3], np.zeros(N)])
    plan_c = np.array([cc.traj_replan(now[i], *x[i, 3:]) for i in range(N)])
    fp = build_traj_replan().map(N)

    def py(xx):
        nw = np.column_stack([xx[:, :3], np.zeros(len(xx))])
        return np.asarray(fp(nw.T, *(xx[:, i][None, :] for i in range(3, 7)))).T

    plan_p = py(x)
    names = [f[0] for f in PLAN_FIELDS]
    rng = np.random.default_rng(5)
    t = rng.uniform(-0.1, 1.1, N) * plan_p[:, -2]
    fe = build_traj_eval().map(N)
    ref_p = np.asarray(fe(plan_p.T, t[None, :])).T
    ref_c = np.array([cc.traj_eval(plan_p[i], t[i]) for i in range(N)])
    rnames = ["z", "zdot", "zddot", "zdddot"]
    if precision == "double":
        assert_double_close(plan_c, plan_p, names)
        assert_double_close(ref_c, ref_p, rnames)
    else:
        plan_q = py(_f32(x))
        tol = float_tolerance(plan_p, plan_q) + row_tolerance(plan_p)
        # rows whose excursion dwarfs the workspace (a start far outside the limits braked
        # with a small jerk limit: tens of metres and minutes) are ill-conditioned in float:
        # only checked to be finite and valid (docs/trajectory.md, "Precision")
        wild = row_tolerance(plan_p)[:, -3] > ROW_ULPS * EPS_F * 10.0
        assert wild.mean() < 0.08
        assert np.isfinite(plan_c[wild]).all() and (plan_c[wild, -1] == 1.0).all()
        assert_float_close(plan_c[~wild], plan_p[~wild], tol[~wild], names)
        ref_q = np.asarray(fe(_f32(plan_p).T, _f32(t)[None, :])).T
        assert_float_close(ref_c, ref_p, float_tolerance(ref_p, ref_q), rnames)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_traj_plan_is_replan_from_rest(precision):
    cc = c_controller(precision)
    for z0, z1, v, a, j in [(0.3, 0.05, 0.15, 0.5, 5.0), (0.1, 0.1003, 1.0, 2.0, 3.0)]:
        np.testing.assert_array_equal(
            cc.traj_plan(z0, z1, v, a, j), cc.traj_replan([z0, 0, 0, 0], z1, v, a, j)
        )
    bad = cc.traj_plan(0.3, 0.05, 0.15, 0.5, 1e-310)
    assert bad[-1] == 0.0 and bad[-2] == 0.0 and np.isfinite(bad).all()
    assert np.isnan(cc.traj_eval(cc.traj_plan(0.3, 0.05, 0.15, 0.5, 5.0), float("nan"))).all()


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


@pytest.mark.parametrize("precision", PRECISIONS)
def test_truth_dp54_step_and_sample_start(precision):
    """The hoisted generated DP5(4) step and the period start against their SX functions."""
    from pamgen.codegen.hoist import hoist
    from pamgen.model.truth.plant import build_truth_dp54_step, build_truth_sample_start

    rng = np.random.default_rng(654)
    n = 2000
    x = np.column_stack(
        [
            rng.uniform(1.1e5, 7.9e5, n),
            rng.uniform(0.02, 0.305, n),
            rng.uniform(-0.4, 0.4, n),
            rng.uniform(-5, 5, n),
        ]
    )
    k1 = rng.normal(0, 1, (n, 4)) * [1e6, 0.3, 5.0, 1e3]
    u, mass = rng.uniform(-6, 6, n), rng.uniform(30, 120, n)
    tau, h = rng.uniform(1e-3, 5e-3, n), rng.uniform(1e-5, 1e-3, n)
    prm = prm_vector()
    cc = c_controller(precision)
    fn = build_truth_dp54_step()
    nd = hoist(fn, (0, 4, 5), 1, "d").n_derived
    got = [cc.truth_dp54(prm, x[i], k1[i], u[i], mass[i], tau[i], h[i], nd) for i in range(n)]
    c_all = np.array([np.concatenate(g) for g in got])
    want = fn.map(n)(prm, x.T, k1.T, u[None, :], mass[None, :], tau[None, :], h[None, :])
    p_all = np.vstack([np.asarray(w) for w in want]).T
    st = build_truth_sample_start()
    ev_c = np.array(
        [np.append(*cc.truth_sample_start(prm, x[i], u[i], tau[i], 1e-3)) for i in range(n)]
    )
    ev_p = np.vstack([np.asarray(w) for w in st.map(n)(prm, x.T, u[None, :], tau[None, :], 1e-3)]).T
    assert (ev_p[:, 0] < 1e-3).mean() > 0.05, "the sample should cross dead-zone edges"
    names = [f"{o}_{s}" for o in ("x", "k", "err") for s in ("p", "z", "zdot", "u_spool")]
    if precision == "double":
        assert_double_close(c_all, p_all, names)
        assert_double_close(ev_c, ev_p, ["event0", "event1", "spool_rate"])
    else:
        q = fn.map(n)(
            _f32(prm), _f32(x).T, _f32(k1).T, _f32(u)[None, :], _f32(mass)[None, :],
            _f32(tau)[None, :], _f32(h)[None, :],
        )  # fmt: skip
        q_all = np.vstack([np.asarray(w) for w in q]).T
        tol = float_tolerance(p_all, q_all)
        # the error estimate is a difference of two solutions: its float rounding is that of
        # the stage combination h sum(E_i k_i), not of its own (small) magnitude
        kmag = np.abs(k1) + np.abs(p_all[:, 4:8])
        tol[:, 8:] = np.maximum(tol[:, 8:], 64 * EPS_F * h[:, None] * kmag)
        assert_float_close(c_all, p_all, tol, names)
