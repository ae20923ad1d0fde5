"""The reference governor's model (model/governor.py, model/governor_tracker.py) on its own.

Evidence that is not the governor's code: the envelope's full flow against the valve law; the
planner's plans (a move that ``pam_traj_check`` accepts passes unchanged, bit for bit, and the
step then equals the law fed directly); the physics by hand (the pressure and, by central
differences of the gas mass along the governed reference, the mass flow it needs, against the
valve's full flow); the triple integrator the law's estimator assumes of a reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.move_check import FITS, check_move
from pamgen.model.reference import ReferenceController
from pamgen.model.symbols import numeric_view, specialise, with_constants
from pamgen.model.trajectory import KinematicLimits, eval_plan, plan_move
from pamgen.model.valve_flow import FLOW_SHAPE_TOL, valve_mass_flow
from tests.support.sil_support import GENERATED, reference_params

TS = 1e-3
N_LAW = len(sg.STATE)
BIT = sg.status_bit("REF_LIMITED")


@pytest.fixture(scope="module")
def rc():
    return ReferenceController(reference_params())


def _followed(st):
    """The reading of a rig that follows the governed reference: the position of the last
    governed sample, the pressure the law predicted (no residual: the sensor supervision,
    which would rightly flag a constant reading under a moving reference, stays quiet)."""
    return np.array([st[N_LAW], st[sg.index(sg.STATE, "p_pred_Pa")]])


def _drawn_rig(rng):
    p = reference_params()
    return p.replace(
        gas__supply_pressure_Pa=rng.uniform(4.0e5, 1.0e6),
        gas__heat_capacity_ratio=rng.uniform(1.3, 1.42),
        valve__area_gain_m2_per_V=p.valve.area_gain_m2_per_V * rng.uniform(0.5, 2.0),
        valve__flow_law=int(rng.integers(0, 2)),
        valve__critical_ratio=rng.uniform(0.2, 0.6),
    )


def test_full_flow_is_the_valve_law_at_the_voltage_limits():
    """On drawn rigs (both flow laws): eq. (6) itself, or within the fitted flow function's
    tolerance of it where the build fixes the heat capacity ratio (Saint-Venant)."""
    rng = np.random.default_rng(5)
    for _ in range(12):
        p = _drawn_rig(rng)
        prm = with_constants(numeric_view(p), p)
        spec = with_constants(specialise(numeric_view(p), p), p)
        g, v = p.gas, p.valve
        ps = np.linspace(g.ambient_pressure_Pa, g.supply_pressure_Pa, 401)
        for view, tol in ((prm, 0.0), (spec, FLOW_SHAPE_TOL)):
            e_in, e_out = (np.array([float(x) for x in col]) for col in zip(
                *(flow_capacity(x, view) for x in ps), strict=True
            ))  # fmt: skip
            m_in = np.array([float(valve_mass_flow(x, v.voltage_max_V, prm)) for x in ps])
            m_out = np.array([float(valve_mass_flow(x, v.voltage_min_V, prm)) for x in ps])
            assert np.all(e_in >= 0.0) and np.all(e_out <= 0.0)
            assert np.max(np.abs(e_in - m_in)) <= tol * m_in.max()
            assert np.max(np.abs(e_out - m_out)) <= tol * np.abs(m_out).max()


def _area(p, z):
    return np.polyval(p.muscle.area_coeffs[::-1], z)


def _p_req(p, ref):
    """The pressure a reference sample needs, by hand: eq. (8), (9), (12)."""
    ld = p.load
    area = _area(p, ref[0])
    force = ld.mass_kg * (ld.gravity_m_per_s2 + ref[2]) + ld.viscous_friction_Ns_per_m * ref[1]
    force += ld.coulomb_friction_N * np.tanh(ref[1] / ld.friction_tanh_velocity_m_per_s)
    return p.gas.ambient_pressure_Pa + force / area


def _run_governor(rc, refs, p_noise=0.0, seed=0):
    """The governor alone, its measured pressure the one its own reference needs."""
    rng = np.random.default_rng(seed)
    gov = rc.governor
    st = np.asarray(gov.init(rc.prm, rc.gains, [refs[0, 0], 3e5], refs[0]), float).ravel()
    out, status = np.zeros_like(refs), np.zeros(len(refs), int)
    last = refs[0]
    for k, r in enumerate(refs):
        meas = [last[0], _p_req(rc.params, last) + p_noise * rng.normal()]
        g, st, s = gov.step(rc.prm, rc.gains, st, meas, r)
        st = np.asarray(st, float).ravel()
        out[k], status[k] = np.asarray(g, float).ravel(), int(round(float(s)))
        last = out[k]
    return out, status


def _plans(rng, n):
    p = reference_params()
    c = p.controller
    out = []
    while len(out) < n:
        z0, z1 = rng.uniform(c.z_min_m + 0.005, c.z_max_m - 0.005, 2)
        lim = KinematicLimits(rng.uniform(0.02, 0.3), rng.uniform(0.1, 3.0), rng.uniform(1, 40))
        plan = plan_move(z0, z1, lim)
        if check_move(p, plan).verdict == FITS:
            out.append(plan)
    return out


def _run_governor_passing(rc, refs, p_noise=0.0, seed=0):
    """:func:`_run_governor` as long as every sample passes unchanged, in one CasADi call.

    The reading of sample k is the rig's at the last governed sample; while samples 0..k-1
    passed, that is ``refs[k-1]``: the readings are known beforehand and the governor runs as
    one accumulated map (the same instructions, so the same values, sample by sample).  Up to
    the first altered sample both runs are the same; an altered sample fails the caller's
    check either way.
    """
    rng = np.random.default_rng(seed)
    gov = rc.governor
    last = np.vstack([refs[:1], refs[:-1]])
    noise = np.array([p_noise * rng.normal() for _ in range(len(refs))])
    p_meas = np.array([_p_req(rc.params, r) for r in last]) + noise
    meas = np.column_stack([last[:, 0], p_meas])
    st0 = gov.init(rc.prm, rc.gains, [refs[0, 0], 3e5], refs[0])
    run = gov.step.mapaccum("governed", len(refs), [2], [1])
    g, _, s = run(rc.prm, rc.gains, st0, meas.T, refs.T)
    return np.asarray(g, float).T, np.rint(np.asarray(s, float).ravel()).astype(int)


def test_a_move_pam_traj_check_accepts_passes_bit_for_bit(rc):
    rng = np.random.default_rng(11)
    for plan in _plans(rng, 12):
        refs = eval_plan(plan, np.arange(0.0, 4.0, TS))
        out, status = _run_governor_passing(rc, refs, p_noise=200.0)
        assert not np.any(status), np.nonzero(status)[0][:5]
        assert np.array_equal(out, refs)
    # the accumulated run is the sample-by-sample one (on the last plan's first samples)
    loop_out, loop_status = _run_governor(rc, refs[:300], p_noise=200.0)
    acc_out, acc_status = _run_governor_passing(rc, refs[:300], p_noise=200.0)
    assert np.array_equal(loop_out, acc_out) and np.array_equal(loop_status, acc_status)


def test_with_a_passing_reference_the_step_is_the_law_fed_directly(rc):
    """No cost to feasible moves: the step's output is the law's on the caller's reference.

    Every sample is run (the governor tests that a sample continues the previous one: a
    reference sampled every few samples jumps, and is governed)."""
    plan = plan_move(0.3, 0.05, KinematicLimits(0.15, 0.5, 5.0))
    assert check_move(rc.params, plan).verdict == FITS
    refs = eval_plan(plan, np.arange(0, 3, TS))
    meas = np.column_stack([refs[:, 0], [_p_req(rc.params, r) for r in refs]])
    st = rc.init_state(meas[0], refs[0])
    k = rc.kernels
    for i in range(len(refs)):
        res = rc.step(st, meas[i], refs[i])
        e_v, st_law, diag, status, direct, u_direct = k.update(
            rc.prm, rc.gains, st[:N_LAW], meas[i], refs[i]
        )
        u, stat = k.output(rc.prm, e_v, status, direct, u_direct)
        assert res.voltage_V == float(u) and res.status == int(round(float(stat)))
        # pam_ctrl_step then stores the command for the next sample's pressure prediction
        law_next = np.asarray(st_law, float).ravel().copy()
        law_next[sg.index(sg.STATE, "u_cmd_V")] = float(u)
        assert np.array_equal(res.state[:N_LAW], law_next)
        assert np.array_equal(res.diag, np.asarray(diag).ravel())
        st = res.state


def _infeasible_refs():
    t = np.arange(0.0, 4.0, TS)
    on = (t >= 0.3).astype(float)
    w = 2 * np.pi * 3.0
    sine = np.column_stack(
        [0.15 + on * 0.05 * np.sin(w * t), on * 0.05 * w * np.cos(w * t),
         -on * 0.05 * w**2 * np.sin(w * t), -on * 0.05 * w**3 * np.cos(w * t)]
    )  # fmt: skip
    up, down = np.zeros_like(sine), np.zeros_like(sine)
    up[:, 0] = np.where(t < 0.3, 0.05, 0.29)
    down[:, 0] = np.where(t < 0.3, 0.29, 0.05)
    return {"sine": sine, "step_up": up, "step_down": down}


@pytest.mark.parametrize("case", ["sine", "step_up", "step_down"])
def test_the_governed_reference_needs_no_more_than_the_valve_gives(rc, case):
    """By hand along the governed reference: the pressure it needs is within the limits and
    the mass flow (V p'/chi + p V' z')/(R T), with p' by central differences, is within the
    valve's full flow at that pressure (the Coulomb friction held at its sign between
    samples: its reversal is the law's transient, docs/derivations.md)."""
    p = rc.params
    prm = with_constants(numeric_view(p), p)
    out, status = _run_governor(rc, _infeasible_refs()[case])
    assert status[400:1200].any()
    g = p.gas
    rt, chi = g.R_J_per_kgK * g.T_K, g.polytropic_exponent
    vol = np.polynomial.polynomial.polyval(out[:, 0], p.muscle.volume_coeffs)
    dvol = np.polynomial.polynomial.polyval(
        out[:, 0], np.polynomial.polynomial.polyder(p.muscle.volume_coeffs)
    )
    pr = np.array([_p_req(p, r) for r in out])
    assert pr.max() <= p.controller.pressure_max_Pa + 1.0
    eps = p.load.friction_tanh_velocity_m_per_s
    for k in range(1, len(out) - 1):
        if not status[k] & BIT:
            continue
        th = np.tanh(out[k, 1] / eps)
        lo, hi = (
            _p_req(p, out[i])
            + p.load.coulomb_friction_N * (th - np.tanh(out[i, 1] / eps)) / _area(p, out[i, 0])
            for i in (k - 1, k + 1)
        )
        mdot = (vol[k] * (hi - lo) / (2 * TS) / chi + pr[k] * dvol[k] * out[k, 1]) / rt
        m_in, m_out = (float(x) for x in flow_capacity(pr[k], prm))
        slack = 0.02 * m_in  # the central difference's own error at 1 kHz
        assert m_out - slack <= mdot <= m_in + slack, (case, k, mdot, m_in, m_out)


def test_the_governed_reference_is_the_triple_integrator_the_law_assumes(rc):
    """z+ = z + T z' + T^2/2 z'' + T^3/6 j+ (the estimator's prediction, model.controller_step)."""
    for case, refs in _infeasible_refs().items():
        out, status = _run_governor(rc, refs)
        both = (status[1:] & BIT).astype(bool) & (status[:-1] & BIT).astype(bool)
        z, v, a, j = (out[:, i] for i in range(4))
        pred_z = z[:-1] + TS * v[:-1] + TS**2 / 2 * a[:-1] + TS**3 / 6 * j[1:]
        pred_v = v[:-1] + TS * a[:-1] + TS**2 / 2 * j[1:]
        pred_a = a[:-1] + TS * j[1:]
        inside = both & (z[1:] > 0.0201) & (z[1:] < 0.3049)  # the range clamp is a safety net
        assert inside.sum() > 300, case
        np.testing.assert_allclose(z[1:][inside], pred_z[inside], rtol=0, atol=1e-12)
        np.testing.assert_allclose(v[1:][inside], pred_v[inside], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a[1:][inside], pred_a[inside], rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def governing_a_sine(rc):
    """The infeasible sine and the state after its first 500 samples (the governor acting):
    the same for every lost field, so run once (the tests copy the state before changing it)."""
    refs = _infeasible_refs()["sine"]
    st = rc.init_state(np.array([0.15, _p_req(rc.params, refs[0])]), refs[0])
    for k in range(500):
        st = rc.step(st, _followed(st), refs[k]).state
    st.setflags(write=False)
    return refs, st


@pytest.mark.parametrize("field", [s.name for s in sg.GOVERNOR_STATE])
@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e29, -7.0])
def test_a_lost_governor_state_is_reinitialised(rc, governing_a_sine, field, bad):
    refs, st = governing_a_sine
    i = N_LAW + sg.index(sg.GOVERNOR_STATE, field)
    meas = _followed(st)
    st = st.copy()
    st[i] = bad
    res = rc.step(st, meas, refs[500])
    c = rc.params.controller
    kept = bad == -7.0 and field not in ("gov_blend", "fit_time_s")
    if kept:
        # within STATE_MARGIN of the rig's bounds (as the law's own state, -7 m is 25 strokes
        # from the range): kept, and the governed reference is clamped back into the range
        assert not res.status & sg.status_bit("STATE_RESET") and not res.status & sg.FAULT_MASK
    else:
        # lost: restarted at rest at the measured position (no jump away from the load)
        assert res.status & sg.status_bit("STATE_RESET") and not res.status & sg.FAULT_MASK
        assert abs(res.governed_ref[0] - meas[0]) <= 1e-3 and abs(res.governed_ref[1]) < 0.05
    assert np.all(np.isfinite(res.state)) and np.isfinite(res.voltage_V)
    st = res.state
    for k in range(501, 700):
        res = rc.step(st, _followed(st), refs[k])
        g = res.governed_ref
        assert np.all(np.isfinite(g)) and c.z_min_m <= g[0] <= c.z_max_m, k
        if not kept:
            # (a kept -7 m moves the governed reference to the range's end at once, and the
            # rig of this test with it: the law re-acquires that reading, by its own reset)
            assert not res.status & sg.status_bit("STATE_RESET"), k
        st = res.state


