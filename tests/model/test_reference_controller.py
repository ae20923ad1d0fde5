"""Behaviour of the Python reference controller (model.reference.ReferenceController).

Closed loop against the nonlinear plant of eq. (15) (``model.plant.plant_rhs``, integrated here
with a fixed-step RK4, the valve voltage held over each 1 ms sample) and the fault handling of a
single step.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model import supervision as sv
from pamgen.model.gains import numeric_gains, split_gains
from pamgen.model.muscle import piston_area
from pamgen.model.plant import plant_rhs
from pamgen.model.reference import ReferenceController
from pamgen.model.supervision import threshold_report
from pamgen.model.symbols import numeric_view

ENCODER_STEP_M = 1.0e-6  # quantisation of the position measurement


def rk4_plant(params, substeps: int = 4) -> ca.Function:
    """One controller sample of the plant: RK4 with ``substeps`` steps, U held (ZOH)."""
    prm = numeric_view(params)
    x, U = ca.SX.sym("x", 3), ca.SX.sym("U")
    f = ca.Function("f", [x, U], [plant_rhs(x, U, prm)])
    h = params.controller.sample_period_s / substeps
    y = x
    for _ in range(substeps):
        k1 = f(y, U)
        k2 = f(y + h / 2 * k1, U)
        k3 = f(y + h / 2 * k2, U)
        k4 = f(y + h * k3, U)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("sample", [x, U], [y])


def hold_simulation(
    ref_params, m_plant: float, m_ctrl: float, z_d: float = 0.15, duration: float = 2.0
):
    """Hold z_d; the plant carries m_plant, the controller is told m_ctrl."""
    plant_params = ref_params.replace(load__mass_kg=m_plant)
    ctrl_params = ref_params.replace(load__mass_kg=m_ctrl)
    rc = ReferenceController(ctrl_params)
    sample = rk4_plant(plant_params)
    g, ld = plant_params.gas, plant_params.load
    A = float(piston_area(z_d, numeric_view(plant_params)))
    x = np.array([g.ambient_pressure_Pa + m_plant * ld.gravity_m_per_s2 / A, z_d, 0.0])
    ref = np.array([z_d, 0.0, 0.0, 0.0])

    def meas(x):
        return np.array([np.round(x[1] / ENCODER_STEP_M) * ENCODER_STEP_M, x[0]])

    st = rc.init_state(meas(x), ref)
    rows = []
    for _ in range(int(round(duration / ctrl_params.controller.sample_period_s))):
        r = rc.step(st, meas(x), ref)
        assert r.status & sg.FAULT_MASK == 0
        v = ctrl_params.valve
        assert v.voltage_min_V <= r.voltage_V <= v.voltage_max_V
        st = r.state
        x = np.asarray(sample(x, r.voltage_V)).ravel()
        rows.append((x[1], r.diagnostic("dist_est_N"), r.diagnostic("force_est_N")))
    return np.array(rows)


@pytest.mark.parametrize(("m_plant", "m_ctrl"), [(100.0, 90.0), (90.0, 100.0)])
def test_disturbance_estimate_converges_to_the_mass_error(ref_params, m_plant, m_ctrl):
    """Static load mismatch: F_dis_hat -> (m_plant - m_ctrl) g with the observer's sign.

    The observer models F_m' = Kp (F_md + F_dis - F_m) and the controller subtracts F_dis_hat;
    the model error of a too-heavy plant (the paper's Fig. 6: 90 -> 100 kg) is *negative*
    (-98.1 N; the paper reads -100 N), a too-light plant gives +98.1 N.
    """
    h = hold_simulation(ref_params, m_plant, m_ctrl)
    want = -(m_plant - m_ctrl) * ref_params.load.gravity_m_per_s2
    tail = h[-500:]  # last 0.5 s
    # reference rig, seen: mean -98.26 / +98.11 N, spread 2-3 N (dead-zone hunting), z within
    # 2.5 um, |F_m_hat| < 1 N
    assert abs(tail[:, 1].mean() - want) < 2.0, tail[:, 1].mean()
    assert np.abs(tail[:, 1] - want).max() < 5.0
    # position held to the paper's order of static accuracy (10 um; encoder step 1 um)
    assert np.abs(tail[:, 0] - 0.15).max() < 20e-6
    # the force estimate (beyond the compensation) returns to ~0 at rest
    assert np.abs(tail[:, 2]).max() < 4.0


def test_matched_model_holds_still(ref_params):
    h = hold_simulation(ref_params, 90.0, 90.0, duration=0.5)
    assert np.abs(h[:, 0] - 0.15).max() < 5e-6
    assert np.abs(h[:, 1]).max() < 2.0


# ----------------------------------------------------------------------------- faults


@pytest.fixture(scope="module")
def controller(ref_params):
    return ReferenceController(ref_params)


def settled_state(rc, ref):
    """A few samples at ref: braked start (the pressure need not hold the load), and the
    pressure reading is the controller's own prediction (a consistent sensor)."""
    meas = np.array([ref[0], 3.0e5])
    st = rc.init_state(meas, ref, braked=True)
    for _ in range(5):
        meas[1] = st[sg.index(sg.STATE, "p_pred_Pa")]
        st = rc.step(st, meas, ref).state
    return st


@pytest.mark.parametrize(
    ("meas", "ref", "bit"),
    [
        ((np.nan, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_NONFINITE"),
        ((np.inf, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_NONFINITE"),
        ((-np.inf, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_NONFINITE"),
        ((0.15, 3.0e5), (0.15, np.nan, 0, 0), "FAULT_REF"),
        ((0.15, 3.0e5), (np.inf, 0, 0, 0), "FAULT_REF"),
        ((0.15, 3.0e5), (0.15, 0, 0, -np.inf), "FAULT_REF"),
        # positions no rig can have (more than 100 strokes from the range; issue 13)
        ((1e29, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_RANGE"),
        ((-9.9e29, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_RANGE"),
        ((0.1625 + 101 * 0.285, 3.0e5), (0.15, 0, 0, 0), "FAULT_MEAS_RANGE"),
    ],
)
def test_fault_gives_safe_voltage_and_holds_the_observer(ref_params, controller, meas, ref, bit):
    good_ref = np.array([0.15, 0.0, 0.0, 0.0])
    st = settled_state(controller, good_ref)
    r = controller.step(st, np.array(meas, float), np.array(ref, float))
    assert r.status & sg.status_bit(bit)
    assert r.status & sg.FAULT_MASK
    assert r.voltage_V == ref_params.valve.safe_voltage_V
    rho = [sg.index(sg.STATE, n) for n in ("rho_dis_N", "rho_force_N")]
    np.testing.assert_array_equal(r.state[rho], st[rho])
    assert np.all(np.isfinite(r.state))
    assert np.all(r.diag == 0.0)
    # and the controller resumes by itself on the next good sample
    r2 = controller.step(r.state, np.array([0.15, 3.0e5]), good_ref)
    assert r2.status & sg.FAULT_MASK == 0
    assert np.all(np.isfinite(r2.state)) and np.isfinite(r2.voltage_V)


@pytest.mark.parametrize(
    "ref",
    [(0.9, 0, 0, 0), (-0.4, 0, 0, 0), (0.15, 7e27, 0, 0), (0.15, 0, 1e4, 0), (0.15, 0, 0, 1e5)],
)
def test_finite_reference_beyond_the_bounds_is_governed_not_faulted(ref_params, controller, ref):
    """The law's own check (pam_kernel_ctrl_update) faults on a reference outside the range or
    beyond the rig's kinematic bounds; in the step the governor gives the law one inside both
    instead (REF_LIMITED, no fault), which stays there sample after sample."""
    good_ref = np.array([0.15, 0.0, 0.0, 0.0])
    meas = np.array([0.15, 3.0e5])
    st = settled_state(controller, good_ref)
    n = len(sg.STATE)
    law = controller.kernels.update(controller.prm, controller.gains, st[:n], meas, ref)
    assert int(float(law[3])) & sg.status_bit("FAULT_REF")
    c = ref_params.controller
    a_pl, v_pl, j_pl, _ = split_gains(list(controller.gains))["plaus"]
    p_pred = sg.index(sg.STATE, "p_pred_Pa")
    for k in range(300):
        # the reading of a rig that follows the governed reference (the position of the last
        # governed sample, the pressure the law predicted): the supervision stays quiet
        if k:
            meas = np.array([st[n], st[p_pred]])
        r = controller.step(st, meas, np.array(ref, float))
        assert r.status & sg.status_bit("REF_LIMITED") and not r.status & sg.FAULT_MASK, k
        assert not r.status & sg.SUPERVISION_MASK, k
        g = r.governed_ref
        assert c.z_min_m <= g[0] <= c.z_max_m, k
        assert abs(g[1]) <= v_pl and abs(g[2]) <= a_pl and abs(g[3]) <= j_pl, k
        assert np.all(np.isfinite(r.state)), k
        st = r.state


@pytest.mark.parametrize(
    ("meas", "bit"),
    [
        ((0.5, 3.0e5), "Z_IMPLAUSIBLE"),
        ((0.1505, 3.0e5), "Z_IMPLAUSIBLE"),
        ((0.15, 3.5e5), "P_IMPLAUSIBLE"),
        ((0.15, 2.5e5), "P_IMPLAUSIBLE"),
    ],
)
def test_implausible_sample_is_replaced_by_its_prediction(ref_params, controller, meas, bit):
    """A jump beyond what the encoder count and an unmodelled jerk explain (0.5 um and 0.35 m:
    the innovation gate) or what the pressure model's noise and uncertainty explain (50 kPa):
    flagged, predicted, and control goes on without a fault."""
    good_ref = np.array([0.15, 0.0, 0.0, 0.0])
    st = settled_state(controller, good_ref)
    r = controller.step(st, np.array(meas, float), good_ref)
    assert r.status & sg.status_bit(bit)
    assert not r.status & sg.FAULT_MASK
    # the sample was replaced by its prediction: the same command as a sample that equals it
    if bit == "P_IMPLAUSIBLE":
        pred = np.array([meas[0], used_prediction(ref_params, st)])
    else:
        cs = reference_kernel_prediction(controller, st, good_ref)
        pred = np.array([cs, meas[1]])
    r_pred = controller.step(st, pred, good_ref)
    assert r.voltage_V == pytest.approx(r_pred.voltage_V, abs=1e-9)
    assert r.diag == pytest.approx(r_pred.diag, rel=1e-9, abs=1e-9)


def used_prediction(params, st):
    """The pressure the step predicts for this sample: the stored prediction with the flow of
    the valve's spool in place of the commanded flow (model.supervision.spool_prediction)."""
    prm = numeric_view(params)
    th = sv.thresholds(prm, numeric_gains(params))
    fields = dict(zip((s.name for s in sg.STATE), st, strict=False))
    return float(sv.spool_prediction(prm, th, fields)[0])


def reference_kernel_prediction(rc, st, ref):
    """Position the estimator predicts for the next sample (constant reference)."""
    T = rc.params.controller.sample_period_s
    i = sg.index(sg.STATE, "z_err_hat_m")
    e, v, a = st[i], st[i + 1], st[i + 2]
    return ref[0] + e + T * v + T * T / 2 * a


def _near_top(controller, z):
    """State settled just inside z_max (reference at z)."""
    return settled_state(controller, np.array([z, 0.0, 0.0, 0.0]))


def test_leaving_the_range_starts_the_bounded_return(ref_params):
    rc = ReferenceController(ref_params)
    c = ref_params.controller
    # a step across z_max within the rig's encoder gate (0.8 of it: the sample is accepted)
    half = 0.4 * threshold_report(ref_params)["z_gate_m"]
    z_in, z_out = c.z_max_m - half, c.z_max_m + half
    ref = np.array([z_in, 0.0, 0.0, 0.0])
    st = _near_top(rc, z_in)
    r = rc.step(st, np.array([z_out, 3.0e5]), ref)
    assert r.status & sg.status_bit("RANGE_RETURN")
    assert not r.status & sg.FAULT_MASK
    # above the range: vent, with the flow that lowers the trolley at the return speed
    v = ref_params.valve
    assert r.voltage_V < v.zero_shift_V - v.deadzone_halfwidth_V
    mdot = r.diagnostic("mass_flow_des_kg_per_s")
    prm = numeric_view(ref_params)
    from pamgen.model.muscle import muscle_volume_slope

    g = ref_params.gas
    want = -3.0e5 * float(muscle_volume_slope(c.z_max_m, prm)) * c.range_return_speed_m_per_s
    assert mdot == pytest.approx(want / (g.R_J_per_kgK * g.T_K), rel=1e-6)
    # "hold" (return speed 0) instead: a range fault with the safe voltage
    hold = ref_params.replace(controller__range_return_speed_m_per_s=0.0)
    rh = ReferenceController(hold)
    r = rh.step(_near_top(rh, z_in), np.array([z_out, 3.0e5]), ref)
    assert r.status & sg.status_bit("FAULT_MEAS_RANGE")
    assert r.voltage_V == v.safe_voltage_V


@pytest.mark.parametrize("excess", [200.0, 5.0e4, np.inf, -np.inf, np.nan, "zero", "negative"])
def test_pressure_outside_validity_is_a_fault_in_the_same_sample(ref_params, controller, excess):
    """Non-finite, at or below 0, or above pressure_valid_max (even 200 Pa beyond, from a
    prediction just below it): P_FAULT in that sample, and the prediction bridges it (the same
    command as a reading equal to the prediction); no safe voltage, no latch yet."""
    ref = np.array([0.15, 0.0, 0.0, 0.0])
    st = settled_state(controller, ref)
    c = ref_params.controller
    ip = sg.index(sg.STATE, "p_pred_Pa")
    if excess == "zero":
        p = 0.0
    elif excess == "negative":
        p = -1.0e4
    elif isinstance(excess, float) and np.isfinite(excess):
        st[ip] = c.pressure_valid_max_Pa - 200.0
        p = c.pressure_valid_max_Pa + excess
    else:
        p = excess
    r = controller.step(st, np.array([0.15, p]), ref)
    assert r.status & sg.status_bit("P_FAULT")
    assert not r.status & (sg.FAULT_MASK | sg.status_bit("SAFE_STOP"))
    assert r.state[sg.index(sg.STATE, "p_fault")] == 0.0
    r_pred = controller.step(st, np.array([0.15, used_prediction(ref_params, st)]), ref)
    assert r.voltage_V == pytest.approx(r_pred.voltage_V, abs=1e-9)


@pytest.mark.parametrize(("z", "p", "limit"), [(0.05, 2.0e5, "max"), (0.25, 6.0e5, "min")])
def test_large_demand_saturates_at_the_voltage_limits(ref_params, controller, z, p, limit):
    """100 mm below the reference: fill hard; 100 mm above it: exhaust hard."""
    v = ref_params.valve
    ref = np.array([0.15, 0.0, 0.0, 0.0])
    meas = np.array([z, p])
    st = controller.init_state(meas, ref, braked=True)  # at rest at the measured position
    r = controller.step(st, meas, ref)
    want = v.voltage_max_V if limit == "max" else v.voltage_min_V
    assert r.voltage_V == pytest.approx(want, abs=1e-9)
    assert r.status & sg.status_bit("VALVE_SATURATED")
    assert r.status & sg.FAULT_MASK == 0
