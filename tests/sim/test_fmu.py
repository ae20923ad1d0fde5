"""pamgen fmu: the FMUs validate, follow the C layouts, and behave as the generated C does.

* fmpy validates both FMUs (schema, names, model structure, units);
* the variables are the C structs' members, in order (parsed from the generated headers);
* an fmpy simulation of the controller FMU, driven by the recorded trajectory, equals the
  Python reference step for step (SIL double tolerance);
* the two FMUs coupled by a Python master reproduce ``pamgen simulate fig5`` (the C loop):
  bit for bit with the simulated reference fed to the inputs; with the FMU's own planner
  within the encoder's quantisation;
* sampling semantics (n samples per step of n Ts, held outputs between samples), tunable
  parameters (a new mass takes effect at the next sample, as in the Python reference),
  FMU states, the rules of the mode machine, and a rebuild from ``sources/``.
"""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

# the fmu extra is part of the dev extra (make setup, .ci/run): a missing fmpy fails here
import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from pamgen.cli.main import main
from pamgen.model import signals as sg
from pamgen.model.parameters import flatten, runtime_fields
from pamgen.model.reference import ReferenceController
from pamgen.sim.fmu.build import build_fmu
from pamgen.sim.fmu.cosim import FmuInstance, run_scenario
from pamgen.sim.fmu.units import parse_unit
from pamgen.sim.tune_loops import LOOP_BOUNDS
from tests.support.sil_support import (
    GENERATED,
    PARAMS_FILE,
    assert_double_close,
    recorded_trajectory,
    reference_params,
)

#: one worker: the FMUs are built once, the recorded trajectory is shared with the SIL tests
pytestmark = pytest.mark.xdist_group("recorded_trajectory")
REF_COLS = ("z_ref_m", "zdot_ref_m_per_s", "zddot_ref_m_per_s2", "zdddot_ref_m_per_s3")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu")
    ctrl = build_fmu(PARAMS_FILE, d / "controller.fmu", "controller")
    plant = build_fmu(PARAMS_FILE, d / "plant.fmu", "plant")
    return ctrl.path, plant.path


@pytest.fixture(scope="module")
def fig5_c():
    from pamgen.sim.scenario import load_scenario
    from pamgen.sim.simulate import run_c

    sc = load_scenario("fig5")
    return sc, run_c(sc, generated_dir=GENERATED)


def test_fmpy_validates_both_fmus(fmus):
    from fmpy.validation import validate_fmu

    for path in fmus:
        assert validate_fmu(str(path)) == []
        md = fmpy.read_model_description(str(path))
        assert md.fmiVersion == "2.0" and md.coSimulation is not None
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            ident = md.coSimulation.modelIdentifier
            assert f"binaries/linux64/{ident}.so" in names
            listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
            assert {f"sources/{f}" for f in listed} == {n for n in names if n.endswith(".c")}
            # every quoted include of the sources resolves inside sources/
            for n in names:
                if n.startswith("sources/"):
                    for inc in re.findall(
                        r'^\s*#\s*include\s+"([^"]+)"', zf.read(n).decode(), re.M
                    ):
                        assert f"sources/{inc}" in names, (n, inc)


def _header_members(header: Path, struct: str) -> list[str]:
    """Scalar members of a generated typedef struct (arrays expanded as name[i])."""
    text = header.read_text()
    body = re.search(r"typedef struct \{([^}]*)\}\s*" + struct + ";", text).group(1)
    out = []
    for name, size in re.findall(r"pam_real (\w+)(?:\[(\d+)\])?;", body):
        out += [f"{name}[{i}]" for i in range(int(size))] if size else [name]
    return out


