"""The generated start-up against its symbolic kernel (software in the loop), on real start-ups.

The points are the inputs of ``startup_update`` along start-ups of the three classes
(deflated, braked, mid-stroke; :func:`pamgen.sim.startup_loop.start_state`), driven by the
symbolic kernel itself (CasADi's evaluator) against the independent plant with its end stop and
brake, so every phase and transition occurs; a fifth of them are then disturbed (invalid
readings, another phase, the brake flag flipped) to reach the branches a healthy start-up does
not.  The C (``<prefix>_kernel_startup_update``, through ctypes) and CasADi's evaluation of the
same SX graph are compared point by point: in double within the double tolerance, the phase,
status and hand-over flag exactly; in float within the tolerance derived from rounding the
inputs to float, and the velocity estimate's predicted position by one ulp of itself, of
either sign (:func:`pamgen.verify.tolerances.float_tolerance`), on the points whose decisions
do not flip under that rounding.
"""

from __future__ import annotations

import ctypes

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.muscle import muscle_volume
from pamgen.model.parameters import RigParams
from pamgen.model.startup_kernels import StartupKernels, build_startup_kernels
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import valve_mass_flow
from pamgen.model.valve_inverse import crossing_voltage
from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.startup_loop import START_KINDS, drawn_rig, start_state
from pamgen.verify.golden import Oracle
from pamgen.verify.report import CheckResult
from pamgen.verify.tolerances import compare, compare_double, compare_exact, f32, float_tolerance

#: points compared (at most)
N_POINTS = 6000
#: samples of one driven start-up (at most)
MAX_SAMPLES = 6000
#: share of the points that are disturbed
DISTURBED_SHARE = 0.2
#: the plant's draws, as in the acceptance (+-10 %)
SPREAD = 0.1
I_PHASE, I_BRAKE = sg.index(ss.OUTPUT, "phase"), sg.index(ss.OUTPUT, "brake")
#: at least this share of the float points must take the same decisions as the double reference
SAME_SHARE = 0.999


