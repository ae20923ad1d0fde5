"""Every generated kernel against its symbolic function on seeded random points.

The Python side is CasADi's own evaluator of the same SX graph;
the C side is the compiled code called through ctypes.  Each check returns a
:class:`~pamgen.verify.report.CheckResult` with the figures; ``details`` of the sample (e.g.
which status bits it exercised) are in its properties for the tests to assert on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.model import signals as sg
from pamgen.model.gains import split_gains
from pamgen.model.parameters import RigParams, runtime_fields
from pamgen.model.plant import PLANT_STATES, build_plant_rhs
from pamgen.verify.float_flips import float_rounding_flips
from pamgen.verify.golden import Oracle
from pamgen.verify.governor_sil import (
    check_ref_governor,
    check_ref_governor_idle,
    check_ref_governor_rest,
)
from pamgen.verify.kernels_traj import (
    N_POINTS,
    check_equilibrium_pressure,
    check_traj_plan,
    check_traj_replan_eval,
    check_truth_rk4_step,
)
from pamgen.verify.report import CheckResult, result_of
from pamgen.verify.startup import check_startup_update
from pamgen.verify.tolerances import (
    EPS_F,
    compare,
    compare_double,
    compare_exact,
    f32,
    float_tolerance,
    scale_of,
)
from pamgen.verify.valve_flow_sil import check_valve_flow


def update_inputs(
    params: RigParams, gains: np.ndarray, rng: np.random.Generator, n: int, outside: float = 0.0
) -> tuple[np.ndarray, ...]:
    """Random points of the operating envelope with consistent estimator states.

    The position estimate is near the measurement, rho = x_hat - H zdot_hat (eq. 32) for
    plausible force and disturbance estimates, the pressure prediction near the measurement;
    and a tenth of the samples implausible (position or pressure off its prediction).  A share
    ``outside`` of the positions lies 2-6 mm outside the operating range (the bounded return);
    with ``outside`` = 0 no draw is spent on it.
    """
    c = params.controller
    h2, h4 = split_gains(gains)["H"]
    zd = rng.uniform(c.z_min_m + 2e-3, c.z_max_m - 2e-3, n)
    e = rng.uniform(-1e-3, 1e-3, n)
    if outside > 0.0:
        out = rng.uniform(0, 1, n) < outside
        above = rng.uniform(0, 1, n) < 0.5
        zd[out] = np.where(above, c.z_max_m - 1e-3, c.z_min_m + 1e-3)[out]
        e[out] = (np.where(above, 1.0, -1.0) * rng.uniform(3e-3, 7e-3, n))[out]
    y = np.column_stack([zd + e, rng.uniform(1.2e5, 8.0e5, n)])
    r = np.column_stack(
        [zd, rng.uniform(-0.3, 0.3, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)]
    )
    v = r[:, 1] + rng.uniform(-1e-2, 1e-2, n)
    est = np.column_stack([e + rng.normal(0, 2e-5, n), v, r[:, 2] + rng.uniform(-0.1, 0.1, n)])
    zd_prev = zd - r[:, 1] * 1e-3
    est[:, 0] += zd - zd_prev  # the error estimate is relative to the previous reference
    p_pred = y[:, 1] + rng.normal(0, 500.0, n)
    off = rng.uniform(0, 1, n) < 0.1
    p_pred[off] += rng.choice([-1, 1], off.sum()) * rng.uniform(1e4, 1e5, off.sum())
    est[off[::-1], 0] += 5e-3
    age = rng.integers(0, 3, (n, 2)).astype(float)
    st = np.column_stack(
        [
            rng.uniform(-200, 200, n) - h2 * v,
            rng.uniform(-400, 400, n) - h4 * v,
            est,
            zd_prev,
            p_pred,
            age,
            rng.uniform(-1.0, 1.0, n),  # hys_dir
            supervision_draws(rng, y[:, 0], v),
        ]
    )
    return st, y, r


def supervision_draws(rng: np.random.Generator, z_meas: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Random supervision state (model.supervision) at readings ``z_meas``, velocities ``v``.

    A tenth of the encoder readings repeat the previous one (frozen while moving); some
    counters, allowances, CUSUM statistics and faults are set; every mode is drawn.

    Parameters
    ----------
    rng : numpy.random.Generator
        Random generator.
    z_meas, v : numpy.ndarray
        The points' encoder readings (m) and estimated velocities (m/s).

    Returns
    -------
    numpy.ndarray
        ``(n, 15)``: the STATE fields from ``z_meas_prev_m`` to ``p_step_out_Pa``.
    """
    n = len(z_meas)
    z_prev = np.where(rng.uniform(0, 1, n) < 0.1, z_meas, z_meas - v * 1e-3)
    frozen_n = np.where(rng.uniform(0, 1, n) < 0.05, rng.integers(1, 150, n), 0)
    mode = rng.choice([0.0, 1.0, 2.0, 3.0], n, p=[0.85, 0.1, 0.03, 0.02])
    # set-point voltages over and beyond the valve's range (-5..5 V on the reference rig)
    u_cmd = rng.uniform(-6.0, 6.0, n)
    return np.column_stack(
        [
            z_prev,
            frozen_n.astype(float),
            rng.uniform(30.0, 3000.0, n),  # p_allow
            rng.uniform(0.0, 2.0e6, n) * (rng.uniform(0, 1, n) < 0.5),  # rate envelope
            rng.uniform(0.0, 2500.0, n),  # CUSUM up
            rng.uniform(0.0, 2500.0, n),  # CUSUM down
            (rng.uniform(0, 1, n) < 0.05).astype(float),  # p_fault
            (rng.uniform(0, 1, n) < 0.05).astype(float),  # z_fault
            mode,
            rng.uniform(-0.2, 0.2, n) * (mode == 1.0),  # stop velocity
            u_cmd,
            u_cmd + rng.uniform(-2.0, 2.0, n),  # the spool behind it
            rng.uniform(-3000.0, 2000.0, n),  # the commanded flow's pressure change
            rng.uniform(0.0, 2000.0, n),  # at full inflow
            rng.uniform(-3000.0, 0.0, n),  # at full outflow
        ]
    )