def test_a_non_finite_reference_is_passed_on_while_the_governed_one_comes_to_rest(rc):
    """The law faults on it (FAULT_REF, the safe voltage); the governor brakes its own
    reference to rest inside the range and rejoins the caller's once it is finite again."""
    refs = _infeasible_refs()["sine"].copy()
    refs[1500:1900] = np.nan
    st = rc.init_state(np.array([0.15, _p_req(rc.params, refs[0])]), refs[0])
    c = rc.params.controller
    for k in range(len(refs)):
        res = rc.step(st, _followed(st), refs[k])
        st = res.state
        g = st[N_LAW:]
        assert np.all(np.isfinite(g)) and c.z_min_m <= g[0] <= c.z_max_m, k
        if 1500 <= k < 1900:
            assert res.status & sg.status_bit("FAULT_REF") and not res.status & BIT, k
        if k == 1899:
            assert abs(g[1]) < 1e-3 and abs(g[2]) < 0.05  # at rest
    assert res.status & BIT  # the infeasible sine goes on being governed


def _governor_function(params, *names):
    """``governor_step``'s named outputs as a function of (prm, gains, state, meas, ref)."""
    import casadi as ca

    from pamgen.model.gains import gain_size, split_gains
    from pamgen.model.governor import governor_step
    from pamgen.model.symbols import casadi_param_vector

    prm_vec, prm = casadi_param_vector()
    with_constants(prm, params)
    specialise(prm, params)
    gains = ca.SX.sym("g", gain_size())
    gst = ca.SX.sym("s", len(sg.GOVERNOR_STATE))
    y, r = ca.SX.sym("y", len(sg.MEAS)), ca.SX.sym("r", len(sg.REF))
    out = governor_step(prm, split_gains(gains)["plaus"], gst, y, r)
    return ca.Function("t", [prm_vec, gains, gst, y, r], [out[n] for n in names])


