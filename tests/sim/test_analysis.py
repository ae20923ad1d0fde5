"""pamgen analyze: the linearised loop against independent evidence.

* the closed-loop Jacobian from CasADi equals central differences of one sample of the Python
  reference controller and the truth plant (eigenvalues);
* the loop transfer equals a frequency sweep of the nonlinear C loop (generated controller,
  truth plant, computation delay) with a small sine injected at the valve command, at the
  gain and phase crossovers of the analysis: so do the margins derived from it;
* the margins equal python-control's own ``stability_margins`` of the same StateSpace;
* with the design's assumptions made true (the controller's exact valve inverse, a fast
  velocity estimator, no spool lag or delay, Coulomb friction off its kink), the closed-loop
  poles converge to the designed ones (eq. 27, 33: model/outer_loop.py, model/gains.py) as Ts -> 0;
* the plant model with a valve hook is the truth's right-hand side;
* ``analyze`` writes margins.json and the PNGs.
"""

from __future__ import annotations

import json

import casadi as ca

# the analyze extra is part of the dev extra (make setup, .ci/run): a missing one fails here
import control as ct
import numpy as np
import pytest
from PIL import Image

from pamgen.identify.reidentify import _margins_section
from pamgen.model import signals as sg
from pamgen.model.loop_bounds import BOUNDS
from pamgen.model.loop_linear import Linearizer, LoopSettings, _plant_rhs
from pamgen.model.loop_margins import (
    designed_poles,
    frequency_response,
    loop_margins,
    match_poles,
)
from pamgen.model.parameters import flatten
from pamgen.model.reference import ReferenceController
from pamgen.model.symbols import numeric_view
from pamgen.model.truth.symbolic import build_truth_rhs, build_truth_step
from pamgen.model.valve_flow import FLOW_SHAPE_TOL, valve_mass_flow
from pamgen.model.valve_inverse import CROSSING_CATCH_UP_GAIN, crossing_inverse
from pamgen.sim.analysis.margins import state_space
from pamgen.sim.analysis.report import analyze
from pamgen.sim.analysis.sweep import run_loop, sweep_loop_gain
from tests.support.sil_support import GENERATED, PARAMS_FILE, reference_params
from tools.docs_sources import read_table

#: moving operating points, one per direction, mid-stroke
POINTS = ((0.134, 0.04), (0.2, -0.05))


@pytest.fixture(scope="module")
def lin():
    return Linearizer(reference_params())


def test_closed_loop_jacobian_equals_finite_differences(lin):
    p = reference_params()
    z, v = POINTS[0]
    fd_lin = Linearizer(p, LoopSettings(delay_samples=0), kernels=lin.kernels)
    loop = fd_lin.linearize(z, v)
    x, st, ref = fd_lin.operating_point(z, v)
    x[3] = loop.valve_V
    rc = ReferenceController(p, kernels=lin.kernels)
    step, prm = build_truth_step(10), np.asarray(flatten(p))

    # the governor passes the operating point's reference as it is (its state is a copy of
    # the reference, no loop mode): held at its init, the law's state is the loop's
    gov0 = rc.init_state(np.array([x[1], x[0]]), ref)[len(sg.STATE) :]

    def sample(s):
        r = rc.step(np.concatenate([s[4:], gov0]), np.array([s[1], s[0]]), ref)
        assert not r.status & sg.status_bit("REF_LIMITED")
        xn = step(s[:4], r.voltage_V, prm, p.load.mass_kg, 3e-3, p.controller.sample_period_s)
        return np.concatenate([np.asarray(xn).ravel(), r.state[: len(sg.STATE)]])

    s0 = np.concatenate([x, st])
    # absolute steps small enough to stay on one piece of the inverse and the crossing (the
    # loop is piecewise smooth), large enough for double round-off; the age counters do not
    # enter
    steps = np.array([0.1, 1e-8, 1e-7, 1e-6, 1e-4, 1e-4, 1e-9, 1e-7, 1e-6, 1e-9, 0.1, 0, 0, 1e-6])
    # the supervision's states: those with a continuous value at the operating point are
    # perturbed (the counters, flags and mode are discrete; the CUSUM and the rate envelope sit
    # at their lower bound 0)
    sup_steps = {"z_meas_prev_m": 1e-6, "p_allow_Pa": 1.0, "stop_v_m_per_s": 1e-6}
    steps = np.concatenate([steps, [sup_steps.get(n, 0.0) for n in sg.SUPERVISION_STATE]])
    n = steps.size
    J = np.zeros((n, n))
    for i in np.nonzero(steps)[0]:
        d = np.zeros(n)
        d[i] = steps[i]
        J[:, i] = (sample(s0 + d) - sample(s0 - d)) / (2 * d[i])
    # the hysteresis direction state is driven by the reference alone: its row holds only its
    # own exact Dahl factor (0 in a build without hysteresis, which does not compute it), so it
    # is no loop mode and the analysis leaves it out
    ih = 4 + sg.index(sg.STATE, "hys_dir")
    delta = p.muscle.hysteresis_length_m
    dahl = np.exp(-abs(v) * p.controller.sample_period_s / delta)
    assert J[ih, ih] == pytest.approx(dahl if p.muscle.hysteresis_fraction else 0.0)
    assert np.max(np.abs(np.delete(J[ih], ih))) == 0.0
    sup = [4 + sg.index(sg.STATE, name) for name in sg.SUPERVISION_STATE]
    loop_rows = [i for i in range(n) if i != ih and i not in sup]
    # and the loop does not depend on them: their columns are zero in the loop's rows
    perturbed = [4 + sg.index(sg.STATE, name) for name in sup_steps]
    assert np.max(np.abs(J[np.ix_(loop_rows, perturbed)])) == 0.0
    keep = loop_rows
    J = J[np.ix_(keep, keep)]
    A = loop.closed_loop_matrix()
    # element by element, against each column's scale (the states' units differ by 1e8):
    # central differences' truncation leaves below 1e-6
    scale = np.max(np.abs(A), axis=0)
    used = scale > 0.0  # the age counters' columns are zero in both
    assert np.max(np.abs(J - A)[:, used] / scale[used]) < 1e-5
    assert np.all(J[:, ~used] == 0.0)
    # the eigenvalues: the velocity estimator's triple pole, split by the loop, makes three of
    # them sensitive (a perturbation e of the matrix moves a triple root by ~e^(1/3)); the
    # differences' 1e-6 leaves them within 1e-4, the others within 1e-5
    fd = np.sort_complex(np.linalg.eigvals(J))
    an = np.sort_complex(np.linalg.eigvals(A))
    np.testing.assert_allclose(fd, an, atol=1e-4)
    near = np.abs(an - np.exp(p.controller.velocity_observer_pole_per_s * 1e-3)) > 0.2
    np.testing.assert_allclose(fd[near], an[near], atol=1e-5)


