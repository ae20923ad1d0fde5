"""Point-to-point planner: derivatives, continuity, limits, regimes, validation."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from pamgen.model.trajectory import (
    ACC_PEAK,
    JERK_PEAK,
    PLAN_FIELDS,
    PLAN_SIZE,
    KinematicLimits,
    TrajectoryError,
    build_traj_eval,
    build_traj_plan,
    eval_plan,
    plan_field,
    plan_move,
    ramp_shape,
    sample_move,
)

FIG5 = KinematicLimits(0.15, 0.5, 5.0)

#: SX operations the C printer supports
ALLOWED_OPS = {
    getattr(ca, f"OP_{n}")
    for n in (
        "INPUT OUTPUT CONST ADD SUB MUL DIV NEG SQ TWICE INV ASSIGN SQRT EXP EXPM1 LOG POW "
        "CONSTPOW "
        "SIN COS TANH SINH FABS SIGN FMIN FMAX FLOOR LT LE EQ NE AND OR NOT IF_ELSE_ZERO"
    ).split()
}

# (z0, z1, limits, expected regime)
CASES = [
    (0.300, 0.050, FIG5, "cruise"),  # Fig. 5, a-limited ramps
    (0.050, 0.300, FIG5, "cruise"),  # upward
    (0.05, 0.30, KinematicLimits(0.2, 5.0, 2.0), "cruise"),  # j-limited ramps
    (0.20, 0.19, FIG5, "short"),  # short, a-limited
    (0.20, 0.2005, KinematicLimits(0.15, 5.0, 1.0), "short"),  # short, j-limited
    (0.05, 0.30, KinematicLimits(1.0, 0.5, 5.0), "short"),  # v_max never reached
]


def fields(plan: np.ndarray) -> dict[str, float]:
    return {name: float(plan[i]) for i, (name, _, _) in enumerate(PLAN_FIELDS)}


def peak_times(f: dict[str, float]) -> np.ndarray:
    """Analytic peak instants of |a| and |j| on both ramps."""
    ta, tt = f["T_a"], f["T_total"]
    rel = np.array([0.5, 0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)]) * ta
    return np.concatenate([rel, tt - rel])


def test_ramp_shape_peaks() -> None:
    tau = np.linspace(0.0, 1.0, 200001)
    S, s, d1, d2 = ramp_shape(tau)
    assert S[-1] == pytest.approx(0.5) and s[-1] == pytest.approx(1.0)
    assert d1.max() == pytest.approx(ACC_PEAK, rel=1e-9)
    assert np.abs(d2).max() == pytest.approx(JERK_PEAK, rel=1e-9)
    assert JERK_PEAK == pytest.approx(5.7735, rel=1e-5)
    # derivatives of the pieces are consistent
    h = 1e-6
    t0 = np.linspace(0.1, 0.9, 9)
    for k in range(3):
        num = (ramp_shape(t0 + h)[k] - ramp_shape(t0 - h)[k]) / (2 * h)
        np.testing.assert_allclose(num, ramp_shape(t0)[k + 1], atol=1e-7)
    # zero acceleration and jerk at both ends
    for end in (0.0, 1.0):
        assert ramp_shape(end)[2] == pytest.approx(0.0, abs=1e-12)
        assert ramp_shape(end)[3] == pytest.approx(0.0, abs=1e-12)


def test_fig5_move() -> None:
    f = fields(plan_move(0.300, 0.050, FIG5))
    assert 2.0 <= f["T_total"] <= 3.0
    assert f["v_c"] == pytest.approx(0.15)
    assert f["T_a"] == pytest.approx(1.875 * 0.15 / 0.5)  # acceleration-limited
    assert f["T_total"] == pytest.approx(0.25 / 0.15 + f["T_a"])  # D / v_max + T_a
    s = sample_move(0.300, 0.050, FIG5, 1e-3, 6.0, t_start=0.5)
    assert s.t.size == 6001 and s.ref.shape == (6001, 4)
    assert s.z[0] == 0.300 and s.z[-1] == 0.050
    assert np.all(np.diff(s.z) <= 0.0)
    assert np.all(s.z[s.t <= 0.5] == 0.300)


@pytest.mark.parametrize("z0,z1,lim,regime", CASES)
def test_limits_respected_and_reached(
    z0: float, z1: float, lim: KinematicLimits, regime: str
) -> None:
    plan = plan_move(z0, z1, lim)
    f = fields(plan)
    t = np.concatenate([np.linspace(-0.1, f["T_total"] + 0.1, 40001), peak_times(f)])
    r = eval_plan(plan, t)
    peaks = np.abs(r[:, 1:]).max(axis=0)
    bounds = np.array([lim.v_max, lim.a_max, lim.j_max])
    assert np.all(peaks <= bounds * (1 + 1e-9))
    assert np.any(peaks >= bounds * (1 - 1e-9)), peaks / bounds
    if regime == "cruise":
        assert f["T_c"] > 0.0 and f["v_c"] == lim.v_max
    else:
        assert f["T_c"] == pytest.approx(0.0, abs=1e-12) and f["v_c"] < lim.v_max
        assert f["v_c"] * f["T_a"] == pytest.approx(abs(z1 - z0), rel=1e-12)


@pytest.mark.parametrize("z0,z1,lim,regime", CASES)
def test_derivatives_consistent(z0: float, z1: float, lim: KinematicLimits, regime: str) -> None:
    plan = plan_move(z0, z1, lim)
    f = fields(plan)
    h = 1e-5
    t = np.linspace(-0.05, f["T_total"] + 0.05, 3001)
    r, rp, rm = eval_plan(plan, t), eval_plan(plan, t + h), eval_plan(plan, t - h)
    num = (rp - rm) / (2 * h)  # central difference, error ~ h^2 f'''/6
    scale = np.array([lim.v_max, lim.a_max, lim.j_max])
    # the jerk has kinks at the phase boundaries (snap jumps by up to 2 x 60 v_c / T_a^3)
    snap = 60.0 * f["v_c"] / f["T_a"] ** 3
    tol = 1e-5 * scale + np.array([0.0, 0.0, snap * h])
    for k in range(3):
        err = np.abs(num[:, k] - r[:, k + 1]).max()
        assert err <= tol[k], (k, err, tol[k])
    # integrate jerk -> acceleration and acceleration -> velocity (trapezoid on a fine grid)
    tf = np.linspace(-0.01, f["T_total"] + 0.01, 200001)
    rf = eval_plan(plan, tf)
    dt = np.diff(tf)
    for k in (3, 2):
        integ = np.concatenate([[0.0], np.cumsum(0.5 * (rf[1:, k] + rf[:-1, k]) * dt)])
        np.testing.assert_allclose(
            integ + rf[0, k - 1], rf[:, k - 1], atol=1e-6 * scale[k - 2] + 1e-12
        )


@pytest.mark.parametrize("z0,z1,lim,regime", CASES)
def test_continuity_at_phase_boundaries(
    z0: float, z1: float, lim: KinematicLimits, regime: str
) -> None:
    plan = plan_move(z0, z1, lim)
    f = fields(plan)
    eps = 1e-9
    snap = 60.0 * f["v_c"] / f["T_a"] ** 3  # |s'''| <= 60 bounds the jerk's slope
    tol = np.array([lim.v_max, lim.a_max, lim.j_max, snap]) * 4 * eps + 1e-13
    for b in (0.0, f["T_a"], f["T_a"] + f["T_c"], f["T_total"]):
        jump = np.abs(eval_plan(plan, b + eps) - eval_plan(plan, b - eps)).ravel()
        assert np.all(jump <= tol), (b, jump, tol)


@pytest.mark.parametrize("z0,z1,lim,regime", CASES)
def test_start_and_end_exact_at_rest(
    z0: float, z1: float, lim: KinematicLimits, regime: str
) -> None:
    plan = plan_move(z0, z1, lim)
    tt = plan_field(plan, "T_total")
    r = eval_plan(plan, [-10.0, -1e-12, 0.0, tt, tt + 1e-12, tt + 100.0])
    np.testing.assert_array_equal(r[:3], [[z0, 0, 0, 0]] * 3)
    np.testing.assert_array_equal(r[3:], [[z1, 0, 0, 0]] * 3)


def test_zero_length_move() -> None:
    plan = plan_move(0.15, 0.15, FIG5)
    f = fields(plan)
    assert f["valid"] == 1.0 and f["T_total"] == 0.0 and f["v_c"] == 0.0
    r = eval_plan(plan, np.linspace(-1, 1, 101))
    assert np.all(np.isfinite(r))
    np.testing.assert_array_equal(r, np.tile([0.15, 0, 0, 0], (101, 1)))


def test_up_and_down_moves_mirror() -> None:
    up, down = plan_move(0.1, 0.2, FIG5), plan_move(0.2, 0.1, FIG5)
    np.testing.assert_array_equal(up[2:], down[2:])
    t = np.linspace(-0.1, plan_field(up, "T_total") + 0.1, 501)
    ru, rd = eval_plan(up, t), eval_plan(down, t)
    np.testing.assert_allclose(ru[:, 0] - 0.1, 0.2 - rd[:, 0], atol=1e-15)
    np.testing.assert_allclose(ru[:, 1:], -rd[:, 1:], atol=1e-12)
    assert np.all(ru[:, 1] >= 0.0) and np.all(rd[:, 1] <= 0.0)


def test_randomised_moves() -> None:
    rng = np.random.default_rng(20240531)
    for _ in range(60):
        z0, z1 = rng.uniform(0.02, 0.305, 2)
        if rng.random() < 0.3:  # include very short moves
            z1 = z0 + rng.uniform(-1e-3, 1e-3)
        lim = KinematicLimits(*(10.0 ** rng.uniform([-2, -1.5, -0.5], [0, 0.5, 2])))
        plan = plan_move(z0, z1, lim)
        f = fields(plan)
        assert f["T_total"] == pytest.approx(2 * f["T_a"] + f["T_c"])
        assert f["v_c"] * (f["T_a"] + f["T_c"]) == pytest.approx(abs(z1 - z0), rel=1e-9)
        t = np.concatenate([np.linspace(0.0, f["T_total"], 4001), peak_times(f)])
        r = eval_plan(plan, t)
        peaks = np.abs(r[:, 1:]).max(axis=0)
        bounds = np.array([lim.v_max, lim.a_max, lim.j_max])
        assert np.all(peaks <= bounds * (1 + 1e-9))
        assert np.any(peaks >= bounds * (1 - 1e-9))
        zs = r[np.argsort(t), 0]
        assert np.all(np.sign(z1 - z0) * np.diff(zs) >= -1e-15)  # monotone
        end = eval_plan(plan, [0.0, f["T_total"]])
        assert end[0, 0] == z0 and end[1, 0] == z1


@pytest.mark.parametrize("name", ["v_max", "a_max", "j_max"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_invalid_limits_name_the_argument(name: str, bad: float) -> None:
    kw = {"v_max": 0.15, "a_max": 0.5, "j_max": 5.0, name: bad}
    with pytest.raises(TrajectoryError, match=name):
        KinematicLimits(**kw)
    with pytest.raises(TrajectoryError, match=name):
        plan_move(0.1, 0.2, tuple(kw.values()))


def test_invalid_other_arguments() -> None:
    with pytest.raises(TrajectoryError, match="z1"):
        plan_move(0.1, math.nan, FIG5)
    with pytest.raises(TrajectoryError, match="Ts"):
        sample_move(0.1, 0.2, FIG5, 0.0, 1.0)
    with pytest.raises(TrajectoryError, match="t_end"):
        sample_move(0.1, 0.2, FIG5, 1e-3, -1.0)
    with pytest.raises(TrajectoryError, match="limits"):
        plan_move(0.1, 0.2, (1.0, 2.0))  # type: ignore[arg-type]


def test_symbolic_plan_flags_invalid_input_and_holds() -> None:
    plan_fn = build_traj_plan()
    for args in [
        (0.1, 0.2, 0.15, -0.5, 5.0),
        (0.1, 0.2, 0.0, 0.5, 5.0),
        (0.1, math.nan, 0.15, 0.5, 5.0),
        (0.1, 0.2, 0.15, 0.5, math.inf),
    ]:
        plan = np.asarray(plan_fn(*args), float).ravel()
        assert np.all(np.isfinite(plan))
        f = fields(plan)
        assert f["valid"] == 0.0 and f["z1"] == 0.1 and f["T_total"] == 0.0
        r = eval_plan(plan, [-1.0, 0.0, 0.5, 10.0])
        np.testing.assert_array_equal(r, np.tile([0.1, 0, 0, 0], (4, 1)))


def test_sample_grid() -> None:
    s = sample_move(0.2, 0.1, FIG5, 1e-3, 0.0105)
    np.testing.assert_allclose(s.t, np.arange(11) * 1e-3)
    assert sample_move(0.2, 0.1, FIG5, 1e-3, 0.01).t.size == 11  # t_end on the grid
    s2 = sample_move(0.2, 0.1, FIG5, 1e-3, 4.0, t_start=1.0)
    ref = eval_plan(s2.plan, s2.t - 1.0)
    np.testing.assert_array_equal(s2.ref, ref)
    assert not s2.moving[s2.t <= 1.0].any() and s2.moving[(s2.t > 1.01) & (s2.t < 2.2)].all()


def test_functions_are_printable_sx() -> None:
    for fn in (build_traj_plan(), build_traj_eval()):
        assert fn.is_a("SXFunction")
        ops = {fn.instruction_id(k) for k in range(fn.n_instructions())}
        assert ops <= ALLOWED_OPS
    assert build_traj_plan().nnz_out(0) == PLAN_SIZE
    assert build_traj_eval().nnz_out(0) == 4