def test_variables_are_the_c_layouts(fmus):
    md = fmpy.read_model_description(str(fmus[0]))
    by = {}
    for v in md.modelVariables:
        by.setdefault((v.causality, v.type), []).append(v)
    params = [v.name for v in by[("parameter", "Real")]]
    c_params = _header_members(GENERATED / "pam_params.h", "pam_params_t")
    assert [p.replace(".", "_", 1) for p in params[: len(c_params)]] == c_params
    inputs = [v.name for v in by[("input", "Real")]]
    assert inputs[:2] == _header_members(GENERATED / "pam_controller.h", "pam_meas_t")
    assert inputs[2:6] == [
        "ref." + m for m in _header_members(GENERATED / "pam_controller.h", "pam_ref_t")
    ]
    outputs = [v.name for v in by[("output", "Real")]]
    c_out = _header_members(GENERATED / "pam_controller.h", "pam_output_t")
    assert outputs[: len(c_out)] == c_out
    # start values are the parameter file's, units the layouts' (SI)
    starts = [float(v.start) for v in by[("parameter", "Real")][: len(c_params)]]
    assert starts == flatten(reference_params())
    units = [v.unit for v in by[("parameter", "Real")][: len(c_params)]]
    assert units == [parse_unit(sf.unit, sf.index).name for sf in runtime_fields()]
    # the plant exposes exactly the parameters its graph reads: not the mass (an input)
    pmd = fmpy.read_model_description(str(fmus[1]))
    pnames = {v.name for v in pmd.modelVariables}
    assert "load.mass_kg" not in pnames and "mass_kg" in pnames
    assert "valve.area_gain_m2_per_V" in pnames and "controller.z_min_m" not in pnames


def test_units_parse_to_si_exponents():
    # (kg, m, s, K, A)
    assert parse_unit("N s/m").exponents == (1, 0, -1, 0, 0)
    assert parse_unit("J/(kg K)").exponents == (0, 2, -2, -1, 0)
    assert parse_unit("m^2/V").exponents == (-1, 0, 3, 0, 1)
    assert parse_unit("Pa/s").exponents == (1, -1, -3, 0, 0)
    assert parse_unit("1/s").exponents == (0, 0, -1, 0, 0)
    assert parse_unit("m^(2-i)", 3).exponents == (0, -1, 0, 0, 0)
    assert parse_unit("m^(3-i)", 3).name == "1"
    for sf in runtime_fields():  # every unit of the layouts parses
        parse_unit(sf.unit, sf.index)


def test_controller_fmu_equals_python_reference_step_for_step(fmus):
    """fmpy's own co-simulation loop, inputs from the recorded closed-loop trajectory."""
    tr = recorded_trajectory()
    Ts = reference_params().controller.sample_period_s
    n = len(tr.meas)
    names = [s.name for s in sg.MEAS] + ["ref." + s.name for s in sg.REF]
    sig = np.zeros(n, [("time", float)] + [(nm, float) for nm in [*names, "z_target_m"]])
    sig["time"] = np.arange(n) * Ts
    for i, nm in enumerate(names):
        sig[nm] = np.column_stack([tr.meas, tr.ref])[:, i]
    sig["z_target_m"] = tr.ref[:, 0]
    outs = ["valve_V", "status", *[d.name for d in sg.DIAG]]
    res = fmpy.simulate_fmu(
        str(fmus[0]),
        start_time=0.0,
        stop_time=n * Ts,
        step_size=Ts,
        output_interval=Ts,
        input=sig,
        output=outs,
    )
    # row j of the result is after the step from (j-1) Ts: sample j-1
    got = np.column_stack([res[o][1 : n + 1] for o in outs])
    ref = np.column_stack([tr.voltage, tr.status, tr.diag])
    assert_double_close(
        got[:, [0, *range(2, len(outs))]], ref[:, [0, *range(2, len(outs))]], [outs[0], *outs[2:]]
    )
    assert np.array_equal(got[:, 1].astype(int), tr.status)


def test_coupled_fmus_reproduce_simulate_fig5(fmus, fig5_c):
    sc, c = fig5_c
    ref = np.column_stack([c.col(k) for k in REF_COLS])
    fm = run_scenario(*fmus, sc, reference=ref)
    assert fm.columns == c.columns
    # the same C, the same inputs, the same order: bit for bit
    assert np.array_equal(fm.data, c.data)