def _py_update(
    oracle: Oracle,
    prm: np.ndarray,
    gains: np.ndarray,
    st: np.ndarray,
    y: np.ndarray,
    r: np.ndarray,
) -> tuple:
    f = oracle.rc.kernels.update.map(len(st))
    res = f(prm, gains, st.T, y.T, r.T)
    return tuple(np.asarray(x).T if k < 3 else np.asarray(x).ravel() for k, x in enumerate(res))


def check_ctrl_update(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 20261213
) -> CheckResult:
    """``<prefix>_kernel_ctrl_update``: effective voltage, state, diagnostics, status, branch."""
    rng = np.random.default_rng(seed)
    st, y, r = update_inputs(oracle.params, oracle.gains, rng, n)
    prm, gains = oracle.prm, oracle.gains
    rows = [cc.update(prm, gains, st[i], y[i], r[i]) for i in range(n)]
    e_c, s_c, d_c, stat_c, dir_c, ud_c = (np.array([row[k] for row in rows]) for k in range(6))
    e_p, s_p, d_p, stat_p, dir_p, ud_p = _py_update(oracle, prm, gains, st, y, r)
    names = ["e_V", *(s.name for s in sg.STATE), *(d.name for d in sg.DIAG)]
    names.append("u_direct")
    c_all = np.column_stack([e_c, s_c, d_c, ud_c])
    p_all = np.column_stack([e_p, s_p, d_p, ud_p])
    props: dict[str, float | int | str] = {
        "points": n,
        "status_values": int(np.unique(stat_p).size),
        **{
            f"exercised.{bit}": int(np.sum(stat_p.astype(int) & sg.status_bit(bit) != 0))
            for bit in ("PRESSURE_LIMITED", "Z_IMPLAUSIBLE", "P_IMPLAUSIBLE")
        },
    }
    name = f"sil.{precision}.ctrl_update"
    if precision == "double":
        parts = {
            "outputs": compare_double(c_all, p_all, names),
            "status": compare_exact(stat_c, stat_p, "status"),
            "direct": compare_exact(dir_c, dir_p, "direct"),
        }
        return result_of(name, parts, props)
    qprm, qgains = f32(prm), f32(gains)
    e_q, s_q, d_q, stat_q, _, ud_q = _py_update(oracle, qprm, qgains, f32(st), f32(y), f32(r))
    q_all = np.column_stack([e_q, s_q, d_q, ud_q])
    # an implausible position is replaced by its prediction zd + e_hat, which the float build
    # rounds to float (one ulp of zd): that rounding enters like an input's
    st_u = f32(st)
    i_e = sg.index(sg.STATE, "z_err_hat_m")
    st_u[:, i_e] += np.spacing(np.abs(r[:, 0]).astype(np.float32)).astype(float)
    e_u, s_u, d_u, _, _, ud_u = _py_update(oracle, qprm, qgains, st_u, f32(y), f32(r))
    u_all = np.column_stack([e_u, s_u, d_u, ud_u])
    same = stat_q == stat_p  # points within rounding of a limit may flip a clamp
    props["status_flips_from_input_rounding"] = int(np.sum(~same))
    compared = (stat_c[:, None], stat_p[:, None], np.zeros((n, 0)))  # the status only
    fn = oracle.rc.kernels.update
    flips = float_rounding_flips(fn, (prm, gains), (st, y, r), compared, same, (3,))
    props["status_flips_from_float_rounding"] = int(np.sum(flips))
    same &= ~flips
    tol = update_tolerance(p_all, q_all, u_all, oracle.params)
    parts = {
        "outputs": compare(c_all[same], p_all[same], tol[same], names, "C(float)"),
        "status": compare_exact(stat_c[same], stat_p[same], "status"),
    }
    res = result_of(name, parts, props)
    if same.mean() <= 0.999:
        res.passed = False
        res.message = f"{np.sum(~same)} of {n} points flip a status bit under input rounding"
    return res


