"""The controller's use of the identified effects (issue 16): sensor offset, hysteresis, ISO flow.

Independent evidence: the independent plant's own force and flow laws
(:mod:`pamgen.sim.rig.physics`, written apart from the controller's model), scipy (``brentq``,
``solve_ivp``), SymPy, and the closed loop against the independent plant with the effects present.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from pamgen.core.resources import example_data_dir, package_dir
from pamgen.model import signals as sg
from pamgen.model.controller_kernels import build_kernels
from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.force_control import desired_pressure, feedforward_pressure_rate
from pamgen.model.gains import gains_function
from pamgen.model.hysteresis import direction_next, hysteresis_factor, inverse_force_sympy
from pamgen.model.muscle import piston_area
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.symbols import numeric_view, specialise
from pamgen.model.valve_flow import ISO_6358, iso6358_mass_flow
from pamgen.model.valve_inverse import (
    effective_voltage_for_flow,
    exact_voltage,
    forward_flow_function,
)
from pamgen.sim.rig.effects import validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics

REF_FILE = package_dir("pamgen.params") / "reference_rig.toml"
TRUE_FILE = example_data_dir("imperfect_rig") / "true_params.toml"
#: the imperfect dataset's effects (data/imperfect_rig/README.md)
ALPHA, DELTA_M, OFFSET_PA, B_ISO = 0.03, 5.0e-4, 5000.0, 0.3


@cache
def ref() -> RigParams:
    return load_params(REF_FILE)


def iso_params(b: float = B_ISO) -> RigParams:
    return ref().replace(valve__flow_law=ISO_6358, valve__critical_ratio=b)


def independent_plant(effects: dict, path=REF_FILE) -> RigPhysics:
    truth = {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
    return RigPhysics(build_rig(read_rig_file(path), truth, validate_effects(effects)))


# --- pressure offset ---------------------------------------------------------------------------


@cache
def ref_kernels():
    return build_kernels(ref())


def test_offset_is_subtracted_from_the_reading_before_anything_uses_it():
    """With offset d, reading y gives every output of the kernel bit for bit as offset 0 with the
    reading fl(y - d): the correction is the first operation on the reading, and nothing
    (plausibility, force loop, observer, initialisation) sees the raw value."""
    k = ref_kernels()
    rng = np.random.default_rng(16)
    for d in (5000.0, -3217.5, 0.0):
        p_off = np.asarray(flatten(ref().replace(sensors__pressure_offset_Pa=d)), float)
        p_0 = np.asarray(flatten(ref()), float)
        g_off = np.asarray(gains_function()(p_off), float).ravel()
        g_0 = np.asarray(gains_function()(p_0), float).ravel()
        np.testing.assert_array_equal(g_off, g_0)  # the gains do not depend on the offset
        for _ in range(30):
            y = np.array([rng.uniform(0.02, 0.3), rng.uniform(1.2e5, 7.5e5)])
            r = np.array([y[0] + rng.normal(0, 1e-3), rng.normal(0, 0.1), rng.normal(0, 0.3), 0.0])
            st0 = np.asarray(k.init(p_0, g_0, y, r, 0.0)[0], float).ravel()
            st0[sg.index(sg.STATE, "hys_dir")] = rng.uniform(-1, 1)
            a = k.update(p_off, g_off, st0, y, r)
            b = k.update(p_0, g_0, st0, np.array([y[0], y[1] - d]), r)
            for x, w in zip(a, b, strict=True):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(w))
            ia = k.init(p_off, g_off, y, r, 0.0)
            ib = k.init(p_0, g_0, np.array([y[0], y[1] - d]), r, 0.0)
            for x, w in zip(ia, ib, strict=True):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(w))


# --- hysteresis -----------------------------------------------------------------------------------


def test_sympy_derives_the_inverse_the_kernels_use():
    sol, chosen = inverse_force_sympy()
    import sympy as sp

    assert sp.simplify(sol - chosen) == 0


def test_hysteresis_inverse_round_trips_the_independent_plants_force():
    """p_d of eq. (21) with (H4), fed to the independent plant's muscle (its own A(z) and its
    F_m (1 - alpha h)), delivers the desired force, for any h in [-1, 1]."""
    alpha = 0.05
    params = ref().replace(muscle__hysteresis_fraction=alpha)
    prm = numeric_view(params)
    plant = independent_plant({"hysteresis": {"fraction": alpha}})
    rng = np.random.default_rng(21)
    for _ in range(200):
        F, z, h = rng.uniform(50.0, 3500.0), rng.uniform(0.02, 0.305), rng.uniform(-1.0, 1.0)
        p = float(desired_pressure(F, z, prm, h))
        assert plant.muscle_force(p, z, h) == pytest.approx(F, rel=1e-12)
    # and without hysteresis the paper's eq. (21) exactly (a factor 1.0)
    z, F = 0.1, 1234.5
    assert float(desired_pressure(F, z, numeric_view(ref()), 0.7)) == float(
        F / piston_area(z, numeric_view(ref())) + ref().gas.ambient_pressure_Pa
    )


def test_feedforward_holds_the_hysteretic_force():
    """pdot_ff with the hdot term keeps (p - p0) A(z) (1 - alpha h) constant (Jacobian)."""
    params = ref().replace(muscle__hysteresis_fraction=ALPHA)
    prm = numeric_view(params)
    p, z, zdot, h, hdot = (ca.SX.sym(n) for n in ("p", "z", "zdot", "h", "hdot"))
    F = (p - params.gas.ambient_pressure_Pa) * piston_area(z, prm) * hysteresis_factor(h, prm)
    rate = ca.vertcat(feedforward_pressure_rate(p, z, zdot, prm, h, hdot), zdot, hdot)
    dF = ca.Function("dF", [p, z, zdot, h, hdot], [ca.jtimes(F, ca.vertcat(p, z, h), rate), F])
    rng = np.random.default_rng(3)
    for _ in range(50):
        args = (rng.uniform(1.5e5, 7e5), rng.uniform(0.02, 0.3), rng.uniform(-0.3, 0.3))
        d, f = (float(x) for x in dF(*args, rng.uniform(-1, 1), rng.uniform(-600, 600)))
        assert abs(d) < 1e-9 * abs(f)


def test_direction_state_is_the_exact_dahl_solution():
    """(H3) against solve_ivp of dh/dt = (v - |v| h)/delta (the plant's law), any step."""
    rng = np.random.default_rng(8)
    for _ in range(40):
        h0, v, T = rng.uniform(-1, 1), rng.normal(0, 0.1), 10 ** rng.uniform(-4, -1)
        sol = solve_ivp(
            lambda t, x, v=v: [(v - abs(v) * x[0]) / DELTA_M], (0, T), [h0], rtol=1e-11, atol=1e-13
        )
        got = float(direction_next(h0, v, T, DELTA_M))
        assert got == pytest.approx(sol.y[0, -1], abs=1e-8)
        assert -1.0 <= got <= 1.0
    # at rest it holds its memory exactly (no chatter: the reference velocity is exact)
    for h0 in (-1.0, -0.3, 0.0, 0.999, 1.0):
        assert float(direction_next(h0, 0.0, 1e-3, DELTA_M)) == h0


# --- ISO 6358 valve -------------------------------------------------------------------------------


def test_iso_flow_is_the_independent_plants_iso_flow():
    """The model's ISO flow (choked-equivalent opening) against rig.physics' own ISO law, where
    the plant's laminar patch (r > 0.999) is not involved."""
    params = iso_params()
    phi = forward_flow_function(params)
    plant = independent_plant({"valve": {"flow": "iso6358", "critical_ratio": B_ISO}})
    rng = np.random.default_rng(6358)
    g = params.gas
    p = rng.uniform(g.ambient_pressure_Pa / 0.995, 0.995 * g.supply_pressure_Pa, 300)
    u = rng.uniform(-5.0, 5.0, 300)
    want = np.array([plant.valve_flow(a, b) for a, b in zip(p, u, strict=True)])
    np.testing.assert_allclose(phi(p, u), want, rtol=1e-12, atol=1e-15)
    # and the identification's numpy evaluation is the same function
    ue = np.maximum(u - 0.42, 0) + np.minimum(u + 0.18, 0)
    np.testing.assert_allclose(
        iso6358_mass_flow(p, ue, params.valve.area_gain_m2_per_V, B_ISO, g), want, rtol=1e-12
    )


def test_iso_inverse_inverts_the_independent_plants_iso_flow():
    """The controller's inverse valve map with the ISO law (its flow limits, the ISO flow at
    the voltage limits, and E = E_lim mdot / mdot_lim: model.valve_inverse), on a grid of
    pressures and flows within the valve's capacity: the independent plant's ISO flow at the
    set-point voltage (E beyond the dead zone) is the demanded flow, and brentq on the plant's
    flow finds the same voltage."""
    params = iso_params()
    prm = specialise(numeric_view(params), params)
    p_s, m_s = ca.SX.sym("p"), ca.SX.sym("m")
    inverse = ca.Function(
        "e", [p_s, m_s], [effective_voltage_for_flow(m_s, *flow_capacity(p_s, prm), prm)]
    )
    plant = independent_plant({"valve": {"flow": "iso6358", "critical_ratio": B_ISO}})
    v, g = params.valve, params.gas
    lo = v.zero_shift_V - v.deadzone_halfwidth_V
    hi = v.zero_shift_V + v.deadzone_halfwidth_V
    checked = 0
    for p in np.linspace(1.02 * g.ambient_pressure_Pa, 0.99 * g.supply_pressure_Pa, 17):
        # (the plant's laminar patch near r = 1 is left out: above 0.99 of the supply)
        cap_in, cap_out = plant.valve_flow(p, v.voltage_max_V), plant.valve_flow(p, v.voltage_min_V)
        for m in np.linspace(0.98 * cap_out, 0.98 * cap_in, 33):
            if m == 0.0:
                continue
            u = float(exact_voltage(params, np.array(float(inverse(p, m)))))
            edge = hi if m > 0 else lo
            end = v.voltage_max_V if m > 0 else v.voltage_min_V
            root = brentq(lambda x, p=p, m=m: plant.valve_flow(p, x) - m, *sorted((edge, end)))
            assert u == pytest.approx(root, abs=1e-9)
            assert plant.valve_flow(p, u) == pytest.approx(m, rel=1e-9)
            checked += 1
    assert checked >= 17 * 32
    # the law matters: the Saint-Venant valve differs where the ISO flow is subsonic
    f_sv = float(forward_flow_function(ref())(np.array(6.0e5), np.array(2.0)))
    assert abs(f_sv - plant.valve_flow(6.0e5, 2.0)) > 0.01 * abs(f_sv)


# --- closed loop against the independent plant with the effects ----------------------------------


def _closed_loop(
    ctrl: RigParams,
    truth: RigParams,
    imp: dict,
    seed: int,
    lib_params: RigParams,
    move: dict | None = None,
):
    """fig5 (or ``move``) with ``ctrl``'s parameters in the library generated for ``lib_params``.

    Returns the metrics, the record and the independent plant.
    """
    import tempfile
    from pathlib import Path

    from pamgen.identify.simulated_data import Imperfections, truth_vector
    from pamgen.model.param_write import dump_params
    from pamgen.sim.report import metrics
    from pamgen.sim.rig.cplant import loop_library
    from pamgen.sim.rig_loop import LoopRunner, pressure_noise
    from pamgen.sim.scenario import load_scenario
    from pamgen.sim.simulate import generated_dir_for

    sc = load_scenario("fig5")
    c_prm = np.asarray(flatten(ctrl), float)
    runner = LoopRunner(
        str(loop_library(generated_dir_for(lib_params))),
        c_prm,
        np.asarray(gains_function()(c_prm), float).ravel(),
        {**sc.move, **(move or {})},
        ctrl.controller.sample_period_s,
        sc.n_steps,
    )
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "truth.toml"
        f.write_text(dump_params(truth, "truth"))
        rig = truth_vector(f, Imperfections(**imp))
    res = runner.run(rig, pressure_noise(sc.n_steps, 200.0, seed))
    return metrics(res, runner.sample_period_s, sc.duration_s), res, RigPhysics(rig)


def test_hysteresis_and_offset_compensation_improve_tracking_in_closed_loop():
    """The imperfect dataset's true rig at 50 kg with 3 % hysteresis and a +5 kPa offset in the
    independent plant, fig5: the controller told the effects tracks better than the neutral one
    (each in the code generated for its parameters: the neutral build has no hysteresis work
    and refuses a hysteresis at start, test_a_build_without_hysteresis_refuses_one).  Measured
    (seed 1): RMS 50.5 ->
    27.5 um, max dynamic 243 -> 89 um, static 1.4 -> 2.2 um (the static error is not
    improved: it stays within the noise's 1-5 um, see benchmarks/controller_effects.py)."""
    truth = load_params(TRUE_FILE).replace(load__mass_kg=50.0)
    imp = {"hysteresis_fraction": ALPHA, "sensor_offset_Pa": OFFSET_PA}
    aware = truth.replace(
        muscle__hysteresis_fraction=ALPHA,
        muscle__hysteresis_length_m=DELTA_M,
        sensors__pressure_offset_Pa=OFFSET_PA,
    )
    n, _, _ = _closed_loop(truth, truth, imp, 1, truth)
    e, _, _ = _closed_loop(aware, truth, imp, 1, aware)
    for m in (n, e):
        assert m["diverged"] == 0 and m["fault_steps"] == 0
    assert e["rms_error_m"] < 0.75 * n["rms_error_m"], (n, e)
    assert e["max_dynamic_error_m"] < 0.5 * n["max_dynamic_error_m"], (n, e)
    assert e["static_error_m"] <= 5e-6, (n, e)  # the paper's 10 um with margin


def _valve_flow_error(res, plant: RigPhysics, params: RigParams) -> float:
    """RMS relative error of the plant's static valve flow at the commanded voltage against the
    controller's desired flow, away from the dead-zone bridge and the voltage limits."""
    v = params.valve
    u, p = res.col("valve_V"), res.col("p_meas_Pa") - params.sensors.pressure_offset_Pa
    md = res.col("mass_flow_des_kg_per_s")
    sel = (np.abs(u - v.zero_shift_V) > v.deadzone_halfwidth_V + 0.3) & (np.abs(u) < 4.99)
    got = np.array([plant.valve_flow(a, b) for a, b in zip(p[sel], u[sel], strict=True)])
    assert sel.sum() > 1000
    return float(np.sqrt(np.mean(((got - md[sel]) / md[sel]) ** 2)))


def test_iso_valve_inverse_delivers_the_commanded_flow_in_closed_loop():
    """ISO 6358 flow (b = 0.3) in the independent plant, 90 kg lifted 50 -> 290 mm (filling at
    up to 6 bar, where the laws differ): with flow_law = 1 the valve passes the flow the
    force loop asks for (relative RMS 5.7 % -> 0.8 %, measured); the tracking gains little
    (max dynamic 97 -> 95 um): the force loop's feedback absorbs most of the flow error."""
    truth = load_params(TRUE_FILE)
    imp = {"flow": "iso6358", "critical_ratio": B_ISO}
    aware = truth.replace(valve__flow_law=ISO_6358, valve__critical_ratio=B_ISO)
    up = {"z0_m": 0.05, "z1_m": 0.29}
    n, rn, plant = _closed_loop(truth, truth, imp, 2, truth, up)
    e, re_, _ = _closed_loop(aware, truth, imp, 2, aware, up)
    for m in (n, e):
        assert m["diverged"] == 0 and m["fault_steps"] == 0
    err_n, err_e = _valve_flow_error(rn, plant, truth), _valve_flow_error(re_, plant, aware)
    assert err_e < 0.3 * err_n, (err_n, err_e)
    assert e["max_dynamic_error_m"] <= n["max_dynamic_error_m"], (n, e)
    assert e["rms_error_m"] <= n["rms_error_m"], (n, e)


def test_true_effects_file_reads_back_into_the_imperfections_it_was_written_from():
    """reidentify's fig5 stage reads data/imperfect_rig/true_effects.toml: the writer of the
    file (rig.ident_data.true_effects) gives the file's values back from what was read."""
    import tomllib

    from pamgen.identify.simulated_data import read_true_effects, true_effects, truth_vector

    f = example_data_dir("imperfect_rig") / "true_effects.toml"
    imp = read_true_effects(f)
    assert (imp.hysteresis_fraction, imp.sensor_offset_Pa, imp.flow, imp.critical_ratio) == (
        ALPHA,
        OFFSET_PA,
        "iso6358",
        B_ISO,
    )
    again = true_effects(truth_vector(TRUE_FILE, imp), imp)
    want = tomllib.loads(f.read_text(encoding="utf-8"))["effects"]
    assert again.keys() == want.keys()
    for k, v in want.items():
        assert again[k] == (pytest.approx(v, rel=1e-12) if isinstance(v, float) else v), k


def test_a_build_without_hysteresis_refuses_one():
    """The kernels built for muscle.hysteresis_fraction = 0 have no hysteresis work (no
    exponential, logarithm or power per sample: the direction state's update is gone, the valve's
    flow limits are the fitted flow function) and their start refuses a parameter
    vector with a hysteresis (PARAMS), as it refuses another heat capacity ratio than the one
    the valve's flow function was fitted for; the kernels built for a hysteresis take it."""
    from pamgen.codegen.specs import derived_constants
    from pamgen.model.governor_kernels import build_governor
    from pamgen.model.reference import ReferenceController

    k = ref_kernels()
    # the per-sample work (parameter-only work hoisted): the update and the valve's flow it reads
    hoisted = derived_constants(k, build_governor(ref()))
    assert hoisted.valve_flow is not None
    for fn in (hoisted.update.step, hoisted.valve_flow.step):
        ops = {fn.instruction_id(i) for i in range(fn.n_instructions())}
        assert not ops & {ca.OP_EXP, ca.OP_LOG, ca.OP_POW}, fn.name()
    rc = ReferenceController(ref(), kernels=k)
    meas = np.array([0.3, _holding_pressure(ref(), 0.3)])
    zero_ref = np.array([0.3, 0.0, 0.0, 0.0])
    assert rc.start(meas, zero_ref)[1] == 0
    bit = sg.start_bit("PARAMS")
    for field, value in (("muscle__hysteresis_fraction", ALPHA), ("gas__heat_capacity_ratio", 1.3)):
        other = ReferenceController(ref(), kernels=k)
        other.prm = np.asarray(flatten(ref().replace(**{field: value})), float)
        assert other.start(meas, zero_ref)[1] & bit, field
    aware = ref().replace(muscle__hysteresis_fraction=ALPHA)
    assert ReferenceController(aware).start(meas, zero_ref)[1] & bit == 0


def _holding_pressure(params: RigParams, z: float) -> float:
    """Absolute pressure that holds the load at rest at ``z`` (eq. 8 at rest)."""
    prm = numeric_view(params)
    area = float(piston_area(z, prm))
    return (
        params.gas.ambient_pressure_Pa + params.load.mass_kg * params.load.gravity_m_per_s2 / area
    )
