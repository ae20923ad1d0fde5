"""SIL: the generated pam_ctrl_step over a whole trajectory equals the Python reference step.

Measurements and references recorded from a closed-loop run of the reference controller are
replayed through the C step (state carried across steps) in both precisions.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.gains import split_gains
from pamgen.verify.golden import valve_tolerance_float
from tests.support.sil_support import (
    EPS_F,
    PRECISIONS,
    assert_double_close,
    assert_float_close,
    c_controller,
    float_perturbed_replay,
    float_trajectory_tolerance,
    prm_vector,
    recorded_trajectory,
    reference_controller,
    reference_params,
)

#: one worker for the recorded trajectory (tests.support.sil_support.recorded_trajectory, ~4 s)
pytestmark = pytest.mark.xdist_group("recorded_trajectory")


def _c_replay(precision):
    cc = c_controller(precision)
    tr = recorded_trajectory()
    prm, gains = prm_vector(), reference_controller().gains
    st = cc.init(prm, gains, tr.meas[0], tr.ref[0])
    u, s, d, stat = (
        np.zeros(len(tr.meas)),
        np.zeros((len(tr.meas), len(sg.CONTROLLER_STATE))),
        np.zeros((len(tr.meas), len(sg.DIAG))),
        np.zeros(len(tr.meas), int),
    )
    for k in range(len(tr.meas)):
        u[k], st, d[k], stat[k] = cc.step(prm, gains, st, tr.meas[k], tr.ref[k])
        s[k] = st
    return u, s, d, stat


@pytest.mark.parametrize("precision", PRECISIONS)
def test_step_trajectory_matches_reference(precision):
    tr = recorded_trajectory()
    u, s, d, stat = _c_replay(precision)
    names = ["valve_V"] + [x.name for x in sg.CONTROLLER_STATE]
    c_all = np.column_stack([u, s])
    p_all = np.column_stack([tr.voltage, tr.state])
    if precision == "double":
        assert_double_close(c_all, p_all, names)
        assert_double_close(d, tr.diag, [x.name for x in sg.DIAG])
        assert np.array_equal(stat, tr.status)
    else:
        uq, sq = float_perturbed_replay()
        tol = np.array(float_trajectory_tolerance(p_all, np.column_stack([uq, sq])))
        tol[:, 0] = valve_tolerance_float(reference_params(), tr.voltage, uq)
        assert_float_close(c_all, p_all, tol, names)
        assert np.array_equal(stat, tr.status)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_init_matches_reference(precision):
    tr = recorded_trajectory()
    cc = c_controller(precision)
    st = cc.init(prm_vector(), reference_controller().gains, tr.meas[0], tr.ref[0])
    if precision == "double":
        assert_double_close(st[None], tr.state0[None], [x.name for x in sg.CONTROLLER_STATE])
    else:
        # rho_force = (p - p0) A(z) - m g - H4 zdot_d cancels two ~900 N terms: 64 roundings of
        # the weight bound the float error
        # (and the pressure prediction is the measured pressure, rounded to float)
        p = reference_controller().params
        atol = np.maximum(
            64 * EPS_F * p.load.mass_kg * p.load.gravity_m_per_s2, 2 * EPS_F * np.abs(tr.state0)
        )
        assert np.all(np.abs(st - tr.state0) <= atol)


BAD_VALUES = [np.nan, np.inf, -np.inf, 1e300, -1e300, 1e31, -5.0, 0.0, 10.0]


@pytest.mark.filterwarnings("ignore:overflow encountered in cast")  # 1e300 -> float inf
@pytest.mark.parametrize("precision", PRECISIONS)
def test_bad_inputs_give_fault_and_safe_voltage(precision):
    """Bad inputs: a FAULT with the safe voltage, or an implausible sample replaced by its
    prediction; the state stays finite and the observer holds on a fault."""
    cc = c_controller(precision)
    prm, gains = prm_vector(), reference_controller().gains
    safe = reference_controller().params.valve.safe_voltage_V
    tr = recorded_trajectory()
    st0 = tr.state[500]
    good_y, good_r = tr.meas[501], tr.ref[501]
    rng = np.random.default_rng(11)
    valid_max = reference_params().controller.pressure_valid_max_Pa
    n_fault = n_p_fault = 0
    for trial in range(600):
        y, r = good_y.copy(), good_r.copy()
        which = rng.integers(0, 6)
        bad = BAD_VALUES[rng.integers(0, len(BAD_VALUES))]
        if which < 2:
            y[which] = bad if which == 0 or bad not in (0.0, 10.0) else -bad
        else:
            r[which - 2] = bad
        u, st, d, status = cc.step(prm, gains, st0, y, r)
        assert np.isfinite(u) and prm is not None
        assert -5.0 <= u <= 5.0
        assert np.all(np.isfinite(st)) and np.all(np.isfinite(d)), (trial, y, r)
        rho = [sg.index(sg.STATE, n) for n in ("rho_dis_N", "rho_force_N")]
        if status & sg.FAULT_MASK:
            n_fault += 1
            assert u == pytest.approx(safe, abs=1e-6)
            assert np.array_equal(st[rho], np.asarray(st0, cc.dtype).astype(float)[rho])
            assert np.all(d == 0)
        else:
            # only finite references pass; a pressure reading outside (0, pressure_valid_max]
            # (non-finite too) is a P_FAULT in the same sample, bridged by its prediction; any
            # other measurement outside its range passes only as an implausible sample
            assert np.all(np.isfinite(r))
            implausible = sg.status_bit("Z_IMPLAUSIBLE") | sg.status_bit("P_IMPLAUSIBLE")
            if which == 1 and not 0.0 < y[1] <= valid_max:
                n_p_fault += 1
                assert status & sg.status_bit("P_FAULT")
                assert not status & sg.status_bit("SAFE_STOP")  # a transient: no reaction yet
            else:
                assert np.all(np.isfinite(y))
                assert (y[0] == good_y[0] and y[1] == good_y[1]) or status & implausible
    assert n_fault > 200 and n_p_fault > 20


@pytest.mark.parametrize("precision", PRECISIONS)
def test_init_refuses_an_invalid_reading_and_the_step_waits(precision):
    """A sensor not ready at boot (NaN, infinite, a pressure outside validity): pam_ctrl_init
    refuses with the bits of the bad reading and writes the not-started state; the step then
    commands the safe voltage with SAFE_STOP | BRAKE_REQUEST (no NaN, nothing drives the
    valve) until an init with valid readings, after which the loop controls normally; C and
    the reference agree on every state."""
    cc = c_controller(precision)
    rc = reference_controller()
    prm, gains = prm_vector(), rc.gains
    safe = rc.params.valve.safe_voltage_V
    tr = recorded_trajectory()
    p_bad, z_bad = sg.start_bit("P_INVALID"), sg.start_bit("Z_INVALID")
    cases = (
        ([np.nan, tr.meas[0][1]], z_bad),
        ([tr.meas[0][0], np.nan], p_bad),
        ([np.inf, np.inf], p_bad | z_bad),
        ([tr.meas[0][0], 0.0], p_bad),
        ([tr.meas[0][0], 2.0e6], p_bad),
    )
    waiting = sg.status_bit("SAFE_STOP") | sg.status_bit("BRAKE_REQUEST")
    for bad, bits in cases:
        st_c, got_c = cc.start(prm, gains, bad, tr.ref[0])
        st_p, got_p = rc.start(np.asarray(bad), tr.ref[0])
        assert got_c == got_p == bits, (bad, got_c, got_p)
        assert np.all(np.isfinite(st_c)) and np.all(np.isfinite(st_p))
        if precision == "double":
            np.testing.assert_array_equal(st_c, st_p)
        for k in range(20):
            u, st_c, _, status = cc.step(prm, gains, st_c, tr.meas[k], tr.ref[k])
            assert status & waiting == waiting and u == pytest.approx(safe, abs=1e-6)
        st_c, got = cc.start(prm, gains, tr.meas[20], tr.ref[20])
        assert got == 0
        for k in range(20, 70):
            u, st_c, _, status = cc.step(prm, gains, st_c, tr.meas[k], tr.ref[k])
            assert status & (sg.FAULT_MASK | sg.SUPERVISION_MASK) == 0, (bad, k, status)
        assert np.all(np.isfinite(st_c))
        assert -5.0 < u < 5.0


def _physical_scale() -> np.ndarray:
    """What the rig can do, per state variable (docs/derivations.md): forces m a_max + |H| v_max,
    the stroke, v_max, a_max, the stroke (around the range's middle), the supply pressure."""
    rig = reference_params()
    g = split_gains(reference_controller().gains)
    a_pl, v_pl = g["plaus"][0], g["plaus"][1]
    force = rig.load.mass_kg * a_pl
    stroke = rig.controller.z_max_m - rig.controller.z_min_m
    return np.array(
        [
            force + abs(g["H"][0]) * v_pl,
            force + abs(g["H"][1]) * v_pl,
            stroke,
            v_pl,
            a_pl,
            stroke,
            rig.gas.supply_pressure_Pa,
        ]
    )


@pytest.mark.parametrize("precision", PRECISIONS)
def test_absurd_finite_state_is_reinitialised(precision):
    """A finite state far beyond the physics (1e3 x what the rig can do, 1e29, an age beyond
    1e6 samples) is lost: re-initialised, no fault, finite outputs, tracking goes on (issue 13:
    a float state near 1e30 used to give infinite diagnostics without a fault bit).  The same
    variable at 10 x the physics (inside the documented margin of 100) is kept, with finite
    outputs."""
    cc = c_controller(precision)
    prm, gains = prm_vector(), reference_controller().gains
    tr = recorded_trajectory()
    scale = _physical_scale()
    mid = 0.5 * (reference_params().controller.z_min_m + reference_params().controller.z_max_m)
    reset_bit = sg.status_bit("STATE_RESET")
    cases = []
    for i, sc in enumerate(scale):
        base = mid if sg.STATE[i].name == "z_ref_prev_m" else 0.0
        for sign in (1.0, -1.0):
            cases += [(i, base + sign * 1e3 * sc, True), (i, base + sign * 10.0 * sc, False)]
        cases.append((i, 1e29, True))
    n_age = len(scale)
    cases += [(n_age, 1e7, True), (n_age + 1, 1e7, True), (n_age + 1, -1.0, True)]
    for i, value, lost in cases:
        st = np.array(tr.state[100], float)
        st[i] = value
        u, st_out, d, status = cc.step(prm, gains, st, tr.meas[101], tr.ref[101])
        label = (sg.STATE[i].name, value)
        assert bool(status & reset_bit) == lost, label
        # a kept state may be one a sensor check then faults on (a predicted pressure of
        # 10 x supply is not a valid pressure): the safe voltage, with finite outputs
        assert not (lost and status & sg.FAULT_MASK), label
        assert -5.0 <= u <= 5.0 and np.all(np.isfinite(st_out)) and np.all(np.isfinite(d)), label
        if lost:
            for k in range(102, 130):  # and it goes on controlling
                u, st_out, d, status = cc.step(prm, gains, st_out, tr.meas[k], tr.ref[k])
                assert not status & (sg.FAULT_MASK | reset_bit), (label, k)
                assert np.all(np.isfinite(d)), (label, k)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_impossible_position_is_a_fault_with_finite_outputs(precision):
    """A finite position no rig can have (1e29 .. just under 1e30, which passes the
    non-finite test, or 101 strokes away) is FAULT_MEAS_RANGE: the safe voltage, finite
    outputs, never re-acquired into the state (issue 13: in float, re-acquiring 1e30 gave NaN
    diagnostics without a fault).  A position just outside the range is returned, no fault."""
    cc = c_controller(precision)
    prm, gains = prm_vector(), reference_controller().gains
    rig = reference_params()
    tr = recorded_trajectory()
    c = rig.controller
    stroke, mid = c.z_max_m - c.z_min_m, 0.5 * (c.z_min_m + c.z_max_m)
    real = np.float32 if precision == "float" else np.float64
    safe = float(real(rig.valve.safe_voltage_V))
    for z in (1e29, 9.9e29, -9.9e29, mid + 101.0 * stroke, mid - 101.0 * stroke):
        st = np.array(tr.state[100], float)
        for k in range(101, 141):  # long enough for the bound to widen to the whole range
            meas = np.array([z, tr.meas[k][1]])
            u, st, d, status = cc.step(prm, gains, st, meas, tr.ref[k])
            assert status & sg.status_bit("FAULT_MEAS_RANGE"), (z, k)
            assert u == safe, (z, k)
            assert np.all(np.isfinite(st)) and np.all(np.isfinite(d)), (z, k)
            assert abs(st[sg.index(sg.STATE, "z_err_hat_m")]) < stroke, (z, k)
    st = np.array(tr.state[100], float)
    meas = np.array([c.z_max_m + 0.01, tr.meas[101][1]])
    _, _, d, status = cc.step(prm, gains, st, meas, tr.ref[101])
    assert not status & sg.FAULT_MASK and np.all(np.isfinite(d))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_non_finite_state_is_reinitialised(precision):
    """A corrupted state never latches: the same sample re-initialises it and controls."""
    cc = c_controller(precision)
    prm, gains = prm_vector(), reference_controller().gains
    tr = recorded_trajectory()
    for i in range(len(sg.CONTROLLER_STATE)):
        st = np.array(tr.state[100], float)
        st[i] = np.nan
        u, st_out, d, status = cc.step(prm, gains, st, tr.meas[101], tr.ref[101])
        assert status & sg.status_bit("STATE_RESET"), i
        assert not status & sg.FAULT_MASK, i
        assert -5.0 <= u <= 5.0 and np.all(np.isfinite(st_out)) and np.all(np.isfinite(d))
        for k in range(102, 160):  # and it goes on controlling
            u, st_out, d, status = cc.step(prm, gains, st_out, tr.meas[k], tr.ref[k])
            assert not status & (sg.FAULT_MASK | sg.status_bit("STATE_RESET")), (i, k)