def test_a_sample_at_rest_where_the_governed_one_rests_passes_every_test(rc):
    """The shortcut at rest (model.governor: ``still``) changes no decision: at 20,000 such
    samples over the range, every pressure reading (non-finite ones included) and every
    governor state of that kind, the full pass test (the envelope at the sample, the stop,
    the continuation) holds, so the step's outputs are those the full test gives.  The
    printed kernel computes the envelope only off rest (a guarded block)."""
    params = rc.params
    f = _governor_function(params, "still", "held_full")
    n = 20_000
    rng = np.random.default_rng(41)
    c = params.controller
    z = rng.uniform(c.z_min_m, c.z_max_m, n)
    z[:2] = c.z_min_m, c.z_max_m
    lp = rng.uniform(-0.05, 0.05, n)
    g = np.column_stack(
        [z, 0 * z, 0 * z, z + lp, rng.uniform(-0.2, 0.2, n), rng.choice([0, 0.5, 1], n),
         rng.uniform(0, 0.5, n)]
    )  # fmt: skip
    p = rng.uniform(0.0, 2.0e6, n)
    p[rng.uniform(size=n) < 0.03] = np.nan
    y_v = np.column_stack([z + rng.normal(0.0, 1e-3, n), p])
    r_v = np.column_stack([z, 0 * z, 0 * z, 0 * z])
    still, held = (np.asarray(x).ravel() for x in f.map(n)(rc.prm, rc.gains, g.T, y_v.T, r_v.T))
    assert still.all()
    assert held.all()
    # off rest the shortcut does not apply: a sample moving at 1 mm/s is not still
    r_v[:, 1] = 1e-3
    still, _ = (np.asarray(x).ravel() for x in f.map(n)(rc.prm, rc.gains, g.T, y_v.T, r_v.T))
    assert not still.any()
    # the printed governor computes the muscle area at the sample only off rest
    text = (GENERATED / "pam_controller.c").read_text()
    body = text[text.index("void pam_kernel_ref_governor(") :]
    body = body[: body.index("\n}\n")]
    area = [ln for ln in body.splitlines() if "muscle_area_coeffs[5] * ref->z_m" in ln]
    assert area and all(ln.startswith(" " * 8) for ln in area), area