def update_tolerance(
    p_all: np.ndarray,
    q_all: np.ndarray,
    u_all: np.ndarray,
    params: RigParams,
) -> np.ndarray:
    """Float tolerance of ``ctrl_update``'s outputs (E, state, diagnostics, direct voltage).

    The derived tolerance of :func:`pamgen.verify.tolerances.float_tolerance` at both input
    roundings, and three outputs whose float error is set by another quantity's scale:

    * the effective voltage: the flow's tolerance carried by the inverse's slope ``E / mdot``
      (it is linear in the flow in each direction, model.valve_inverse);
    * the CUSUMs: they sum residuals p_meas - p_pred, differences of two pressures each
      rounded at the pressure's scale, not at the CUSUM's (which starts at 0): 64 unit
      roundoffs of it;
    * the rate envelope: ``|p_next - p_used| / Ts``, a difference of two pressures each within
      a few roundings at the pressure's scale (p_used a predicted pressure, p_next one more
      step), divided by Ts: 8 unit roundoffs of the pressure's scale per Ts;
    * the commanded flow's pressure change (``p_step_flow_Pa``): the flow's tolerance carried
      by its pressure change per kg/s.

    Parameters
    ----------
    p_all, q_all, u_all : numpy.ndarray
        The outputs at the inputs, at the float-rounded inputs, and at the float-rounded inputs
        with the predicted position's rounding (points x outputs).
    params : RigParams
        The parameters (the sample period).

    Returns
    -------
    numpy.ndarray
        Tolerance per point and output.
    """
    tol = np.maximum(float_tolerance(p_all, q_all), float_tolerance(p_all, u_all))
    j_m = 1 + len(sg.STATE) + sg.index(sg.DIAG, "mass_flow_des_kg_per_s")
    mdot = p_all[:, j_m]

    def carry_flow_tolerance(j: int) -> None:
        # an output proportional to the commanded flow: the flow's tolerance times |out / mdot|
        with np.errstate(divide="ignore", invalid="ignore"):
            per_flow = np.where(mdot != 0.0, np.abs(p_all[:, j] / mdot), 0.0)
        tol[:, j] = np.maximum(tol[:, j], per_flow * tol[:, j_m])

    carry_flow_tolerance(0)
    p_scale = scale_of(p_all[:, [1 + sg.index(sg.STATE, "p_pred_Pa")]])[0]
    for cusum in ("p_cusum_hi_Pa", "p_cusum_lo_Pa"):
        j = 1 + sg.index(sg.STATE, cusum)
        tol[:, j] = np.maximum(tol[:, j], 64.0 * EPS_F * p_scale)
    j = 1 + sg.index(sg.STATE, "p_rate_env_Pa_per_s")
    tol[:, j] += 8.0 * EPS_F * p_scale / params.controller.sample_period_s
    # the commanded flow's pressure change is the flow times Ts chi R T / V: the flow's
    # tolerance carried by that factor (the flow as commanded; at a flow limit the limit, a
    # smooth function of the pressure, is within the derived tolerance)
    carry_flow_tolerance(1 + sg.index(sg.STATE, "p_step_flow_Pa"))
    return tol


