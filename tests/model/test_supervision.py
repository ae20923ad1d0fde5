"""The sensor supervision's pieces (model.supervision): thresholds, start, acknowledgement, stop.

The thresholds are checked against independent computations (SciPy's Gaussian tail, a Monte
Carlo of the CUSUM on the residual's noise model), the start-up and acknowledgement rules and
the stop reference against the Python reference controller, each class drawn over its range.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import norm

from pamgen.model import signals as sg
from pamgen.model import supervision as sv
from pamgen.model.muscle import piston_area
from pamgen.model.reference import ReferenceController
from pamgen.model.symbols import numeric_view

IDX = {s.name: i for i, s in enumerate(sg.STATE)}


@pytest.fixture(scope="module")
def rc(ref_params):
    return ReferenceController(ref_params)


def test_tail_quantile_solves_phi_over_z_and_bounds_the_gaussian_tail():
    """z with phi(z)/z = p (SciPy root), and Q(z) <= p: the threshold errs on the safe side."""
    rng = np.random.default_rng(251)
    for p in 10.0 ** rng.uniform(-14, -4, 40):
        z = float(sv.gaussian_tail_quantile(p))
        root = brentq(lambda x, p=p: norm.pdf(x) / x - p, 1.0, 12.0, xtol=1e-12)
        assert z == pytest.approx(root, rel=2e-3)
        assert norm.sf(z) <= p
        # and it is no cruder than the exact quantile by more than 0.1
        assert z - norm.isf(p) < 0.1


def test_pressure_threshold_follows_the_noise_statistics(ref_params):
    """h = sqrt(2 (sigma^2 + q^2/12)) z(p), p = Ts / interval / 2 / (1 + sigma_d / drift)."""
    rng = np.random.default_rng(252)
    for _ in range(12):
        sigma, q = rng.uniform(20.0, 2000.0), rng.uniform(0.0, 2000.0)
        interval, drift = 10.0 ** rng.uniform(4, 8), rng.uniform(1e3, 1e5)
        P = ref_params.replace(
            sensors__pressure_noise_Pa=sigma,
            sensors__pressure_resolution_Pa=q,
            supervision__false_alarm_interval_s=interval,
            supervision__pressure_drift_Pa_per_s=drift,
        )
        rep = sv.threshold_report(P)
        Ts = P.controller.sample_period_s
        sigma_d = np.sqrt(2.0 * (sigma**2 + q**2 / 12.0))
        p_side = Ts / interval / 2.0 / (1.0 + sigma_d / (drift * Ts))
        root = brentq(lambda x, p=p_side: norm.pdf(x) / x - p, 1.0, 12.0, xtol=1e-12)
        assert rep["sigma_d_Pa"] == pytest.approx(sigma_d, rel=1e-12)
        assert rep["p_side"] == pytest.approx(p_side, rel=1e-12)
        assert rep["h_Pa"] == pytest.approx(sigma_d * root, rel=2e-3)


def test_cusum_false_alarm_bound_holds_on_the_noise_model():
    """The documented bound P(S > h) <= 2 Q(h / sigma_d) (1 + sigma_d / drift) per sample holds
    where it can be measured (Monte Carlo, h = 3-4 sigma_d) on the one-step residual of a
    controller at rest, n_k - (1 - Kp Ts) n_{k-1} (Gaussian noise, uniform ADC rounding); the
    bound's margin grows with h, so it holds at the 6.3 sigma_d of the reference rig."""
    rng = np.random.default_rng(253)
    sigma, q, drift, c = 200.0, 244.14, 30.0, 1.0 - 150.0 * 1e-3
    sigma_d = np.sqrt(2.0 * (sigma**2 + q**2 / 12.0))
    chains, n = 2000, 4000
    hs = np.array([3.0, 3.5, 4.0]) * sigma_d
    hi, lo = np.zeros(chains), np.zeros(chains)
    prev = rng.normal(0.0, sigma, chains) + rng.uniform(-q / 2, q / 2, chains)
    count = np.zeros(hs.size)
    for _ in range(n):
        cur = rng.normal(0.0, sigma, chains) + rng.uniform(-q / 2, q / 2, chains)
        nu = cur - c * prev
        hi, lo = np.maximum(0.0, hi + nu - drift), np.maximum(0.0, lo - nu - drift)
        count += (np.maximum(hi, lo)[:, None] > hs[None, :]).sum(axis=0)
        prev = cur
    rate = count / (chains * n)
    bound = 2.0 * norm.sf(hs / sigma_d) * (1.0 + sigma_d / drift)
    assert np.all(rate > 0) and np.all(rate <= bound), (rate, bound)
    ratio = rate / bound
    assert np.all(np.diff(ratio) < 0), ratio  # the bound gets more conservative with h


