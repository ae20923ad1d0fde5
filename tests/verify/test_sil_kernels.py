"""SIL: every generated kernel against its symbolic function on >= 10,000 seeded random points.

The Python side is CasADi's own evaluator of the same SX graph; the C side is the printed code,
compiled in double and float and called through ctypes.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.plant import PLANT_STATES
from pamgen.verify.float_flips import float_rounding_flips
from pamgen.verify.kernels import update_inputs, update_tolerance
from tests.support.sil_support import (
    PRECISIONS,
    assert_double_close,
    assert_float_close,
    c_controller,
    float_tolerance,
    prm_vector,
    reference_controller,
    reference_params,
)

N = 10_000


def _f32(a):
    return np.asarray(a, np.float32).astype(float)


def _update_inputs(rng, n):
    """verify.kernels.update_inputs, with a twentieth of the positions 2-6 mm outside the
    operating range (the bounded return)."""
    return update_inputs(reference_params(), reference_controller().gains, rng, n, outside=0.05)


def _py_update(prm, gains, st, y, r):
    f = reference_controller().kernels.update.map(len(st))
    e, s, d, stat, direct, u_direct = f(prm, gains, st.T, y.T, r.T)
    return (
        np.asarray(e).T,
        np.asarray(s).T,
        np.asarray(d).T,
        np.asarray(stat).ravel(),
        np.asarray(direct).ravel(),
        np.asarray(u_direct).ravel(),
    )


def _c_update(cc, prm, gains, st, y, r):
    rows = [cc.update(prm, gains, st[i], y[i], r[i]) for i in range(len(st))]
    return tuple(np.array([row[k] for row in rows]) for k in range(6))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_ctrl_update_kernel(precision):
    rng = np.random.default_rng(20261213)
    st, y, r = _update_inputs(rng, N)
    prm, gains = prm_vector(), reference_controller().gains
    cc = c_controller(precision)
    e_c, s_c, d_c, stat_c, dir_c, ud_c = _c_update(cc, prm, gains, st, y, r)
    e_p, s_p, d_p, stat_p, dir_p, ud_p = _py_update(prm, gains, st, y, r)
    names = ["e_V"] + [s.name for s in sg.STATE] + [d.name for d in sg.DIAG]
    names += ["u_direct"]
    c_all = np.column_stack([e_c, s_c, d_c, ud_c])
    p_all = np.column_stack([e_p, s_p, d_p, ud_p])
    assert np.unique(stat_p).size >= 4, "the sample should exercise limits and plausibility"
    for bit in (
        "PRESSURE_LIMITED", "Z_IMPLAUSIBLE", "P_IMPLAUSIBLE", "RANGE_RETURN",
        "P_FAULT", "Z_FAULT", "Z_FROZEN", "SAFE_STOP", "BRAKE_REQUEST",
    ):  # fmt: skip
        assert np.any(stat_p.astype(int) & sg.status_bit(bit)), bit
    if precision == "double":
        assert_double_close(c_all, p_all, names)
        assert np.array_equal(stat_c, stat_p)
        assert np.array_equal(dir_c, dir_p)
    else:
        e_q, s_q, d_q, stat_q, _, ud_q = _py_update(
            _f32(prm), _f32(gains), _f32(st), _f32(y), _f32(r)
        )
        q_all = np.column_stack([e_q, s_q, d_q, ud_q])
        # an implausible position is replaced by its prediction zd + e_hat, which the float
        # build rounds to float (one ulp of zd): that rounding enters like an input's
        st_u = _f32(st)
        i_e = sg.index(sg.STATE, "z_err_hat_m")
        st_u[:, i_e] += np.spacing(np.abs(r[:, 0]).astype(np.float32)).astype(float)
        e_u, s_u, d_u, _, _, ud_u = _py_update(_f32(prm), _f32(gains), st_u, _f32(y), _f32(r))
        u_all = np.column_stack([e_u, s_u, d_u, ud_u])
        same = stat_q == stat_p  # points within rounding of a limit may flip a clamp
        assert same.mean() > 0.999
        # a decision within float rounding of its threshold, reproduced by the graph in float
        compared = (stat_c[:, None], stat_p[:, None], np.zeros((N, 0)))
        fn = reference_controller().kernels.update
        same &= ~float_rounding_flips(fn, (prm, gains), (st, y, r), compared, same, (3,))
        tol = update_tolerance(p_all, q_all, u_all, reference_params())
        assert_float_close(c_all[same], p_all[same], tol[same], names)
        assert np.array_equal(stat_c[same], stat_p[same])


def test_a_status_flip_passes_only_when_float_arithmetic_gives_it():
    """``pamgen verify``'s seed 9 has one point whose pressure fault the float build raises from
    the rounding inside the step (the double reference does not): the graph evaluated in
    float32 gives the C's status there.  A status the float graph does not give is a failure."""
    from pamgen.verify.golden import Oracle

    oracle = Oracle(reference_params())
    st, y, r = update_inputs(oracle.params, oracle.gains, np.random.default_rng(9), 10_000)
    idx = [5167, 0, 1]
    st, y, r = st[idx], y[idx], r[idx]
    prm, gains = oracle.prm, oracle.gains
    cc = c_controller("float")
    stat_c = np.array([cc.update(prm, gains, st[i], y[i], r[i])[3] for i in range(3)])
    fn = reference_controller().kernels.update
    stat_p = np.asarray(fn.map(3)(prm, gains, st.T, y.T, r.T)[3]).ravel()
    assert stat_c[0] != stat_p[0] and np.array_equal(stat_c[1:], stat_p[1:])

    def flips_of(stat):
        compared = (stat[:, None], stat_p[:, None], np.zeros((3, 0)))
        return float_rounding_flips(fn, (prm, gains), (st, y, r), compared, np.ones(3, bool), (3,))

    flips = flips_of(stat_c)
    assert flips.tolist() == [True, False, False]
    # a P_FAULT the C would raise at point 1 where neither arithmetic does: not accepted
    wrong = stat_c + np.array([0.0, sg.status_bit("P_FAULT"), 0.0])
    flips = flips_of(wrong)
    assert flips.tolist() == [True, False, False]


