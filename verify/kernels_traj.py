"""The planner's, the truth plant's and the equilibrium's kernels against their symbolic functions.

As :mod:`pamgen.verify.kernels` (which lists them in ``KERNEL_CHECKS``): CasADi's evaluator of
the same SX graph on the Python side, the compiled code through ctypes on the C side, seeded
random points.  The planner is checked on its whole documented input domain (rest-to-rest and
moving starts), each plan's entries within :data:`ROW_ULPS` float roundoffs of that plan's own
magnitudes (:func:`row_tolerance`).
"""

from __future__ import annotations

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.model.traj_domain import rig_moves
from pamgen.model.trajectory import PLAN_FIELDS, build_traj_eval, build_traj_replan
from pamgen.model.truth.plant import build_truth_step
from pamgen.model.truth.setup import equilibrium_pressure
from pamgen.verify.golden import Oracle
from pamgen.verify.report import CheckResult, result_of
from pamgen.verify.tolerances import (
    EPS_F,
    compare,
    compare_double,
    f32,
    float_tolerance,
)

#: seeded random points per kernel
N_POINTS = 10_000
#: float ulps of a plan's own magnitudes allowed per entry (see :func:`row_tolerance`)
ROW_ULPS = 1024.0


def planner_cases(seed: int, n: int, moving: bool) -> np.ndarray:
    """Rows ``[z0, v0, a0, z1, v_max, a_max, j_max]`` of seeded planner cases.

    A fifth of the moves are short (|D| < 1 mm, neither v nor a reached); moving states are
    drawn up to 1.5x the limits, so about half of them start outside (brake first).
    """
    rng = np.random.default_rng(seed)
    z0, z1, vm, am, jm = rig_moves(rng, n)
    if moving:
        v0, a0 = vm * rng.uniform(-1.5, 1.5, n), am * rng.uniform(-1.5, 1.5, n)
    else:
        v0, a0 = np.zeros(n), np.zeros(n)
    return np.column_stack([z0, v0, a0, z1, vm, am, jm])