@pytest.mark.parametrize("point", POINTS, ids=lambda p: f"z{p[0]}-v{p[1]}")
def test_loop_gain_equals_a_sweep_of_the_nonlinear_c_loop(lin, point):
    z, v = point
    loop = lin.linearize(z, v)
    m = loop_margins(loop)
    ws = np.array([m.gain_crossover_rad_per_s, m.phase_crossover_rad_per_s])
    measured = sweep_loop_gain(
        reference_params(), z, v, ws, amplitude_V=1e-3, periods=3, generated_dir=GENERATED
    )
    linear = frequency_response(loop.open_loop(), loop.sample_period_s, ws)
    # the sweep drifts along the motion (a few mm), with the loop's coefficients: 1 % and
    # 0.5 deg
    np.testing.assert_allclose(np.abs(measured), np.abs(linear), rtol=1e-2)
    dphase = np.degrees(np.angle(measured / linear))
    assert np.all(np.abs(dphase) < 0.5), dphase
    # the margins the sweep gives at the analysis' crossovers
    pm_sweep = 180.0 + np.degrees(np.angle(measured[0]))
    assert abs(pm_sweep - m.phase_margin_deg) < 0.5
    assert abs(abs(measured[0]) - 1.0) < 1e-2
    gm_sweep = -20 * np.log10(abs(measured[1]))
    assert abs(gm_sweep - m.gain_margin_dB) < 0.1


def test_margins_equal_python_control(lin):
    loop = lin.linearize(*POINTS[1])
    ours = loop_margins(loop)
    sys = state_space(loop)
    assert isinstance(sys, ct.StateSpace) and sys.dt == loop.sample_period_s
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(sys, returnall=True, method="frd")
    gm, wpc = np.atleast_1d(gm), np.atleast_1d(wpc)
    up = gm[gm > 1].min()
    assert abs(20 * np.log10(up) - ours.gain_margin_dB) < 0.05
    assert abs(np.min(pm) - ours.phase_margin_deg) < 0.1
    assert abs(wgc[np.argmin(pm)] - ours.gain_crossover_rad_per_s) < 0.5
    # the closed loop of python-control's feedback is the loop's own
    poles = np.sort_complex(ct.feedback(sys, 1).poles())
    np.testing.assert_allclose(
        poles, np.sort_complex(np.linalg.eigvals(loop.closed_loop_matrix())), atol=1e-9
    )


#: largest |slope - 1| of valve∘crossing∘inverse beyond the crossing band: the inverse uses the
#: valve's flow limits by the fitted flow function, within FLOW_SHAPE_TOL of the choked flow,
#: and at the analysed pressures the limit flows are over half the choked one
_FIT_SLOPE_TOL = 2.0 * FLOW_SHAPE_TOL