@pytest.mark.parametrize("precision", PRECISIONS)
def test_output_kernel(precision):
    rng = np.random.default_rng(7)
    cc = c_controller(precision)
    prm = prm_vector()
    u_in = rng.uniform(-8, 8, N)
    st_in = rng.choice([0.0, 2.0, 4.0, 8.0, 16.0, 18.0, 64.0, 256.0], N)
    dr_in = rng.choice([0.0, 1.0], N)
    ud_in = rng.uniform(-8, 8, N)
    out_c = np.array([cc.output(prm, *x) for x in zip(u_in, st_in, dr_in, ud_in, strict=True)])
    f = reference_controller().kernels.output.map(N)
    u_p, s_p = (
        np.asarray(x).ravel()
        for x in f(prm, u_in[None, :], st_in[None, :], dr_in[None, :], ud_in[None, :])
    )
    if precision == "double":
        assert_double_close(out_c[:, :1], u_p[:, None], ["valve_V"])
    else:
        assert np.max(np.abs(out_c[:, 0] - u_p)) <= 2 * 6e-8 * 8
    assert np.array_equal(out_c[:, 1], s_p)


def _random_prm(rng, n):
    base = prm_vector()
    out = np.tile(base, (n, 1))
    names = [
        f.c_ref for f in __import__("pamgen.model.parameters", fromlist=["x"]).runtime_fields()
    ]

    def col(name):
        return names.index(name)

    out[:, col("load_mass_kg")] = rng.uniform(30, 120, n)
    out[:, col("load_viscous_friction_Ns_per_m")] = rng.uniform(0, 100, n)
    out[:, col("controller_force_loop_gain_per_s")] = rng.uniform(20, 120, n)
    for k in range(3):
        out[:, col(f"controller_tracking_poles_per_s[{k}]")] = -rng.uniform(5, 60, n)
    o1 = -rng.uniform(60, 200, n)
    o2 = np.where(rng.uniform(size=n) < 0.1, o1, -rng.uniform(60, 200, n))  # some repeated
    out[:, col("controller_observer_poles_per_s[0]")] = o1
    out[:, col("controller_observer_poles_per_s[1]")] = o2
    out[:, col("controller_velocity_observer_pole_per_s")] = -rng.uniform(100, 600, n)
    out[:, col("controller_sample_period_s")] = rng.choice([5e-4, 1e-3, 2e-3], n)
    return out