def check_ctrl_output(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 8
) -> CheckResult:
    """``<prefix>_kernel_ctrl_output``: voltage limits, safe voltage, saturation bit."""
    rng = np.random.default_rng(seed)
    prm = oracle.prm
    bits = [0.0, 2.0, 4.0, 8.0, 16.0, 18.0, 64.0, 256.0]
    u_in, st_in = rng.uniform(-8, 8, n), rng.choice(bits, n)
    dr_in, ud_in = rng.choice([0.0, 1.0], n), rng.uniform(-8, 8, n)
    g = cc.gains_struct(prm, oracle.gains)
    points = zip(u_in, st_in, dr_in, ud_in, strict=True)
    out_c = np.array([cc.output(prm, *x, struct=g) for x in points])
    f = oracle.rc.kernels.output.map(n)
    u_p, s_p = (
        np.asarray(x).ravel()
        for x in f(prm, u_in[None, :], st_in[None, :], dr_in[None, :], ud_in[None, :])
    )
    name = f"sil.{precision}.ctrl_output"
    if precision == "double":
        volt = compare_double(out_c[:, :1], u_p[:, None], ["valve_V"])
    else:  # inputs up to 8 V rounded to float, one rounding in the clamp
        volt = compare(out_c[:, :1], u_p[:, None], np.full((n, 1), 2 * 2 * EPS_F * 8), ["valve_V"])
    return result_of(name, {"valve_V": volt, "status": compare_exact(out_c[:, 1], s_p, "status")})


def random_params(oracle: Oracle, rng: np.random.Generator, n: int) -> np.ndarray:
    """Parameter vectors around the rig's.

    Mass, friction, loop gain, poles (some repeated observer poles), sample periods of 0.5, 1
    and 2 ms.
    """
    out = np.tile(oracle.prm, (n, 1))
    names = [f.c_ref for f in runtime_fields()]

    def col(name: str) -> int:
        return names.index(name)

    out[:, col("load_mass_kg")] = rng.uniform(30, 120, n)
    out[:, col("load_viscous_friction_Ns_per_m")] = rng.uniform(0, 100, n)
    out[:, col("controller_force_loop_gain_per_s")] = rng.uniform(20, 120, n)
    for k in range(3):
        out[:, col(f"controller_tracking_poles_per_s[{k}]")] = -rng.uniform(5, 60, n)
    o1 = -rng.uniform(60, 200, n)
    o2 = np.where(rng.uniform(size=n) < 0.1, o1, -rng.uniform(60, 200, n))
    out[:, col("controller_observer_poles_per_s[0]")] = o1
    out[:, col("controller_observer_poles_per_s[1]")] = o2
    out[:, col("controller_velocity_observer_pole_per_s")] = -rng.uniform(100, 600, n)
    out[:, col("controller_sample_period_s")] = rng.choice([5e-4, 1e-3, 2e-3], n)
    return out