def test_the_step_takes_a_sample_at_rest_by_its_own_test_and_outputs(rc):
    """``rest`` (GovernorKernels.rest: the raw state and the sample alone) is the governor's
    ``still`` at 20,000 samples at rest and moved off it in one field each (a derivative, the
    position beyond an end, the governed sample one ulp away, the low-pass, the blend or the
    fit time out of range, signed zeros, non-finite values); where it holds, the at-rest
    outputs equal the whole step's, which pam_ctrl_step and the reference then skip."""
    from pamgen.verify.golden import Oracle
    from pamgen.verify.governor_sil import rest_inputs

    params = rc.params
    still_fn = _governor_function(params, "still")
    n = 20_000
    rng = np.random.default_rng(43)
    g, r_v = rest_inputs(Oracle(params), rng, n)
    y_v = np.column_stack([r_v[:, 0] + rng.normal(0.0, 1e-3, n), rng.uniform(0.0, 2e6, n)])
    y_v[rng.uniform(size=n) < 0.03, 1] = np.nan
    gov = rc.governor
    rest = np.asarray(gov.rest.map(n)(rc.prm, rc.gains, g.T, r_v.T)).ravel()
    still = np.asarray(still_fn.map(n)(rc.prm, rc.gains, g.T, y_v.T, r_v.T)).ravel()
    assert np.array_equal(rest, still)
    assert 0.3 * n < rest.sum() < 0.6 * n  # both outcomes, each field's moves among them
    at = rest != 0.0
    whole = [np.asarray(x) for x in gov.step.map(n)(rc.prm, rc.gains, g.T, y_v.T, r_v.T)]
    short = [np.asarray(x) for x in gov.at_rest.map(n)(rc.prm, g.T, r_v.T)]
    for a, b in zip(whole, short, strict=True):
        assert np.array_equal(a[:, at], b[:, at])  # values (a signed zero equals zero)
    # off rest the whole step differs from the at-rest outputs somewhere: the test matters
    assert any(not np.array_equal(a[:, ~at], b[:, ~at]) for a, b in zip(whole, short, strict=True))
    # hand-set plausibility bounds that are NaN or negative: rest is false (the implications
    # it rests on need bounds >= 0), so the step decides; still may hold there (a NaN jerk
    # bound counts as the finite limit in the sample's validity), where the step's own
    # shortcut gives the outputs at rest
    from pamgen.model.gains import split_gains

    plaus_at = split_gains(list(range(len(rc.gains))))["plaus"]  # [a, v, j, mdot]
    for bad in (np.nan, -1.0):
        for i in plaus_at[:3]:
            gains = np.array(rc.gains, float)
            gains[i] = bad
            rest_bad = np.asarray(gov.rest.map(n)(rc.prm, gains, g.T, r_v.T)).ravel()
            still_bad = np.asarray(still_fn.map(n)(rc.prm, gains, g.T, y_v.T, r_v.T)).ravel()
            assert not rest_bad.any(), (i, bad)
            assert still_bad.any() == (i == plaus_at[2] and np.isnan(bad)), (i, bad)