@pytest.mark.parametrize("precision", PRECISIONS)
def test_gain_functions_on_random_parameter_sets(precision):
    rng = np.random.default_rng(99)
    prms = _random_prm(rng, N)
    cc = c_controller(precision)
    g_c = np.array([cc.gains(p) for p in prms])
    f = reference_controller().kernels.gains.map(N)
    g_p = np.asarray(f(prms.T)).T
    names = [f"gain[{i}]" for i in range(g_p.shape[1])]
    if precision == "double":
        assert_double_close(g_c, g_p, names)
    else:
        g_q = np.asarray(f(_f32(prms).T)).T
        assert_float_close(g_c, g_p, float_tolerance(g_p, g_q), names)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_default_gains_equal_gain_function(precision):
    cc = c_controller(precision)
    baked = cc.symbol("default_gains", cc.n_gains)
    computed = cc.gains(cc.symbol("default_params", cc.n_prm))
    py = reference_controller().gains
    if precision == "double":
        assert_double_close(computed[None], py[None], ["gain"] * len(py))
        assert_double_close(baked[None], py[None], ["gain"] * len(py))
    else:
        assert np.array_equal(baked, _f32(py))
        assert np.all(np.abs(computed - py) <= 64 * 6e-8 * np.abs(py).max())


@pytest.mark.parametrize("precision", PRECISIONS)
def test_plant_rhs_kernel(precision):
    from pamgen.model.plant import build_plant_rhs

    rng = np.random.default_rng(3)
    c = reference_params().controller
    x = np.column_stack(
        [
            rng.uniform(1.02e5, 8.0e5, N),
            rng.uniform(c.z_min_m, c.z_max_m, N),
            rng.uniform(-0.5, 0.5, N),
        ]
    )
    u = rng.uniform(-5, 5, N)
    f = build_plant_rhs().map(N)
    p = prm_vector()
    cc = c_controller(precision)
    d_c = np.array([cc.plant(p, x[i], u[i]) for i in range(N)])
    d_p = np.asarray(f(p, x.T, u[None, :])).T
    names = [f"d{n}" for n, _ in PLANT_STATES]
    if precision == "double":
        assert_double_close(d_c, d_p, names)
    else:
        d_q = np.asarray(f(_f32(p), _f32(x).T, _f32(u)[None, :])).T
        assert_float_close(d_c, d_p, float_tolerance(d_p, d_q), names)


class _Tampered:
    """A build with one call of one wrapper's result changed (a printer's fault)."""

    def __init__(self, cc, method: str, point: int, change) -> None:
        self.cc, self.method, self.point, self.change, self.calls = cc, method, point, change, 0

    def __getattr__(self, name):
        real = getattr(self.cc, name)
        if name != self.method:
            return real

        def call(*args):
            res = real(*args)
            if self.calls == self.point:
                res = self.change(res)
            self.calls += 1
            return res

        return call


def _jerk_moved(delta: float):
    def change(res):
        ref_g, st, status = res
        ref_g = np.array(ref_g, float)
        ref_g[3] += delta
        return ref_g, st, status

    return change