def test_coupled_fmus_with_the_rk4_plant_reproduce_simulate(fmus):
    """The plant FMU's other integrator (truth.adaptive = false: RK4 with max_step_s) against
    the C loop run with ``[truth.integrator] method = "rk4"``: bit for bit (the first 1.5 s of
    fig5: the move and its end)."""
    from dataclasses import replace

    from pamgen.sim.scenario import load_scenario
    from pamgen.sim.simulate import run_c

    sc = load_scenario("fig5")
    sc = replace(sc, duration_s=1.5, truth={**sc.truth, "integrator": "rk4"})
    c = run_c(sc, generated_dir=GENERATED)
    fm = run_scenario(*fmus, sc, reference=np.column_stack([c.col(k) for k in REF_COLS]))
    assert np.array_equal(fm.data, c.data)
    # and it is another integration than the adaptive one (not the same numbers by accident)
    dp = run_c(replace(sc, truth={**sc.truth, "integrator": "dp54"}), generated_dir=GENERATED)
    assert not np.array_equal(dp.col("p_Pa"), c.col("p_Pa"))


def test_coupled_fmus_with_the_internal_planner_follow_fig5(fmus, fig5_c):
    sc, c = fig5_c
    fm = run_scenario(*fmus, sc)
    for k in REF_COLS[:3]:  # the planner's reference (the jerk steps at segment instants)
        assert np.max(np.abs(fm.col(k) - c.col(k))) < 1e-12
    # the loop runs through a 1 um encoder: rounding-level differences of the reference flip
    # single counts, so the trajectories are not bit for bit the same.  Until the references
    # differ they are; after that each count flip changes the counts that follow (on the
    # reference rig the largest difference was 3.0 um with the velocity pole at -741 1/s and
    # 6.3 um at -740), so the positions are held to the requirement both loops meet: within
    # the static error bound of each other
    q = sc.truth["encoder_resolution_m"]
    dz = np.abs(fm.col("z_m") - c.col("z_m"))
    d_ref = np.max(np.abs(np.column_stack([fm.col(k) - c.col(k) for k in REF_COLS[:3]])), axis=1)
    first_ref = int(np.argmax(d_ref > 0.0)) if np.any(d_ref > 0.0) else len(d_ref)
    assert np.all(dz[: first_ref + 1] == 0.0)
    assert np.max(dz) < LOOP_BOUNDS["static_m"]
    e_fm, e_c = fm.col("z_m") - fm.col("z_ref_m"), c.col("z_m") - c.col("z_ref_m")
    assert abs(np.max(np.abs(e_fm)) - np.max(np.abs(e_c))) < q
    assert not (fm.col("status").astype(int) & sg.FAULT_MASK).any()


def _instance(path, name, **real):
    inst = FmuInstance(path, name)
    inst.start(0.0, real, {})
    return inst


def _step(inst, k, Ts, meas, ref, h=None):
    inst.fmu.setReal(inst.refs(["z_m", "p_Pa", *["ref." + s.name for s in sg.REF]]), [*meas, *ref])
    inst.fmu.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=h or Ts)
    return inst.fmu.getReal(inst.refs(["valve_V", *[d.name for d in sg.DIAG]]))


def test_sampling_tunable_parameters_and_states(fmus):
    tr = recorded_trajectory()
    p = reference_params()
    Ts = p.controller.sample_period_s
    a = _instance(fmus[0], "a")
    b = _instance(fmus[0], "b")
    try:
        # a step of 4 Ts runs four samples with the inputs held: as four steps of Ts
        for k in range(4):
            ua = _step(a, k, Ts, tr.meas[0], tr.ref[0])
        ub = _step(b, 0, Ts, tr.meas[0], tr.ref[0], h=4 * Ts)
        assert ua == ub
        # half steps: the sample runs in the first half, the output holds in the second
        u1 = _step(a, 4, Ts, tr.meas[1], tr.ref[1], h=Ts / 2)
        a.fmu.doStep(currentCommunicationPoint=4.5 * Ts, communicationStepSize=Ts / 2)
        assert a.fmu.getReal(a.refs(["valve_V"]))[0] == u1[0]
        # FMU state: save, run on, restore, run again: the same outputs
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        first = [_step(a, 5 + k, Ts, tr.meas[2 + k], tr.ref[2 + k]) for k in range(5)]
        a.fmu.setFMUstate(a.fmu.deSerializeFMUstate(blob))
        again = [_step(a, 5 + k, Ts, tr.meas[2 + k], tr.ref[2 + k]) for k in range(5)]
        assert first == again
        a.fmu.freeFMUstate(state)
        # a step that does not start where the last one ended is an error
        with pytest.raises(FMICallException):
            a.fmu.doStep(currentCommunicationPoint=1.0, communicationStepSize=Ts)
    finally:
        a.close()
        b.close()