def check_gains_compute(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 99
) -> CheckResult:
    """``<prefix>_gains_compute`` on random parameter sets."""
    prms = random_params(oracle, np.random.default_rng(seed), n)
    g_c = np.array([cc.gains(p) for p in prms])
    f = oracle.rc.kernels.gains.map(n)
    g_p = np.asarray(f(prms.T)).T
    names = [f"gain[{i}]" for i in range(g_p.shape[1])]
    name = f"sil.{precision}.gains_compute"
    if precision == "double":
        return result_of(name, {"gains": compare_double(g_c, g_p, names)}, {"param_sets": n})
    g_q = np.asarray(f(f32(prms).T)).T
    cmp = compare(g_c, g_p, float_tolerance(g_p, g_q), names, "C(float)")
    return result_of(name, {"gains": cmp}, {"param_sets": n})


def check_default_gains(cc: GeneratedController, oracle: Oracle, precision: str) -> CheckResult:
    """The baked ``<prefix>_default_gains`` and ``_gains_compute(_default_params)``."""
    baked = cc.symbol("default_gains", cc.n_gains)
    prm_c = cc.symbol("default_params", cc.n_prm)
    computed = cc.gains(prm_c)
    py = oracle.gains
    names = [f"gain[{i}]" for i in range(len(py))]
    name = f"sil.{precision}.default_gains"
    if precision == "double":
        parts = {
            "default_params": compare_double(prm_c[None], oracle.prm[None], ["prm"] * cc.n_prm),
            "baked": compare_double(baked[None], py[None], names),
            "computed": compare_double(computed[None], py[None], names),
        }
    else:
        tol = np.full((1, len(py)), 64 * 2 * EPS_F * np.abs(py).max())
        parts = {
            "default_params": compare(prm_c, f32(oracle.prm), 0.0 * prm_c, ["prm"] * cc.n_prm),
            "baked": compare(baked[None], f32(py)[None], np.zeros((1, len(py))), names),
            "computed": compare(computed[None], py[None], tol, names),
        }
    return result_of(name, parts)


def check_plant_rhs(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 3
) -> CheckResult:
    """``<prefix>_plant_rhs``: the plant of eq. (15)."""
    rng = np.random.default_rng(seed)
    c = oracle.params.controller
    x = np.column_stack(
        [
            rng.uniform(1.02e5, 8.0e5, n),
            rng.uniform(c.z_min_m, c.z_max_m, n),
            rng.uniform(-0.5, 0.5, n),
        ]
    )
    u = rng.uniform(-5, 5, n)
    f = build_plant_rhs().map(n)
    p = oracle.prm
    d_c = np.array([cc.plant(p, x[i], u[i]) for i in range(n)])
    d_p = np.asarray(f(p, x.T, u[None, :])).T
    names = [f"d{nm}" for nm, _ in PLANT_STATES]
    name = f"sil.{precision}.plant_rhs"
    if precision == "double":
        return result_of(name, {"rhs": compare_double(d_c, d_p, names)})
    d_q = np.asarray(f(f32(p), f32(x).T, f32(u)[None, :])).T
    return result_of(name, {"rhs": compare(d_c, d_p, float_tolerance(d_p, d_q), names, "C(float)")})


KERNEL_CHECKS: tuple[Callable[[GeneratedController, Oracle, str], CheckResult], ...] = (
    check_valve_flow,
    check_ref_governor,
    check_ref_governor_rest,
    check_ref_governor_idle,
    check_ctrl_update,
    check_ctrl_output,
    check_gains_compute,
    check_default_gains,
    check_plant_rhs,
    check_traj_replan_eval,
    check_traj_plan,
    check_truth_rk4_step,
    check_equilibrium_pressure,
    check_startup_update,
)