def test_encoder_gate_and_frozen_limit(ref_params):
    """Gate = 2 counts + the estimator's worst prediction error for jerk_uncertainty (the
    plausibility bound's vel_pred_err scaled from its jerk); frozen above 3 counts a sample."""
    from pamgen.model.gains import numeric_gains

    rng = np.random.default_rng(254)
    for _ in range(8):
        q, j = 10.0 ** rng.uniform(-7, -5), rng.uniform(10.0, 1e3)
        P = ref_params.replace(
            sensors__encoder_resolution_m=q, supervision__jerk_uncertainty_m_per_s3=j
        )
        g = numeric_gains(P)
        rep = sv.threshold_report(P)
        want = 2.0 * q + g["vel_pred_err"][0] * j / g["plaus"][2]
        assert rep["z_gate_m"] == pytest.approx(want, rel=1e-12)
        assert rep["frozen_m"] == pytest.approx(3.0 * q, rel=1e-12)


def _hold_pressure(P, z, factor):
    """The pressure whose force (p - p0) A(z) is factor m g, Pa."""
    A = float(piston_area(z, numeric_view(P)))
    return P.gas.ambient_pressure_Pa + factor * P.load.mass_kg * P.load.gravity_m_per_s2 / A


def test_start_refuses_invalid_readings_and_a_pressure_that_cannot_hold_the_load(ref_params, rc):
    """Drawn positions and forces: inside the band started, outside refused unless braked or
    moving; invalid readings refused always (with their bits)."""
    P = ref_params
    band = P.supervision.hold_band
    rng = np.random.default_rng(255)
    rest = np.array([0.0, 0.0, 0.0, 0.0])
    for _ in range(60):
        z = rng.uniform(P.controller.z_min_m, P.controller.z_max_m)
        f = rng.uniform(0.2, 1.8)
        p = _hold_pressure(P, z, f)
        ref = rest.copy()
        ref[0] = z
        if p > P.controller.pressure_valid_max_Pa:  # near z_max, 1.5 m g needs over 10 bar
            assert rc.start([z, p], ref, braked=True)[1] == sg.start_bit("P_INVALID")
            continue
        inside = abs(f - 1.0) <= band
        _, bits = rc.start([z, p], ref)
        assert bits == (0 if inside else sg.start_bit("HOLD_BAND")), (z, f)
        assert rc.start([z, p], ref, braked=True)[1] == 0
        moving = ref.copy()
        moving[1] = rng.uniform(0.01, 0.1)
        assert rc.start([z, p], moving)[1] == 0
    for p in (np.nan, np.inf, -np.inf, 0.0, -1e3, P.controller.pressure_valid_max_Pa + 1.0, 2e6):
        st, bits = rc.start([0.15, p], np.array([0.15, 0.0, 0.0, 0.0]), braked=True)
        assert bits & sg.start_bit("P_INVALID")
        assert st[IDX["sup_mode"]] == sv.NOT_STARTED and np.all(np.isfinite(st))
    for z in (np.nan, np.inf, 1e29):
        _, bits = rc.start([z, 3e5], np.array([0.15, 0.0, 0.0, 0.0]), braked=True)
        assert bits == sg.start_bit("Z_INVALID")