def test_tunable_parameter_takes_effect_at_the_next_sample(fmus):
    """A new mass mid-run: the FMU recomputes the gains in C; the Python reference switches its
    parameter vector and gains at the same sample."""
    tr = recorded_trajectory()
    p = reference_params()
    Ts, k_change, n = p.controller.sample_period_s, 200, 400
    heavy = p.replace(load__mass_kg=120.0)
    rc = ReferenceController(p)
    rc_heavy = ReferenceController(heavy, kernels=rc.kernels)
    inst = _instance(fmus[0], "tune")
    try:
        st = rc.init_state(tr.meas[0], tr.ref[0])
        got, want = [], []
        for k in range(n):
            if k == k_change:
                inst.fmu.setReal(inst.refs(["load.mass_kg"]), [120.0])
                rc = rc_heavy
            got.append(_step(inst, k, Ts, tr.meas[k], tr.ref[k]))
            res = rc.step(st, tr.meas[k], tr.ref[k])
            st = res.state
            want.append([res.voltage_V, *res.diag])
        names = ["valve_V", *[d.name for d in sg.DIAG]]
        assert_double_close(np.array(got), np.array(want), names)
        assert not np.allclose(np.array(got)[k_change:, 0], tr.voltage[k_change:n])
        # a fixed parameter cannot change after initialisation
        with pytest.raises(FMICallException):
            inst.fmu.setReal(inst.refs(["controller.sample_period_s"]), [2e-3])
    finally:
        inst.close()


def test_fmu_builds_from_its_sources(fmus, tmp_path):
    """What another platform does: compile the listed sources with sources/ on the include path
    (here with plain gcc at -O0), drop the binary in, and run it."""
    md = fmpy.read_model_description(str(fmus[0]))
    with zipfile.ZipFile(fmus[0]) as zf:
        zf.extractall(tmp_path / "x")
    src = tmp_path / "x" / "sources"
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    so = tmp_path / "x" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    shipped = tmp_path / "shipped.fmu"
    shipped.write_bytes(fmus[0].read_bytes())
    so.unlink()
    subprocess.run(
        [
            "cc",
            "-std=c99",
            "-O0",
            "-shared",
            "-fPIC",
            f"-I{src}",
            *[str(src / f) for f in listed],
            "-o",
            str(so),
            "-lm",
        ],
        check=True,
    )
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for f in sorted((tmp_path / "x").rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(tmp_path / "x").as_posix())
    tr = recorded_trajectory()
    Ts = reference_params().controller.sample_period_s
    outs = []
    for path in (shipped, rebuilt):
        inst = _instance(path, "build")
        try:
            outs.append([_step(inst, k, Ts, tr.meas[k], tr.ref[k]) for k in range(50)])
        finally:
            inst.close()
    names = ["valve_V", *[d.name for d in sg.DIAG]]
    assert_double_close(np.array(outs[1]), np.array(outs[0]), names)


def test_cli_fmu(tmp_path, capsys):
    import os
    import stat

    old = os.umask(0o027)
    try:
        assert main(["fmu", "--plant", "--out", str(tmp_path / "p.fmu"), "-q"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "p.fmu").stat().st_mode) == 0o640  # the umask's, not 0600
    out = capsys.readouterr().out
    assert "plant, FMI 2.0 co-simulation" in out and "fmpy validation: no problems" in out
    assert main(["fmu", "--out", str(tmp_path / "p.zip"), "-q"]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "p.zip").exists()


def test_adaptive_plant_state_restores_its_integrator(fmus):
    """The plant's adaptive integrator carries its step size and last right-hand side from
    doStep to doStep; an FMU state holds them: restored, the run repeats bit for bit."""
    Ts = reference_params().controller.sample_period_s
    inst = _instance(fmus[1], "plant")
    names = ["p_Pa", "z_m", "zdot_m_per_s", "u_spool_V"]
    u = 0.6 + 0.4 * np.sin(np.arange(40) * 0.3)  # across the dead zone's upper edge
    try:

        def run(k0, k1):
            out = []
            for k in range(k0, k1):
                inst.fmu.setReal(inst.refs(["valve_V"]), [float(u[k])])
                inst.fmu.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=Ts)
                out.append(inst.fmu.getReal(inst.refs(names)))
            return out

        run(0, 20)
        state = inst.fmu.getFMUstate()
        first = run(20, 40)
        inst.fmu.setFMUstate(state)
        assert run(20, 40) == first
        inst.fmu.freeFMUstate(state)
    finally:
        inst.close()