def test_the_governor_idle_passes_the_sample_and_keeps_its_state(rc):
    """``idle`` (GovernorKernels.idle) implies ``rest`` at 20,000 samples idle and moved off it
    in one field each (a derivative, the position beyond an end, the governed sample or the
    low-pass one ulp away, the low-pass moving, the blend or the fit time one ulp below their
    steady values, signed zeros, non-finite values), and where it holds the whole step gives
    the caller's sample, the state itself and no status: pam_ctrl_step and the reference then
    run no governor kernel but the test.  Where the sample rests but the governor is not idle
    the step changes its state: the extra tests matter."""
    from pamgen.model.gains import split_gains
    from pamgen.verify.golden import Oracle
    from pamgen.verify.governor_sil import idle_inputs, rest_inputs

    n = 20_000
    rng = np.random.default_rng(47)
    oracle = Oracle(rc.params)
    g_i, r_i = idle_inputs(oracle, rng, n)
    g_r, r_r = rest_inputs(oracle, rng, n)
    g, r_v = np.vstack([g_i, g_r]), np.vstack([r_i, r_r])
    m = len(g)
    y_v = np.column_stack([r_v[:, 0] + rng.normal(0.0, 1e-3, m), rng.uniform(0.0, 2e6, m)])
    y_v[rng.uniform(size=m) < 0.03, 1] = np.nan
    gov = rc.governor
    idle = np.asarray(gov.idle.map(m)(rc.prm, rc.gains, g.T, r_v.T)).ravel() != 0.0
    rest = np.asarray(gov.rest.map(m)(rc.prm, rc.gains, g.T, r_v.T)).ravel() != 0.0
    assert np.all(rest[idle])
    assert 0.2 * n < idle[:n].sum() < 0.7 * n  # both outcomes among the idle class
    ref_g, st, status = (
        np.asarray(x) for x in gov.step.map(m)(rc.prm, rc.gains, g.T, y_v.T, r_v.T)
    )
    assert np.array_equal(ref_g[:, idle], r_v[idle].T)  # values (a signed zero equals zero)
    assert np.array_equal(st[:, idle], g[idle].T)
    assert not status[:, idle].any()
    # at rest but not idle the step moves the state somewhere (the low-pass, the blend, the
    # fit time), so idle's own tests are needed
    not_idle = rest & ~idle
    assert not_idle.sum() > 0.1 * n
    assert not np.array_equal(st[:, not_idle], g[not_idle].T)
    # hand-set plausibility bounds that are NaN or negative: never idle
    plaus_at = split_gains(list(range(len(rc.gains))))["plaus"]
    for bad in (np.nan, -1.0):
        for i in plaus_at[:3]:
            gains = np.array(rc.gains, float)
            gains[i] = bad
            assert not np.asarray(gov.idle.map(m)(rc.prm, gains, g.T, r_v.T)).any(), (i, bad)