def _latched_pressure_fault(rc, z):
    """A state holding z after a stuck pressure reading (2 bar off) latched its fault."""
    P = rc.params
    ref = np.array([z, 0.0, 0.0, 0.0])
    p_hold = _hold_pressure(P, z, 1.0)
    st, bits = rc.start([z, p_hold], ref)
    assert bits == 0
    for _ in range(60):
        st = rc.step(st, [z, p_hold + 2e5], ref).state
    assert st[IDX["p_fault"]] == 1.0 and st[IDX["sup_mode"]] == sv.STOPPING
    return st, ref, p_hold


def test_ack_is_refused_while_the_fault_is_present_and_restarts_after(ref_params, rc):
    """A latched pressure fault: an ack with the stuck reading (outside the hold band) is
    refused and keeps the state; with a reading that holds the load it restarts (tracking, no
    fault). An ack without anything latched changes nothing."""
    rng = np.random.default_rng(256)
    for z in rng.uniform(0.05, 0.28, 5):
        st, ref, p_hold = _latched_pressure_fault(rc, z)
        st2, bits = rc.ack(st, [z, p_hold + 2e5], ref)
        assert bits == sg.start_bit("HOLD_BAND")
        np.testing.assert_array_equal(st2, st)
        st3, bits = rc.ack(st, [z, p_hold + rng.normal(0, 2e3)], ref)
        assert bits == 0
        assert st3[IDX["p_fault"]] == 0.0 and st3[IDX["sup_mode"]] == sv.TRACKING
        r = rc.step(st3, [z, p_hold], ref)
        assert r.status & (sg.SUPERVISION_MASK | sg.FAULT_MASK) == 0
        st4, bits = rc.ack(r.state, [z, p_hold], ref)
        assert bits == 0
        np.testing.assert_array_equal(st4, r.state)


def test_latch_zero_clears_with_the_condition(ref_params):
    """latch 0: the pressure fault of an invalid reading lasting longer than the bridge clears
    when the reading is valid again and agrees with the prediction: tracking resumes."""
    rc0 = ReferenceController(ref_params.replace(supervision__latch=0.0))
    z = 0.15
    ref = np.array([z, 0.0, 0.0, 0.0])
    p_hold = _hold_pressure(ref_params, z, 1.0)
    st, _ = rc0.start([z, p_hold], ref)
    for _ in range(40):
        st = rc0.step(st, [z, np.nan], ref).state
    assert st[IDX["p_fault"]] == 1.0
    for _ in range(5):
        r = rc0.step(st, [z, st[IDX["p_pred_Pa"]]], ref)
        st = r.state
    assert st[IDX["p_fault"]] == 0.0 and st[IDX["sup_mode"]] == sv.TRACKING
    assert r.status & sg.SUPERVISION_MASK == 0


def test_stop_reference_brakes_at_the_set_deceleration_to_rest(ref_params):
    """From drawn positions and velocities: constant deceleration, rest after v^2 / (2 a)
    (within one sample's travel), then rest; never outside the range."""
    import casadi as ca

    from pamgen.model.gains import gain_size, gains_function, split_gains
    from pamgen.model.parameters import flatten
    from pamgen.model.symbols import casadi_param_vector

    vec, prm = casadi_param_vector()
    gains = ca.SX.sym("g", gain_size())
    zs, vs = ca.SX.sym("z"), ca.SX.sym("v")
    th = sv.thresholds(prm, split_gains(gains))
    f = ca.Function("stop", [vec, gains, zs, vs], [ca.vertcat(*sv.stop_reference(prm, th, zs, vs))])
    flat = flatten(ref_params)
    g = gains_function()(flat)
    a, T = ref_params.supervision.stop_deceleration_m_per_s2, ref_params.controller.sample_period_s
    c = ref_params.controller
    rng = np.random.default_rng(257)
    for _ in range(20):
        v0 = rng.choice([-1, 1]) * rng.uniform(0.0, 0.2)
        z0 = rng.uniform(0.1, 0.22)
        z, v = z0, v0
        accel = []
        for _ in range(2000):
            out = np.asarray(f(flat, g, z, v), float).ravel()
            z, v = out[0], out[1]
            accel.append(out[2])
        assert v == 0.0
        want = z0 + np.sign(v0) * v0 * v0 / (2 * a)
        assert abs(z - min(max(want, c.z_min_m), c.z_max_m)) <= abs(v0) * T + 1e-12
        moving = np.array(accel) != 0.0
        np.testing.assert_allclose(np.abs(np.array(accel)[moving][:-1]), a, rtol=1e-12)