def test_fmu_exposes_the_governed_reference_and_ref_limited(fmus):
    """A 60 mm step on ref.* (a jump the rig cannot make): the FMU's ref_limited is the status
    bit REF_LIMITED, and ref_used.* is the reference the Python reference's law followed
    (position, velocity, acceleration; the jerk as the change of the acceleration), sample for
    sample; before the step and once it has been joined, ref_used.* is ref.*."""
    p = reference_params()
    Ts = p.controller.sample_period_s
    rc = ReferenceController(p)
    n, k_step = 700, 50
    ref = np.zeros((n, 4))
    ref[:, 0] = np.where(np.arange(n) < k_step, 0.15, 0.21)
    meas = np.array([0.15, 3.1e5])
    inst = _instance(fmus[0], "gov")
    try:
        st = rc.init_state(meas, ref[0])
        bit = sg.status_bit("REF_LIMITED")
        limited = []
        n_law, p_pred = len(sg.STATE), sg.index(sg.STATE, "p_pred_Pa")
        for k in range(n):
            if k:
                # the reading of a rig that follows the governed reference (the last governed
                # position, the law's predicted pressure): the supervision stays quiet
                meas = np.array([st[n_law], st[p_pred]])
            res = rc.step(st, meas, ref[k])
            assert not res.status & sg.SUPERVISION_MASK, k
            a_before, st = st[len(sg.STATE) + 2], res.state
            _step(inst, k, Ts, meas, ref[k])
            lim = inst.fmu.getBoolean(inst.refs(["ref_limited"]))[0]
            used = inst.fmu.getReal(inst.refs(["ref_used." + s.name for s in sg.REF]))
            assert bool(lim) == bool(res.status & bit), k
            want = np.array(res.governed_ref, float)
            if lim:
                want[3] = (st[len(sg.STATE) + 2] - a_before) / Ts
            np.testing.assert_allclose(used, want, rtol=1e-9, atol=1e-12, err_msg=str(k))
            limited.append(bool(lim))
        assert not any(limited[:k_step]) and any(limited[k_step:]) and not limited[-1]
    finally:
        inst.close()