def replan_args(n: int) -> np.ndarray:
    """Half rest-to-rest (zero jerk, a fifth zero-length), half from moving states."""
    x = np.vstack([planner_cases(123, n // 2, False), planner_cases(124, n - n // 2, True)])
    x[: n // 20, 3] = x[: n // 20, 0]
    return x


def row_tolerance(plan: np.ndarray) -> np.ndarray:
    """ROW_ULPS float unit roundoffs of the largest time, position, velocity... *of each plan*.

    A plan's entries come from sums of terms as large as its own excursion: a start far
    outside the limits with a small jerk limit brakes for minutes and overshoots by km, and
    its float plan is then exact only to a few ulps of those magnitudes (docs/trajectory.md).
    """
    kinds = [f[0].split("_")[-1] for f in PLAN_FIELDS[:-3]] + ["z", "t", "valid"]
    out = np.zeros_like(plan)
    for kind in set(kinds):
        cols = [i for i, k in enumerate(kinds) if k == kind]
        if kind == "z":
            mag = np.max(np.abs(plan[:, cols] - plan[:, [-3]]), axis=1) + np.abs(plan[:, -3])
        else:
            mag = np.max(np.abs(plan[:, cols]), axis=1)
        out[:, cols] = ROW_ULPS * EPS_F * mag[:, None]
    return out


def check_traj_replan_eval(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS
) -> CheckResult:
    """``<prefix>_traj_replan`` and ``_traj_eval`` on rest-to-rest and moving starts."""
    x = replan_args(n)
    now = np.column_stack([x[:, :3], np.zeros(n)])
    plan_c = np.array([cc.traj_replan(now[i], *x[i, 3:]) for i in range(n)])
    fp = build_traj_replan().map(n)

    def py(xx: np.ndarray) -> np.ndarray:
        nw = np.column_stack([xx[:, :3], np.zeros(len(xx))])
        return np.asarray(fp(nw.T, *(xx[:, i][None, :] for i in range(3, 7)))).T

    plan_p = py(x)
    names = [f[0] for f in PLAN_FIELDS]
    t = np.random.default_rng(5).uniform(-0.1, 1.1, n) * plan_p[:, -2]
    fe = build_traj_eval().map(n)
    ref_p = np.asarray(fe(plan_p.T, t[None, :])).T
    ref_c = np.array([cc.traj_eval(plan_p[i], t[i]) for i in range(n)])
    rnames = ["z", "zdot", "zddot", "zdddot"]
    name = f"sil.{precision}.traj_replan_eval"
    if precision == "double":
        parts = {
            "plan": compare_double(plan_c, plan_p, names),
            "eval": compare_double(ref_c, ref_p, rnames),
        }
        return result_of(name, parts, {"plans": n})
    plan_q = py(f32(x))
    tol = float_tolerance(plan_p, plan_q) + row_tolerance(plan_p)
    # rows whose excursion dwarfs the workspace (a start far outside the limits braked with a
    # small jerk limit: tens of metres and minutes) are ill-conditioned in float: only checked
    # to be finite and valid (docs/trajectory.md, "Precision")
    wild = row_tolerance(plan_p)[:, -3] > ROW_ULPS * EPS_F * 10.0
    ref_q = np.asarray(fe(f32(plan_p).T, f32(t)[None, :])).T
    parts = {
        "plan": compare(plan_c[~wild], plan_p[~wild], tol[~wild], names, "C(float)"),
        "eval": compare(ref_c, ref_p, float_tolerance(ref_p, ref_q), rnames, "C(float)"),
    }
    res = result_of(name, parts, {"plans": n, "ill_conditioned_plans": int(wild.sum())})
    if not (np.isfinite(plan_c[wild]).all() and (plan_c[wild, -1] == 1.0).all()):
        res.passed, res.message = False, "an ill-conditioned float plan is not finite and valid"
    if wild.mean() >= 0.08:
        res.passed, res.message = False, f"{wild.sum()} of {n} float plans ill-conditioned"
    return res


def check_traj_plan(cc: GeneratedController, oracle: Oracle, precision: str) -> CheckResult:
    """``<prefix>_traj_plan``: the replan from rest, invalid limits, a NaN time.

    The plan equals the replan from rest; an invalid limit gives an invalid plan; a NaN time
    evaluates to NaN.
    """
    problems = []
    for z0, z1, v, a, j in [(0.3, 0.05, 0.15, 0.5, 5.0), (0.1, 0.1003, 1.0, 2.0, 3.0)]:
        p1, p2 = cc.traj_plan(z0, z1, v, a, j), cc.traj_replan([z0, 0, 0, 0], z1, v, a, j)
        if not np.array_equal(p1, p2):
            problems.append(f"plan({z0}, {z1}, ...) != replan from rest")
    bad = cc.traj_plan(0.3, 0.05, 0.15, 0.5, 1e-310)
    if not (bad[-1] == 0.0 and bad[-2] == 0.0 and np.isfinite(bad).all()):
        problems.append("a zero jerk limit does not give a finite invalid plan")
    if not np.isnan(cc.traj_eval(cc.traj_plan(0.3, 0.05, 0.15, 0.5, 5.0), float("nan"))).all():
        problems.append("traj_eval at NaN time is not NaN")
    msg = "; ".join(problems) or "plan = replan from rest; invalid limits and NaN time handled"
    return CheckResult(f"sil.{precision}.traj_plan", not problems, msg, {"cases": 4})


def check_truth_rk4_step(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 321
) -> CheckResult:
    """``<prefix>_truth_rk4_step``: one RK4 step of the truth plant with the spool lag."""
    rng = np.random.default_rng(seed)
    x = np.column_stack(
        [
            rng.uniform(1.1e5, 7.9e5, n),
            rng.uniform(0.02, 0.305, n),
            rng.uniform(-0.4, 0.4, n),
            rng.uniform(-5, 5, n),
        ]
    )
    u, mass, tau, h = (
        rng.uniform(-5, 5, n),
        rng.uniform(30, 120, n),
        rng.uniform(1e-3, 5e-3, n),
        1e-4,
    )
    prm = oracle.prm
    x_c = np.array([cc.truth_step(x[i], u[i], prm, mass[i], tau[i], h) for i in range(n)])
    f = build_truth_step(1).map(n)
    x_p = np.asarray(f(x.T, u[None, :], prm, mass[None, :], tau[None, :], h)).T
    names = ["p", "z", "zdot", "u_spool"]
    name = f"sil.{precision}.truth_rk4_step"
    if precision == "double":
        return result_of(name, {"state": compare_double(x_c, x_p, names)})
    x_q = np.asarray(
        f(
            f32(x).T,
            f32(u)[None, :],
            f32(prm),
            f32(mass)[None, :],
            f32(tau)[None, :],
            float(np.float32(h)),
        )
    ).T
    return result_of(
        name, {"state": compare(x_c, x_p, float_tolerance(x_p, x_q), names, "C(float)")}
    )


def check_equilibrium_pressure(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = 200, seed: int = 7
) -> CheckResult:
    """``<prefix>_equilibrium_pressure`` against the Python reference (model.truth_setup)."""
    rng = np.random.default_rng(seed)
    c = oracle.params.controller
    z, m = rng.uniform(c.z_min_m, c.z_max_m, n), rng.uniform(20.0, 95.0, n)
    got = np.array(
        [cc.equilibrium_pressure(oracle.prm, zi, mi) for zi, mi in zip(z, m, strict=True)]
    )
    want = np.array(
        [equilibrium_pressure(oracle.params, zi, mi) for zi, mi in zip(z, m, strict=True)]
    )
    rel = 1e-13 if precision == "double" else 16 * EPS_F
    cmp = compare(got[:, None], want[:, None], rel * np.abs(want)[:, None], ["p_Pa"])
    return result_of(f"sil.{precision}.equilibrium_pressure", {"pressure": cmp})


#: the kernel checks, in report order