def test_spool_prediction_takes_the_flow_of_the_lagging_spool(ref_params):
    """Against a quadrature of the spool's first-order response over the held sample.

    The flow is linear in the effective voltage beyond the dead zone (eq. 4-6), so where the
    spool stays on one side of an edge of the dead zone over the sample the mean flow is the
    flow of the mean position: equal to rounding.  Where it crosses an edge the flow of the
    mean position differs from the mean flow by at most the opening's slope times the spool's
    mean distance from its mean (the opening is Lipschitz): that bound is checked.
    """
    from scipy.integrate import quad

    from pamgen.model.gains import numeric_gains

    rng = np.random.default_rng(258)
    v = ref_params.valve
    T = ref_params.controller.sample_period_s
    lo_edge = v.zero_shift_V - v.deadzone_halfwidth_V
    hi_edge = v.zero_shift_V + v.deadzone_halfwidth_V
    e_in, e_out = v.voltage_max_V - hi_edge, lo_edge - v.voltage_min_V
    crossing = inside = 0
    for _ in range(400):
        tau = float(rng.choice([0.0, rng.uniform(2e-4, 1e-2)]))
        P = ref_params.replace(valve__spool_time_constant_s=tau)
        prm = numeric_view(P)
        th = sv.thresholds(prm, numeric_gains(P))
        u, u0 = rng.uniform(v.voltage_min_V, v.voltage_max_V, 2)
        st = {
            "u_cmd_V": u,
            "u_spool_V": u0,
            "p_pred_Pa": rng.uniform(3e5, 7e5),
            "p_step_flow_Pa": rng.uniform(-3000.0, 2000.0),
            "p_step_in_Pa": rng.uniform(0.0, 2000.0),
            "p_step_out_Pa": rng.uniform(-3000.0, 0.0),
        }
        p_pred, u_next = (float(x) for x in sv.spool_prediction(prm, th, st))

        def spool(t, u=u, u0=u0, tau=tau):
            return u if tau == 0.0 else u + (u0 - u) * np.exp(-t / tau)

        def step(U, st=st):
            o_in = max(U - hi_edge, 0.0) / e_in
            o_out = max(lo_edge - U, 0.0) / e_out
            return st["p_step_in_Pa"] * o_in + st["p_step_out_Pa"] * o_out

        mean_u = quad(spool, 0.0, T, epsabs=1e-13)[0] / T
        exact = st["p_pred_Pa"] - st["p_step_flow_Pa"]
        exact += quad(lambda t: step(spool(t)), 0.0, T, epsabs=1e-9, limit=200)[0] / T
        assert u_next == pytest.approx(spool(T), abs=1e-12)
        ends = (min(u, u0), max(u, u0))
        if any(ends[0] < e < ends[1] for e in (lo_edge, hi_edge)):
            crossing += 1
            slope = max(st["p_step_in_Pa"] / e_in, -st["p_step_out_Pa"] / e_out)
            spread = quad(lambda t, m=mean_u: abs(spool(t) - m), 0.0, T, epsabs=1e-13)[0] / T
            assert abs(p_pred - exact) <= slope * spread + 1e-6
        else:
            inside += 1
            assert p_pred == pytest.approx(exact, abs=1e-6)
    assert crossing > 20 and inside > 100
