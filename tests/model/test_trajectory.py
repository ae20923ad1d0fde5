"""Time-optimal planner: against Ruckig, limits, exact end state, the solve's bound, bad input."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from pamgen.model import traj_profile as tp
from pamgen.model.trajectory import (
    PLAN_SIZE,
    KinematicLimits,
    TrajectoryError,
    build_traj_eval,
    build_traj_plan,
    build_traj_replan,
    eval_plan,
    plan_field,
    plan_move,
    replan_move,
    sample_move,
    segment_durations,
)
from pamgen.verify.kernels_traj import planner_cases
from tests.support import traj_cases as tc

FIG5 = KinematicLimits(0.15, 0.5, 5.0)
HALF = tc.N_CASES // 2
REL = 1e-9

#: SX operations the C printer supports
ALLOWED_OPS = {
    getattr(ca, f"OP_{n}")
    for n in (
        "INPUT OUTPUT CONST ADD SUB MUL DIV NEG SQ TWICE INV ASSIGN SQRT EXP EXPM1 LOG POW "
        "CONSTPOW "
        "SIN COS TANH SINH FABS SIGN FMIN FMAX FLOOR LT LE EQ NE AND OR NOT IF_ELSE_ZERO"
    ).split()
}


def _inside(x: np.ndarray) -> np.ndarray:
    """Rows whose start state can keep every limit (no brake)."""
    v0, a0, vm, am, jm = x[:, 1], x[:, 2], x[:, 4], x[:, 5], x[:, 6]
    vs = v0 + a0 * np.abs(a0) / (2 * jm)
    return (np.abs(v0) <= vm) & (np.abs(a0) <= am) & (np.abs(vs) <= vm)


@pytest.mark.parametrize("moving", [False, True], ids=["rest", "moving"])
def test_duration_against_ruckig(moving: bool) -> None:
    """Never slower than Ruckig (x (1 + 1e-6) or 1 us), and Ruckig is never much slower."""
    x = planner_cases(7 + moving, HALF, moving)
    p = tc.plans(x)
    rk, _ = tc.ruckig_reference(7 + moving, HALF, moving)
    assert np.isfinite(rk).all()
    mine = p[:, -2]
    ok = (mine <= rk * (1 + 1e-6)) | (mine - rk <= 1e-6)
    assert ok.all(), x[~ok][:3]
    # time-optimal: Ruckig is time-optimal too, so the two agree (a shorter plan is a bug)
    np.testing.assert_allclose(mine, rk, rtol=1e-6, atol=1e-6)
    if moving:
        assert (~_inside(x)).sum() > HALF // 3  # the brake cases are well represented


@pytest.mark.parametrize("moving", [False, True], ids=["rest", "moving"])
def test_limits_respected_and_end_state_exact(moving: bool) -> None:
    x = planner_cases(7 + moving, HALF, moving)
    p = tc.plans(x)
    assert (p[:, -1] == 1.0).all()
    assert (tc.segments(p)["d"] >= 0).all()
    lim = x[:, 4:7]
    inside = _inside(x)
    # inside the limits from the start: everywhere
    pk = np.column_stack(tc.peaks(p[inside]))
    assert np.all(pk <= lim[inside] * (1 + REL)), np.max(pk / lim[inside], axis=0)
    # outside: after the brake (segments 2..) |a| and |jerk| are within, and |v| beyond v_max
    # only on the way back from the brake's end (Ruckig's brake ends once the velocity is
    # bound to return: v_b + a_b|a_b|/2j within +-v_max)
    out = ~inside
    pk = np.column_stack(tc.peaks(p[out], 2))
    v_b = np.abs(tc.segments(p[out])["v"][:, 2])
    assert np.all(pk[:, 1:] <= lim[out, 1:] * (1 + REL))
    assert np.all(pk[:, 0] <= np.maximum(lim[out, 0], v_b) * (1 + REL))
    # the jerk limit is reached (time-optimal) in every move that moves
    moves = np.abs(x[:, 3] - x[:, 0]) + np.abs(x[:, 1]) + np.abs(x[:, 2]) > 0
    assert np.all(tc.peaks(p[moves])[2] == lim[moves, 2])
    # end state: the exact integral of the segments lands on the target at rest
    e = tc.end_states(p)[:, -1]
    zs = np.max(np.abs(tc.segments(p)["z"] - x[:, 3:4]), axis=1) + 1e-3
    vs = tc.peaks(p)[0] + 1e-3
    assert np.all(np.abs(e[:, 0] - x[:, 3]) <= REL * zs)
    assert np.all(np.abs(e[:, 1]) <= REL * vs)
    assert np.all(np.abs(e[:, 2]) <= REL * lim[:, 1])
    # continuity: each segment starts where the previous one ended
    s, ends = tc.segments(p), tc.end_states(p)
    for k, f in enumerate(("z", "v", "a")):
        gap = np.abs(s[f][:, 1:] - ends[:, :-1, k])
        scale = (zs, vs, lim[:, 1])[k]
        assert np.all(gap <= REL * scale[:, None]), (f, gap.max())


def test_brake_matches_ruckig() -> None:
    """States outside the limits are braked exactly as Ruckig brakes them."""
    x = planner_cases(8, HALF, True)
    p = tc.plans(x)
    _, rk_brake = tc.ruckig_reference(8, HALF, True)
    d = tc.segments(p)["d"]
    np.testing.assert_allclose(d[:, 0] + d[:, 1], rk_brake, rtol=1e-9, atol=1e-12)
    assert (d[_inside(x), :2] == 0).all()


def test_solve_reaches_the_root_within_its_fixed_count() -> None:
    """The fixed-count solve: |P(lam) - D| <= 1e-12 x scale over random and edge cases."""
    rng = np.random.default_rng(11)
    n = 4000
    v0 = rng.uniform(-1, 1, n) * rng.choice([1.0, 1e-3, 0.0], n)
    a0 = rng.uniform(-1, 1, n) * rng.choice([1.0, 1e-3, 0.0], n)
    jm, am, vm = 10 ** rng.uniform(-1, 2, n), np.ones(n), 10 ** rng.uniform(-1, 0.5, n)
    vs = v0 + a0 * np.abs(a0) / (2 * jm)
    ok = (np.abs(vs) <= vm) & (np.abs(v0) <= vm)
    v0, a0, jm, vm = v0[ok], a0[ok], jm[ok], vm[ok]
    m = len(v0)
    d_sym = ca.SX.sym("d", 5)
    stop = tp.signed_stop_distance(d_sym[0], d_sym[1], d_sym[2], 1.0)
    d_stop = np.asarray(
        ca.Function("s", [d_sym], [stop]).map(m)(np.vstack([v0, a0, jm, am[:m], vm]))
    ).ravel()
    # D just above the direct stop (root at lam_0), tiny, large, and random offsets
    off = rng.choice([1e-12, 1e-9, 1e-6, 1e-3, 1.0, 30.0], m) * rng.uniform(0.5, 1, m)
    dist = d_stop + off
    main = tp.solve_family(d_sym[0], d_sym[1], d_sym[3], d_sym[2], 1.0, d_sym[4])
    f = ca.Function("m", [d_sym], [main.residual]).map(m)
    res = np.asarray(f(np.vstack([v0, a0, jm, dist, vm]))).ravel()
    scale = np.abs(dist) + np.abs(d_stop) + vm**2
    assert np.all(np.abs(res) <= 1e-12 * scale), np.max(np.abs(res) / scale)


def test_fig5_move_closed_form() -> None:
    """All three limits reached: T = D/v + v/a + a/j (hand calculation)."""
    p = plan_move(0.300, 0.050, FIG5)
    assert plan_field(p, "T_total") == pytest.approx(0.25 / 0.15 + 0.15 / 0.5 + 0.5 / 5.0)
    d = segment_durations(p)
    np.testing.assert_allclose(
        d, [0, 0, 0.1, 0.2, 0.1, 0.25 / 0.15 - 0.4, 0.1, 0.2, 0.1], atol=1e-12
    )
    s = sample_move(0.300, 0.050, FIG5, 1e-3, 4.0, t_start=0.5)
    assert s.z[0] == 0.300 and s.z[-1] == 0.050 and np.all(np.diff(s.z) <= 0.0)
    assert np.all(s.z[s.t <= 0.5] == 0.300)


@pytest.mark.parametrize(
    "dist,lim,expected",
    [
        (1e-4, (1.0, 1.0, 1.0), 4 * (1e-4 / 2) ** (1 / 3)),  # reaches neither v nor a
        # a and j, not v: D = a u (u + a/j), u = plateau + a/j, T = 2 (u + a/j)
        (1.0, (10.0, 1.0, 100.0), (-0.01 + math.sqrt(1e-4 + 4.0)) + 0.02),
        (1.0, (0.1, 10.0, 1.0), 1.0 / 0.1 + 2 * math.sqrt(0.1)),  # v and j, not a
    ],
)
def test_rest_to_rest_regimes(
    dist: float, lim: tuple[float, float, float], expected: float
) -> None:
    """Hand-derived durations of the three rest-to-rest regimes below the full 7 segments."""
    p = plan_move(0.0, dist, lim)
    assert plan_field(p, "T_total") == pytest.approx(expected, rel=1e-12)


def test_derivatives_consistent_and_continuous() -> None:
    for now, z1 in [((0.2, 0.3, -0.4), 0.1), ((0.0, -0.2, 0.9), 0.05), ((0.1, 0.0, 0.0), 0.3)]:
        p = replan_move(*now, z1, FIG5)
        tt = plan_field(p, "T_total")
        t = np.linspace(1e-4, tt - 1e-4, 4001)
        h = 1e-6
        r, rp, rm = eval_plan(p, t), eval_plan(p, t + h), eval_plan(p, t - h)
        num = (rp - rm) / (2 * h)
        for k in range(2):  # z' = v, v' = a (smooth); a' = jerk away from the jumps
            np.testing.assert_allclose(num[:, k], r[:, k + 1], atol=1e-6)
        jump = np.abs(r[:, 3] - np.roll(r[:, 3], 1)) > 1.0
        near = np.convolve(jump, np.ones(3), "same") > 0
        np.testing.assert_allclose(num[~near, 2], r[~near, 3], atol=1e-4)
        starts = np.cumsum(np.r_[0.0, segment_durations(p)])
        for b in starts:
            gap = np.abs(eval_plan(p, b + 1e-10) - eval_plan(p, b - 1e-10))[0, :3]
            assert np.all(gap <= [1e-9, 1e-9, 1e-8]), (b, gap)
        np.testing.assert_array_equal(eval_plan(p, [tt, tt + 10.0]), [[z1, 0, 0, 0]] * 2)
        np.testing.assert_allclose(eval_plan(p, -1.0), [[now[0], now[1], now[2], 0.0]])


def test_retarget_mid_move_continues_smoothly() -> None:
    p1 = plan_move(0.3, 0.05, FIG5)
    r = eval_plan(p1, 1.2).ravel()
    p2 = replan_move(r[0], r[1], r[2], 0.2, FIG5)
    np.testing.assert_allclose(eval_plan(p2, 0.0).ravel()[:3], r[:3], atol=1e-15)
    pk = np.column_stack(tc.peaks(p2[None, :]))
    assert np.all(pk <= np.array([0.15, 0.5, 5.0]) * (1 + REL))


def test_zero_length_move() -> None:
    p = plan_move(0.15, 0.15, FIG5)
    assert plan_field(p, "valid") == 1.0 and plan_field(p, "T_total") == 0.0
    np.testing.assert_array_equal(
        eval_plan(p, np.linspace(-1, 1, 11)), np.tile([0.15, 0, 0, 0], (11, 1))
    )


def test_symbolic_plan_flags_invalid_input_and_holds() -> None:
    """Non-finite, non-positive, denormal and absurd limits or states: valid = 0, hold z0."""
    f = build_traj_replan()
    bad = [
        (0.15, 0.5, 1e-310),
        (0.15, -0.5, 5.0),
        (0.0, 0.5, 5.0),
        (0.15, 0.5, math.inf),
        (math.nan, 0.5, 5.0),
        (0.15, 1e30, 5.0),
    ]
    for lim in bad:
        for now, z1 in [([0.3, 0.0, 0.0, 0.0], 0.05), ([0.3, 0.1, 0.2, 0.0], 0.05)]:
            p = np.asarray(f(now, z1, *lim), float).ravel()
            assert np.all(np.isfinite(p)) and plan_field(p, "valid") == 0.0
            assert plan_field(p, "T_total") == 0.0 and plan_field(p, "z1") == 0.3
            np.testing.assert_array_equal(eval_plan(p, [0.0, 1.0]), [[0.3, 0, 0, 0]] * 2)
    for now, z1 in [
        ([math.nan, 0, 0, 0], 0.1),
        ([0.3, math.inf, 0, 0], 0.1),
        ([0.3, 0, 0, 0], math.nan),
    ]:
        p = np.asarray(f(now, z1, 0.15, 0.5, 5.0), float).ravel()
        assert plan_field(p, "valid") == 0.0 and np.all(np.isfinite(p))
    p = np.asarray(build_traj_plan()(0.3, 0.05, 0.15, 0.5, 1e-310), float).ravel()
    assert plan_field(p, "valid") == 0.0 and plan_field(p, "z1") == 0.3


def test_nan_time_gives_nan_reference() -> None:
    p = plan_move(0.3, 0.05, FIG5)
    r = eval_plan(p, [math.nan, math.inf, -math.inf, 1.0])
    assert np.isnan(r[:3]).all() and np.isfinite(r[3]).all()


@pytest.mark.parametrize("name", ["v_max", "a_max", "j_max"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, 1e-310, 1e9])
def test_invalid_limits_name_the_argument(name: str, bad: float) -> None:
    kw = {"v_max": 0.15, "a_max": 0.5, "j_max": 5.0, name: bad}
    with pytest.raises(TrajectoryError, match=name):
        KinematicLimits(**kw)
    with pytest.raises(TrajectoryError, match=name):
        plan_move(0.1, 0.2, tuple(kw.values()))


def test_invalid_other_arguments() -> None:
    with pytest.raises(TrajectoryError, match="z1"):
        plan_move(0.1, math.nan, FIG5)
    with pytest.raises(TrajectoryError, match="a0"):
        replan_move(0.1, 0.0, math.inf, 0.2, FIG5)
    with pytest.raises(TrajectoryError, match="Ts"):
        sample_move(0.1, 0.2, FIG5, 0.0, 1.0)
    with pytest.raises(TrajectoryError, match="t_end"):
        sample_move(0.1, 0.2, FIG5, 1e-3, -1.0)
    with pytest.raises(TrajectoryError, match="limits"):
        plan_move(0.1, 0.2, (1.0, 2.0))  # type: ignore[arg-type]


def test_functions_are_printable_sx() -> None:
    for fn in (build_traj_plan(), build_traj_replan(), build_traj_eval()):
        assert fn.is_a("SXFunction")
        ops = {fn.instruction_id(k) for k in range(fn.n_instructions())}
        assert ops <= ALLOWED_OPS
    assert build_traj_plan().nnz_out(0) == PLAN_SIZE
    assert build_traj_eval().nnz_out(0) == 4