def test_coupled_fmus_start_up_from_a_braked_rig_then_move(fmus):
    """use_startup: the controller FMU runs pam_startup_step from a braked, vented rig (the
    plant FMU's brake input wired to its brake output), hands over, then its planner moves
    from the hand-over position to z_target_m.  The start-up samples equal the symbolic
    kernel's, step for step."""
    from pamgen.model import startup_signals as ss
    from pamgen.model.startup_kernels import build_startup_kernels
    from pamgen.model.truth.plant import equilibrium_state

    p = reference_params()
    Ts, n, z0, z1 = p.controller.sample_period_s, 5000, 0.12, 0.2
    x0 = equilibrium_state(p, z0)
    x0[0] = p.gas.ambient_pressure_Pa
    ctrl, plant = FmuInstance(fmus[0], "ctrl"), FmuInstance(fmus[1], "plant")
    names = ("p_Pa", "z_m", "zdot_m_per_s", "u_spool_V")
    rows = []
    try:
        ctrl.start(
            0.0,
            {"z_target_m": z1, "startup.brake_fitted": 1.0},
            {"use_planner": True, "use_startup": True},
        )
        plant.start(0.0, {f"x0.{k}": float(v) for k, v in zip(names, x0, strict=True)}, {})
        for k in range(n):
            zm, pm, z, v = plant.fmu.getReal(
                plant.refs(["z_meas_m", "p_meas_Pa", "z_m", "zdot_m_per_s"])
            )
            ctrl.fmu.setReal(ctrl.refs(["z_m", "p_Pa"]), [zm, pm])
            ctrl.fmu.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=Ts)
            (u,) = ctrl.fmu.getReal(ctrl.refs(["valve_V"]))
            st, ph = ctrl.fmu.getInteger(ctrl.refs(["startup.status", "startup.phase"]))
            (brake,) = ctrl.fmu.getBoolean(ctrl.refs(["brake"]))
            (z_ref,) = ctrl.fmu.getReal(ctrl.refs(["ref_used.z_m"]))
            rows.append((zm, pm, z, v, u, st, ph, brake, z_ref))
            plant.fmu.setReal(plant.refs(["valve_V"]), [u])
            plant.fmu.setBoolean(plant.refs(["brake"]), [brake])
            plant.fmu.doStep(currentCommunicationPoint=k * Ts, communicationStepSize=Ts)
    finally:
        ctrl.close()
        plant.close()
    a = np.array(rows, float)
    done = np.nonzero(a[:, 5].astype(int) & ss.status_bit("DONE"))[0]
    assert done.size, "no hand-over"
    k_ho = int(done[0])
    assert k_ho * Ts <= 10.0
    # the brake engaged at power-on, released by the probes before the hand-over, then off
    assert a[0, 7] == 1.0 and np.any(a[:k_ho, 7] == 0.0) and a[k_ho:, 7].max() == 0.0
    assert np.max(np.abs(a[: k_ho + 1, 3])) <= p.controller.range_return_speed_m_per_s
    # the planner starts at rest at the hand-over position and the controller tracks it
    assert abs(a[k_ho, 8] - a[k_ho, 2]) <= 20e-6
    assert np.max(np.abs(a[k_ho:, 2] - a[k_ho:, 8])) <= 2e-3
    assert abs(a[-1, 2] - z1) < 1e-4
    # the start-up's samples are the kernel's (CasADi), on the FMU's own measurements
    k = build_startup_kernels(p)
    prm, gains = np.asarray(flatten(p), float), ReferenceController(p).gains
    cfg = np.asarray(k.config(prm), float).ravel()
    cfg[0] = 1.0
    st = np.asarray(k.init(prm), float).ravel()
    for i in range(k_ho):
        res = k.update(prm, gains, cfg, st, a[i, :2])
        st, out = np.asarray(res[0], float).ravel(), np.asarray(res[1], float).ravel()
        assert out[0] == pytest.approx(a[i, 4], rel=1e-12, abs=1e-12), i
        assert int(float(res[2])) == int(a[i, 5]), i


def test_controller_fmu_exposes_the_supervision_bits_and_the_ack_input(fmus):
    """A pressure reading stuck 2 bar high while holding: the FMU's status shows P_FAULT with the
    safe reaction, latched, as the Python reference does (the valve command too, at every
    sample); an ack while the reading is still stuck is refused (ack_status: the hold band), an
    ack after the sensor recovers clears it (ack_status 0, no supervision bit)."""
    from pamgen.model.truth.plant import equilibrium_pressure

    p = reference_params()
    Ts = p.controller.sample_period_s
    rc = ReferenceController(p)
    z = 0.15
    ref = np.array([z, 0.0, 0.0, 0.0])
    p_hold = float(equilibrium_pressure(p, z))
    inst = _instance(fmus[0], "ack")
    st, _ = rc.start([z, p_hold], ref)

    def ints():
        return inst.fmu.getInteger(inst.refs(["status", "start_status", "ack_status"]))

    try:
        want = sg.status_bit("P_FAULT") | sg.status_bit("SAFE_STOP")
        for k in range(120):
            reading = p_hold if k < 20 else p_hold + 2e5
            u = _step(inst, k, Ts, [z, reading], ref)[0]
            res = rc.step(st, [z, reading], ref)
            st = res.state
            assert u == pytest.approx(res.voltage_V, abs=1e-9), k
        status, start, _ = ints()
        assert start == 0 and status & want == want and status == res.status
        inst.fmu.setInteger(inst.refs(["ack"]), [1])
        _step(inst, 120, Ts, [z, p_hold + 2e5], ref)
        status, _, ack = ints()
        assert ack == sg.start_bit("HOLD_BAND") and status & want == want
        inst.fmu.setInteger(inst.refs(["ack"]), [0])
        _step(inst, 121, Ts, [z, p_hold], ref)
        inst.fmu.setInteger(inst.refs(["ack"]), [1])
        _step(inst, 122, Ts, [z, p_hold], ref)
        status, _, ack = ints()
        assert ack == 0 and status & sg.SUPERVISION_MASK == 0
    finally:
        inst.close()