def test_a_governor_value_off_passes_only_when_float_arithmetic_gives_it():
    """Seed 11 has one point where the tracker's jerk switches branch under the rounding inside
    the step: the governor's graph in float32 gives the C's value, and the check passes it.
    The same point moved once more, or a point moved that float arithmetic does not move, fail."""
    from pamgen.verify.golden import Oracle
    from pamgen.verify.governor_sil import check_ref_governor

    oracle, cc = Oracle(reference_params()), c_controller("float")
    res = check_ref_governor(cc, oracle, "float", seed=11)
    assert res.passed and res.properties["flips_from_float_rounding"] == 1
    for point, delta in ((5299, 0.05), (0, 1.0)):
        tampered = _Tampered(cc, "governor", point, _jerk_moved(delta))
        bad = check_ref_governor(tampered, oracle, "float", seed=11)
        assert not bad.passed, (point, bad.message)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_governor_at_rest_equals_its_step_and_a_value_off_fails(precision):
    """The test at rest equals its graph, and where it holds the at-rest kernel gives the
    governor's whole step's outputs (pam_ctrl_step runs it instead there); one fit time off
    by 0.1 ms, or a test at rest flipped, fails the check."""
    from pamgen.verify.golden import Oracle
    from pamgen.verify.governor_sil import check_ref_governor_rest

    oracle, cc = Oracle(reference_params()), c_controller(precision)
    res = check_ref_governor_rest(cc, oracle, precision, n=N)
    assert res.passed, res.message
    assert 0.2 * 2 * N < res.properties["at_rest"] < 0.5 * 2 * N

    def fit_off(res):
        ref_g, st, status = res
        st = np.array(st, float)
        st[6] += 1e-4
        return ref_g, st, status

    for method, change in (("governor_at_rest", fit_off), ("governor_rest", lambda r: 1.0 - r)):
        bad = check_ref_governor_rest(_Tampered(cc, method, 3, change), oracle, precision, n=N)
        assert not bad.passed, method


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_valve_flow_kernel_equals_its_graph_and_a_value_off_fails(precision):
    from pamgen.verify.golden import Oracle
    from pamgen.verify.valve_flow_sil import check_valve_flow

    oracle, cc = Oracle(reference_params()), c_controller(precision)
    res = check_valve_flow(cc, oracle, precision, n=N)
    assert res.passed, res.message
    assert res.properties["non_finite"] > 0
    off = _Tampered(cc, "valve_flow", 17, lambda f: np.array(f, float) * [1.0, 1.0 + 1e-4])
    bad = check_valve_flow(off, oracle, precision, n=600)
    assert not bad.passed


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_governor_idle_test_equals_its_graph_and_a_flip_fails(precision):
    """The idle test equals its graph at the idle, at-rest and moving points, and where it
    holds the governor's step (its graph and its C) passes the sample and keeps its state;
    one flipped test, or the C step moving the fit time at one idle point, fails."""
    from pamgen.verify.golden import Oracle
    from pamgen.verify.governor_sil import check_ref_governor_idle

    oracle, cc = Oracle(reference_params()), c_controller(precision)
    res = check_ref_governor_idle(cc, oracle, precision, n=N)
    assert res.passed, res.message
    assert 0.15 * 2 * N < res.properties["idle"] < 0.5 * 2 * N
    bad = check_ref_governor_idle(
        _Tampered(cc, "governor_idle", 3, lambda r: 1.0 - r), oracle, precision, n=N
    )
    assert not bad.passed

    def fit_off(res):  # the C step moving the fit time at an idle point
        ref_g, st, status = res
        st = np.array(st, float)
        st[6] -= 1e-4
        return ref_g, st, status

    bad = check_ref_governor_idle(_Tampered(cc, "governor", 3, fit_off), oracle, precision, n=N)
    assert not bad.passed and "C step" in bad.message