def _ideal_pole_error(T):
    """Largest relative distance of the tracking and observer poles from the design."""
    base = reference_params()
    p = base.replace(
        controller__sample_period_s=T,
        # a fast velocity estimator (|lambda| Ts = 0.3): the design assumes the velocity known
        controller__velocity_observer_pole_per_s=-0.3 / T,
        # well separated poles: the root sensitivity is linear (close poles split as sqrt)
        controller__tracking_poles_per_s=(-10.0, -20.0, -40.0),
        controller__observer_poles_per_s=(-70.0, -140.0),
    )
    sub = 200
    lz = Linearizer(p, LoopSettings(spool_tau_s=T / sub, delay_samples=0, substeps=sub))
    # 10 mm/s: beyond the valve's bridge, Coulomb friction at 10 epsilon (off its kink)
    loop = lz.linearize(0.134, 10 * base.load.friction_tanh_velocity_m_per_s)
    # the controller's inverse is exact there, to its fitted flow function's error
    assert loop.inverse_valve_gain == pytest.approx(1.0, abs=_FIT_SLOPE_TOL)
    poles = np.linalg.eigvals(loop.closed_loop_matrix())
    m = match_poles(poles, designed_poles(p), T)
    slow = [d for d in m if d["group"] in ("tracking", "observer")]
    return max(
        abs(d["closed_loop_per_s"] - d["designed_per_s"]) / abs(d["designed_per_s"]) for d in slow
    )


def test_poles_converge_to_the_designed_ones():
    coarse, fine = _ideal_pole_error(1e-4), _ideal_pole_error(2.5e-5)
    assert fine < 1e-2
    assert fine < coarse / 2.0  # the sampling error shrinks with Ts


def test_plant_hook_is_the_truth_rhs():
    p = reference_params()
    view = numeric_view(p)
    rhs = build_truth_rhs()
    rng = np.random.default_rng(3)
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u")
    hook = ca.Function(
        "h",
        [x, u],
        [_plant_rhs(x, u, view, 90.0, 3e-3, lambda pp, us: valve_mass_flow(pp, us, view))],
    )
    for _ in range(20):
        xs = [
            rng.uniform(2e5, 7e5),
            rng.uniform(0.02, 0.3),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-5, 5),
        ]
        us = rng.uniform(-6, 6)
        want = np.asarray(rhs(xs, us, np.asarray(flatten(p)), 90.0, 3e-3)).ravel()
        np.testing.assert_allclose(np.asarray(hook(xs, us)).ravel(), want, rtol=1e-13, atol=1e-9)


def test_analyze_writes_margins_and_plots(tmp_path):
    pts = [(0.134, 0.05), (0.134, 0.0), (0.305, 0.15)]
    rep = analyze(PARAMS_FILE, tmp_path, points=pts)
    data = json.loads((tmp_path / "margins.json").read_text())
    assert data == json.loads(json.dumps(rep))
    ops = data["operating_points"]
    assert ops[2]["skipped"] == "outside the rig's envelope"
    for key in ("gain_margin_dB", "phase_margin_deg", "delay_margin_s"):
        assert ops[0][key] is not None and data["worst"][key]["value"] is not None
    assert data["worst"]["phase_margin_deg"]["gain_crossover_rad_per_s"] > 0
    # the delay margin is the phase margin over the crossover
    assert ops[0]["delay_margin_s"] == pytest.approx(
        np.radians(ops[0]["phase_margin_deg"]) / ops[0]["gain_crossover_rad_per_s"], rel=1e-9
    )
    assert ops[1]["at_rest"] and data["dead_zone"][0]["describing_function_min"] == 0.0
    assert len(ops[0]["designed_vs_closed_loop"]) == 8
    # the bounds' verdict, recomputed from the points: the reidentify warning's input
    moving = [o for o in ops if "phase_margin_deg" in o]
    want = [k for k, b in BOUNDS.items() if min(o[k] for o in moving if o[k] is not None) < b]
    unstable = [o for o in moving if not o["closed_loop_stable"]]
    got = data["bounds_broken"]
    assert [g.split()[0] for g in got if not g.startswith("closed")] == want
    assert any(g.startswith("closed loop unstable") for g in got) == bool(unstable)
    holds = dict(data, bounds_broken=[])
    assert ("**Warning:**" in _margins_section(data)) == bool(got)
    assert "**Warning:**" not in _margins_section(holds)
    offer = {
        "phase_margin_deg": 33.9,
        "gain_margin_dB": 11.8,
        "bandwidth_rad_per_s": 12.3,
        "tracking": [-20.0, -25.0, -30.0],
        "observer": [-67.9, -84.8],
        "velocity": -725.0,
        "aim_reached": False,
    }
    broken = dict(data, bounds_broken=["phase_margin_deg 29.45 < 30 at z = 248 mm, v = +150 mm/s"])
    text = _margins_section(broken, offer, "out/params.toml")
    assert "`pamgen tune out/params.toml --out TUNED.toml` reaches a phase margin of 33.9" in text
    assert "pamgen tune" not in _margins_section(holds, offer)
    for name in ("bode.png", "nyquist.png", "poles.png"):
        with Image.open(tmp_path / name) as im:
            assert im.info["dpi"][0] >= 149