def startup_points(
    oracle: Oracle, rng: np.random.Generator, n: int = N_POINTS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inputs (state, measurement, settings) of ``startup_update`` along driven start-ups."""
    params = oracle.params
    k = build_startup_kernels(params)
    prm, gains = oracle.prm, oracle.gains
    cfg0 = np.asarray(k.config(prm), float).ravel()
    rig = drawn_rig(params, rng, SPREAD)
    Ts = params.controller.sample_period_s
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    ends: list[int] = []  # each start-up's last point (its hand-over or its stop)
    for kind in START_KINDS:
        plant = CPlant(rig)
        x, braked_rig = start_state(kind, rig, params, rng)
        cfg = cfg0.copy()
        cfg[0] = float(braked_rig)
        st = np.asarray(k.init(prm), float).ravel()
        for _ in range(MAX_SAMPLES):
            z, p = plant.measure(x, float(rng.normal(0.0, params.sensors.pressure_noise_Pa)))
            y = np.array([z, p])
            rows.append((st, y, cfg))
            res = k.update(prm, gains, cfg, st, y)
            st = np.asarray(res[0], float).ravel()
            out = np.asarray(res[1], float).ravel()
            if int(out[I_PHASE]) in (ss.phase("DONE"), ss.phase("FAULT")):
                break
            braked = braked_rig and out[I_BRAKE] > 0.5
            x, rc, _ = plant.advance(x, float(out[0]), rig.mass, Ts, braked=braked)
            if rc != 0:
                break
        ends.append(len(rows) - 1)
    # every start-up's last point is compared undisturbed (the hand-over of each class is
    # covered whatever the draw), the rest drawn
    others = np.setdiff1d(np.arange(len(rows)), ends)
    n_pick = max(min(n, len(rows)) - len(ends), 0)
    pick = np.concatenate([np.asarray(ends), rng.choice(others, size=n_pick, replace=False)])
    st_a = np.array([rows[i][0] for i in pick])
    y_a = np.array([rows[i][1] for i in pick])
    cfg_a = np.array([rows[i][2] for i in pick])
    bad = rng.uniform(0.0, 1.0, len(pick)) < DISTURBED_SHARE
    bad[: len(ends)] = False
    kind = rng.integers(0, 3, len(pick))
    c = params.controller
    invalid = np.array([np.nan, 0.0, 2.0 * c.pressure_valid_max_Pa, np.inf])
    sel = bad & (kind == 0)
    y_a[sel, 1] = rng.choice(invalid, sel.sum())
    sel = bad & (kind == 1)
    st_a[sel, 0] = rng.integers(0, len(ss.PHASES), sel.sum()).astype(float)
    sel = bad & (kind == 2)
    cfg_a[sel, 0] = 1.0 - cfg_a[sel, 0]
    return st_a, y_a, cfg_a


def _c_update(
    cc: GeneratedController,
    prm: np.ndarray,
    gains: np.ndarray,
    st: np.ndarray,
    y: np.ndarray,
    cfg: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The C kernel on every point: (state_next, out, status, handover, ctrl_state)."""
    f = getattr(cc.lib, f"{cc.prefix}_kernel_startup_update")
    f.restype, f.argtypes = None, [ctypes.c_void_p] * 10
    p, g = cc.buf(prm), cc.gains_struct(prm, gains)
    n = len(st)
    outs = [np.zeros((n, m)) for m in (len(ss.STATE), len(ss.OUTPUT), 1, 1, len(sg.STATE))]
    for i in range(n):
        bufs = [cc.buf(a) for a in (cfg[i], st[i], y[i])]
        res = [cc.buf(o.shape[1]) for o in outs]
        f(*(a.ctypes.data for a in (p, g, *bufs, *res)))
        for o, r in zip(outs, res, strict=True):
            o[i] = r
    return tuple(outs)


def _py_update(
    k: StartupKernels,
    prm: np.ndarray,
    gains: np.ndarray,
    st: np.ndarray,
    y: np.ndarray,
    cfg: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """CasADi's evaluation of the same kernel on every point."""
    res = k.update.map(len(st))(prm, gains, cfg.T, st.T, y.T)
    return tuple(np.atleast_2d(np.asarray(r, float)).T for r in res)


def valve_rounding_tolerance(params: RigParams, y: np.ndarray) -> np.ndarray:
    """Float error of the valve command that the desired pressure's own rounding causes, V.

    The pressure loops command nu = Kp (p_d - p) (eq. 19), so one rounding of the computed p_d
    (an intermediate, not an input: 8 float spacings of pressure_max here) moves the flow by
    V(z) Kp / (chi R T) (eq. 20), the effective voltage by that over the valve's full flow
    times its voltage span (eq. 4-6), and the command by the crossing's steepest slope
    w / e0 (:func:`pamgen.model.valve_inverse.crossing_voltage`): the product, per point.
    """
    v, g, c = params.valve, params.gas, params.controller
    prm = numeric_view(params)
    # the crossing is linear, and steepest, at the centre of the dead zone
    d = 1.0e-9
    x = [float(crossing_voltage(e, 0.0, v.deadzone_halfwidth_V, v.blend_width_V)) for e in (0.0, d)]
    slope = max((x[1] - x[0]) / d, 1.0)
    z = np.clip(np.nan_to_num(y[:, 0]), c.z_min_m - 1.0, c.z_max_m + 1.0)
    p = np.clip(
        np.nan_to_num(y[:, 1], nan=g.ambient_pressure_Pa),
        g.ambient_pressure_Pa,
        g.supply_pressure_Pa,
    )
    vol = np.abs(np.array([float(muscle_volume(zz, prm)) for zz in z]))
    full = np.array(
        [
            min(
                float(valve_mass_flow(pp, v.voltage_max_V, prm)),
                -float(valve_mass_flow(pp, v.voltage_min_V, prm)),
            )
            for pp in p
        ]
    )
    span = v.voltage_max_V - v.voltage_min_V
    dp = 8.0 * float(np.spacing(np.float32(c.pressure_max_Pa)))
    flow = vol * c.force_loop_gain_per_s * dp / (g.polytropic_exponent * g.R_J_per_kgK * g.T_K)
    return slope * span * flow / np.maximum(full, 1e-9)


def check_startup_update(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 30
) -> CheckResult:
    """``<prefix>_kernel_startup_update`` against its symbolic function (module docstring)."""
    rng = np.random.default_rng(seed)
    st, y, cfg = startup_points(oracle, rng, n)
    k = build_startup_kernels(oracle.params)
    prm, gains = oracle.prm, oracle.gains
    c_st, c_out, c_status, c_ho, c_ctrl = _c_update(cc, prm, gains, st, y, cfg)
    p_st, p_out, p_status, p_ho, p_ctrl = _py_update(k, prm, gains, st, y, cfg)
    names = [
        *(f"state.{s.name}" for s in ss.STATE),
        *(f"out.{s.name}" for s in ss.OUTPUT),
        *(f"ctrl_state.{s.name}" for s in sg.STATE),
    ]
    c_all = np.column_stack([c_st, c_out, c_ctrl])
    p_all = np.column_stack([p_st, p_out, p_ctrl])
    phases = np.unique(p_st[:, 0].astype(int))
    props: dict[str, float | int | str] = {
        "points": len(st),
        "phases_reached": int(phases.size),
        "handovers": int(np.sum(p_ho > 0.5)),
    }
    name = f"sil.{precision}.startup_update"
    if precision == "double":
        parts = {
            "outputs": compare_double(c_all, p_all, names),
            "status": compare_exact(c_status.ravel(), p_status.ravel(), "status"),
            "handover": compare_exact(c_ho.ravel(), p_ho.ravel(), "handover"),
        }
    else:
        q = _py_update(k, f32(prm), f32(gains), f32(st), f32(y), f32(cfg))
        q_st, q_out, q_status, _, q_ctrl = q
        q_all = np.column_stack([q_st, q_out, q_ctrl])
        same = (q_status.ravel() == p_status.ravel()) & (q_st[:, 0] == p_st[:, 0])
        props["decision_flips_from_input_rounding"] = int(np.sum(~same))
        # the estimate's prediction zb = fl(fl(z_hat + T zdot_hat) + T^2/2 zddot_hat) is a
        # position the float build rounds twice, by at most half an ulp of itself each time,
        # before the innovation z - zb: up to one ulp of zb, of EITHER sign, which enters like
        # an input's (as the controller step's prediction, pamgen.verify.kernels).  Both signs
        # are evaluated: the command is not monotone across the dead-zone crossing, so one
        # sign alone can land on the crossing's flat side and see no effect (on the tuned poles
        # the gain L[1] = 607 1/s turns the ulp, 3e-8 m, into 1.8e-5 m/s of velocity, 0.07 N of
        # force through k_v m, 10^4 Pa/s of pressure rate: the whole crossing, -0.19 V..0.45 V)
        i_z = sg.index(ss.STATE, "z_hat_m")
        ulp_z = np.spacing(np.abs(st[:, i_z]).astype(np.float32)).astype(float)
        tol = float_tolerance(p_all, q_all)
        for sign in (1.0, -1.0):
            st_u = f32(st)
            st_u[:, i_z] += sign * ulp_z
            u_st, u_out, _, _, u_ctrl = _py_update(k, f32(prm), f32(gains), st_u, f32(y), f32(cfg))
            u_all = np.column_stack([u_st, u_out, u_ctrl])
            tol = np.maximum(tol, float_tolerance(p_all, u_all))
        j_u = len(ss.STATE) + sg.index(ss.OUTPUT, "valve_V")
        tol[:, j_u] = np.maximum(tol[:, j_u], valve_rounding_tolerance(oracle.params, y))
        parts = {
            "outputs": compare(c_all[same], p_all[same], tol[same], names, "C(float)"),
            "status": compare_exact(c_status.ravel()[same], p_status.ravel()[same], "status"),
            "handover": compare_exact(c_ho.ravel()[same], p_ho.ravel()[same], "handover"),
        }
    ok = all(cmp.ok for cmp in parts.values())
    for label, cmp in parts.items():
        props.update(cmp.properties(f"{label}."))
    bad = [f"{label}: {cmp.message}" for label, cmp in parts.items() if not cmp.ok]
    msg = "; ".join(bad) if bad else "; ".join(f"{lb}: {c.message}" for lb, c in parts.items())
    res = CheckResult(name, ok, msg, props)
    if precision == "float" and np.mean(same) < SAME_SHARE:
        res.passed = False
        res.message = f"{np.sum(~same)} of {len(st)} points flip a decision under input rounding"
    return res