def test_the_tests_at_rest_and_idle_need_their_parameter_preconditions(rc):
    """A parameter set the shortcuts' implications do not hold for leaves every sample to the
    step: a negative sample period (the fit time's sum would leave its hold: idle false, rest
    still exact), a range without a finite middle or length (the state test of the governed
    position fails: both false, where the step resets the state)."""
    from pamgen.model.parameters import runtime_fields

    names = [f.c_name for f in runtime_fields()]
    z = 0.15
    g = np.array([z, 0.0, 0.0, z, 0.0, 1.0, 0.5])
    r_v = np.array([z, 0.0, 0.0, 0.0])
    y_v = np.array([z, 3e5])
    gov = rc.governor

    def flags(prm):
        idle = float(gov.idle(prm, rc.gains, g, r_v))
        rest = float(gov.rest(prm, rc.gains, g, r_v))
        _, st, status = (np.asarray(x, float).ravel() for x in gov.step(prm, rc.gains, g, y_v, r_v))
        return idle, rest, st, status

    idle, rest, st, status = flags(rc.prm)
    assert idle == rest == 1.0 and np.array_equal(st, g) and status[0] == 0.0
    prm = np.array(rc.prm, float)
    prm[names.index("controller_sample_period_s")] = -1e-3
    idle, rest, st, _ = flags(prm)
    assert idle == 0.0 and rest == 1.0 and st[6] < 0.5  # the step moves the fit time
    reset = float(sg.status_bit("STATE_RESET"))
    for lo, hi, broken in (
        (-np.inf, np.inf, True),  # no finite middle
        (1e308, 1.0000001e308, True),  # the middle overflows, the stroke does not
        (1e308, 1.7e308, False),  # both overflow: every state test passes, nothing to refuse
    ):
        prm = np.array(rc.prm, float)
        prm[names.index("controller_z_min_m")], prm[names.index("controller_z_max_m")] = lo, hi
        g_at, r_at = g.copy(), r_v.copy()
        if np.isfinite(lo):
            g_at[[0, 3]] = r_at[0] = lo
        idle = float(gov.idle(prm, rc.gains, g_at, r_at))
        rest = float(gov.rest(prm, rc.gains, g_at, r_at))
        step = [np.asarray(x, float).ravel() for x in gov.step(prm, rc.gains, g_at, y_v, r_at)]
        if broken:  # the step resets the state: neither shortcut may take the sample
            assert idle == rest == 0.0 and int(step[2][0]) & int(reset), (lo, hi)
        else:  # the shortcuts hold, and so do their outputs
            assert idle == rest == 1.0, (lo, hi)
            assert np.array_equal(step[0], r_at) and np.array_equal(step[1], g_at)


def test_and_then_is_the_and_of_two_flags():
    """model.governor's nested pass test: a select on the first flag equals their and, for
    flags from comparisons with NaN and infinities too."""
    import casadi as ca

    from pamgen.model.governor import _and_then

    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("f", [a, b], [_and_then(a > 0.0, b <= 1.0), ca.logic_and(a > 0.0, b <= 1.0)])
    for x in (np.nan, -np.inf, -1.0, 0.0, 2.0, np.inf):
        for w in (np.nan, -np.inf, 0.5, 1.0, 3.0, np.inf):
            nested, plain = (float(v) for v in f(x, w))
            assert nested == plain, (x, w)