@pytest.mark.parametrize("z", [0.05, 0.25])
def test_slow_motion_is_stable_and_the_nonlinear_c_loop_is_still(lin, z):
    """Slow motion in either direction, where the flow lies just beyond the dead zone: the
    linearised loop is stable with valve∘crossing∘inverse = 1 beyond the crossing band and
    g = 1.25 on its catch-up (the old straight bridge put up to 8x the loop gain there: unstable
    at +0.5..+10 mm/s, a 20-97 mV limit cycle in the C loop), and the nonlinear C loop,
    without any injection, keeps its command still: what remains is the encoder's quantisation
    through the feedback (below 2.2 mV peak to peak)."""
    p = reference_params()
    n, skip = 1200, 400  # 1.2 s; the first 0.4 s (initial transient) are not used
    for v in (-0.005, -0.001, 0.0005, 0.002, 0.005):
        loop = lin.linearize(z, v)
        m = loop_margins(loop)
        # the crossing's piece at the command: beyond the band (|E| >= b) the inverse is
        # exact, on the catch-up its slope is g
        e = float(crossing_inverse(np.array(loop.valve_V), p))
        want = 1.0 if abs(e) >= p.valve.blend_width_V else CROSSING_CATCH_UP_GAIN
        assert m.closed_loop_stable
        assert loop.inverse_valve_gain == pytest.approx(want, rel=_FIT_SLOPE_TOL), (v, e)
        assert m.gain_margin_dB > BOUNDS["gain_margin_dB"]
        run = run_loop(p, z, v, np.zeros(n), 0.8, generated_dir=GENERATED)
        t, u = run.t_s[skip:], run.returned_V[skip:]
        u = u - np.polyval(np.polyfit(t, u, 1), t)  # the slow drift along the motion
        assert np.ptp(u) < 5e-3, (z, v, np.ptp(u))


def test_the_bode_data_and_its_margin_marks_are_the_loops_response(lin, tmp_path):
    """bode.csv beside bode.png: |L| and its phase equal C (zI - A)^-1 B + D of the linearised
    loop solved directly at every frequency (not the Schur form the analysis uses), and the
    bars of the worst margins sit where the data cross 0 dB and -180 deg."""
    pts = [(0.15, 0.05), (0.10, -0.15)]
    analyze(PARAMS_FILE, tmp_path, points=pts)
    table = read_table(tmp_path / "bode.csv")
    w = table["omega_rad_per_s"]
    data = json.loads((tmp_path / "margins.json").read_text())
    for (z, v), op in zip(pts, data["operating_points"], strict=True):
        loop = lin.linearize(z, v)
        A, B, C, D = loop.open_loop()
        zs = np.exp(1j * w * loop.sample_period_s)
        eye = np.eye(A.shape[0])
        h = np.array([(C @ np.linalg.solve(q * eye - A, B) + D)[0, 0] for q in zs])
        name = f"z{z * 1e3:.0f}mm_v{v * 1e3:+.0f}mm/s"
        mag, phase = table[f"mag_dB_{name}"], table[f"phase_deg_{name}"]
        assert mag == pytest.approx(20 * np.log10(np.abs(h)), abs=1e-6)
        shift = phase - np.degrees(np.unwrap(np.angle(h)))
        turns = np.round(shift[0] / 360.0)
        # whole turns apart, to 1e-3 deg (the two solvers differ by ~1e-4 deg near the
        # integrators at 0.01 rad/s, where the loop gain is 10^6)
        assert shift == pytest.approx(np.full(w.size, 360.0 * turns), abs=1e-3)
        # the gain margin's bar: -|L| at the phase crossover; the phase margin's: the phase
        # at the gain crossover, above -180 deg
        w_pc, w_gc = op["phase_crossover_rad_per_s"], op["gain_crossover_rad_per_s"]
        assert np.interp(w_pc, w, mag) == pytest.approx(-op["gain_margin_dB"], abs=0.05)
        assert np.interp(w_gc, w, phase) == pytest.approx(-180 + op["phase_margin_deg"], abs=0.2)
