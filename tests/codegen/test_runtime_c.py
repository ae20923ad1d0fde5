"""The hand-written runtime C (codegen/runtime/controller_runtime.c), compiled and tested alone.

The runtime file is built against the generated headers with stub kernels
(tests/codegen/runtime_stubs.c records what pam_ctrl_step passes and returns chosen values), so its
sequencing is checked independently of the symbolic kernels.  Generation-side: the prefix is
substituted at word starts only, and a runtime definition that differs from its spec is refused by
name.
"""

from __future__ import annotations

import ctypes
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c, header_macro
from pamgen.codegen.kernels import CArg, Naming, RuntimeFn
from pamgen.codegen.runtime_c import RuntimeSourceError, prefixed, runtime_source
from pamgen.codegen.runtime_specs import runtime_specs
from pamgen.model import signals as sg

ROOT = Path(__file__).resolve().parents[2]
GEN = ROOT / "generated"
RUNTIME = Path(str(resources.files("pamgen.codegen.runtime").joinpath("controller_runtime.c")))
STUBS = ROOT / "tests" / "codegen" / "runtime_stubs.c"


@pytest.fixture(scope="module", params=["double", "float"])
def lib(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"rt_{request.param}") / "librt.so"
    compile_c([RUNTIME, STUBS, GEN / "pam_params.c"], out, request.param, include=[GEN])
    so = ctypes.CDLL(str(out))
    real = ctypes.c_float if request.param == "float" else ctypes.c_double
    so.pam_ctrl_step.restype = ctypes.c_uint
    so.pam_ctrl_step.argtypes = [ctypes.c_void_p] * 6
    vp, ui = ctypes.c_void_p, ctypes.c_uint
    so.pam_ctrl_init.restype = so.pam_ctrl_ack.restype = ui
    so.pam_ctrl_init.argtypes = [vp, vp, vp, vp, ui, vp]
    so.pam_ctrl_ack.argtypes = [vp, vp, vp, vp, vp, ui]
    so.pam_equilibrium_pressure.restype = real
    so.pam_equilibrium_pressure.argtypes = [ctypes.c_void_p, real, real]
    return so, real, np.float32 if request.param == "float" else np.float64


def test_ctrl_step_sequences_update_output(lib):
    so, real, dt = lib
    state = np.arange(len(sg.CONTROLLER_STATE), dtype=dt)
    state[sg.index(sg.STATE, "sup_mode")] = 0.0  # tracking
    meas = np.array([0.1, 3e5], dtype=dt)
    ref = np.zeros(len(sg.REF), dtype=dt)
    out = np.zeros(1 + len(sg.DIAG), dtype=dt)
    prm, gains = np.zeros(4, dtype=dt), np.zeros(4, dtype=dt)
    ctypes.c_double.in_dll(so, "stub_update_status").value = 6.0
    ctypes.c_int.in_dll(so, "stub_calls").value = 0
    ctypes.c_int.in_dll(so, "stub_gov_init_calls").value = 0
    ctypes.c_int.in_dll(so, "stub_flow_calls").value = 0
    status = so.pam_ctrl_step(
        prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
        ref.ctypes.data, out.ctypes.data,
    )  # fmt: skip
    # the stub governor: in-place state, the reference moved by 0.125 m, status REF_LIMITED;
    # the stub update: in-place state (state_next == state), e_V 1.25, status 6, direct 0,
    # u_direct 9; the stub output: valve = e_V + u_direct, status + 1
    assert ctypes.c_int.in_dll(so, "stub_gov_state_aliased").value == 1
    assert ctypes.c_int.in_dll(so, "stub_state_aliased").value == 1
    assert ctypes.c_double.in_dll(so, "stub_update_ref_z").value == 0.125  # the governed one
    assert status == 7 + sg.status_bit("REF_LIMITED")
    assert out[0] == 1.25 + 9.0  # the update's e_V reaches the output as it is
    assert ctypes.c_int.in_dll(so, "stub_calls").value == 3
    assert ctypes.c_int.in_dll(so, "stub_gov_init_calls").value == 0  # tracking: no restart
    # the stub valve flow (p + 0.5, -0.25), computed once and read by the governor and the law
    assert ctypes.c_int.in_dll(so, "stub_flow_calls").value == 1
    for reader in ("stub_gov_flow", "stub_update_flow"):
        assert ctypes.c_double.in_dll(so, reader).value == meas[1] + 0.25


def test_ctrl_step_takes_the_governor_s_outputs_idle_or_at_rest_from_their_own_tests(lib):
    """The governor's idle test runs every tracking sample: where it holds, the caller's sample
    is the governed one, the state is kept and no other governor kernel runs.  Else its test at
    rest runs: where that holds, the at-rest kernel (in place) gives the governed reference and
    no governor status; where neither does, the step runs and the at-rest kernel does not."""
    so, real, dt = lib
    prm, gains = np.zeros(4, dtype=dt), np.zeros(4, dtype=dt)
    meas = np.array([0.1, 3e5], dtype=dt)
    ref = np.array([0.375, 0.0, 0.0, 0.0], dtype=dt)
    cases = (
        # idle, rest, governed z, governor status, calls of the test at rest, at rest, step
        (1.0, 1.0, 0.375, 0, 0, 0, 0),
        (0.0, 1.0, 0.875, 0, 1, 1, 0),
        (0.0, 0.0, 0.5, 32768, 1, 0, 1),
    )
    for idle, rest, ref_z, gov_bits, rests, at_rests, steps in cases:
        state = np.arange(len(sg.CONTROLLER_STATE), dtype=dt)
        state[sg.index(sg.STATE, "sup_mode")] = 0.0  # tracking
        before = state.copy()
        out = np.zeros(1 + len(sg.DIAG), dtype=dt)
        ctypes.c_double.in_dll(so, "stub_gov_idle").value = idle
        ctypes.c_double.in_dll(so, "stub_gov_rest").value = rest
        ctypes.c_double.in_dll(so, "stub_update_status").value = 6.0
        counters = ("stub_calls", "stub_idle_calls", "stub_rest_calls", "stub_at_rest_calls")
        for counter in counters:
            ctypes.c_int.in_dll(so, counter).value = 0
        status = so.pam_ctrl_step(
            prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
            ref.ctypes.data, out.ctypes.data,
        )  # fmt: skip
        assert ctypes.c_int.in_dll(so, "stub_idle_calls").value == 1
        assert ctypes.c_int.in_dll(so, "stub_rest_calls").value == rests
        assert ctypes.c_int.in_dll(so, "stub_at_rest_calls").value == at_rests
        assert ctypes.c_int.in_dll(so, "stub_calls").value == 2 + steps  # + update, output
        assert ctypes.c_double.in_dll(so, "stub_update_ref_z").value == ref_z
        assert status == 7 + gov_bits
        gov = slice(len(sg.STATE), None)
        i_fit = sg.index(sg.CONTROLLER_STATE, "fit_time_s")
        if at_rests:  # the at-rest kernel updated the caller's state in place
            assert ctypes.c_int.in_dll(so, "stub_at_rest_aliased").value == 1
            assert state[i_fit] == i_fit + 0.25
        else:  # idle: the governor's state kept; the stub step writes none of it
            assert np.array_equal(state[gov], before[gov])
    ctypes.c_double.in_dll(so, "stub_gov_idle").value = 0.0
    ctypes.c_double.in_dll(so, "stub_gov_rest").value = 0.0


def test_ctrl_step_not_started_runs_no_kernel_and_holds_the_safe_voltage(lib):
    """sup_mode 3 (a start that pam_ctrl_init refused): no kernel runs, the valve's flow
    included; the safe voltage is commanded and kept as the last command, with SAFE_STOP and
    BRAKE_REQUEST (and the latched fault bits)."""
    from pamgen.model.parameters import runtime_fields

    so, real, dt = lib
    names = [f.c_name for f in runtime_fields()]
    prm = np.zeros(len(names), dtype=dt)
    prm[names.index("valve_safe_voltage_V")] = 0.375
    state = np.zeros(len(sg.CONTROLLER_STATE), dtype=dt)
    state[sg.index(sg.STATE, "sup_mode")] = 3.0
    state[sg.index(sg.STATE, "p_fault")] = 1.0
    meas, ref = np.array([0.1, 3e5], dtype=dt), np.zeros(len(sg.REF), dtype=dt)
    out, gains = np.zeros(1 + len(sg.DIAG), dtype=dt), np.zeros(4, dtype=dt)
    for counter in ("stub_calls", "stub_flow_calls", "stub_gov_init_calls"):
        ctypes.c_int.in_dll(so, counter).value = 0
    status = so.pam_ctrl_step(
        prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
        ref.ctypes.data, out.ctypes.data,
    )  # fmt: skip
    for counter in ("stub_calls", "stub_flow_calls", "stub_gov_init_calls"):
        assert ctypes.c_int.in_dll(so, counter).value == 0, counter
    bits = ("SAFE_STOP", "BRAKE_REQUEST", "P_FAULT")
    assert status == sum(sg.status_bit(b) for b in bits)
    assert out[0] == dt(0.375) and state[sg.index(sg.STATE, "u_cmd_V")] == dt(0.375)
    assert not np.any(out[1:])


@pytest.mark.parametrize("mode", [1.0, 2.0])
def test_ctrl_step_during_a_safe_stop_rests_the_governor_at_the_stop_reference(lib, mode):
    """sup_mode 1 (stop) or 2 (hold): the governor's state restarts at rest at the stop's
    reference (z_ref_prev_m, derivatives 0), its step does not run, and the law gets that rest
    as the governed reference (no REF_LIMITED, which only the governor's step reports); a
    non-finite caller's sample is passed on instead, as the governor passes one."""
    so, real, dt = lib
    state = np.zeros(len(sg.CONTROLLER_STATE), dtype=dt)
    state[sg.index(sg.STATE, "sup_mode")] = mode
    state[sg.index(sg.STATE, "z_ref_prev_m")] = 0.25
    meas = np.array([0.1, 3e5], dtype=dt)
    ref = np.zeros(len(sg.REF), dtype=dt)
    out = np.zeros(1 + len(sg.DIAG), dtype=dt)
    prm, gains = np.zeros(4, dtype=dt), np.zeros(4, dtype=dt)
    safe = sg.status_bit("SAFE_STOP")
    ctypes.c_int.in_dll(so, "stub_gov_init_calls").value = 0
    for law_status, want in ((6.0, 7), (float(safe), safe + 1)):
        ctypes.c_int.in_dll(so, "stub_calls").value = 0
        ctypes.c_int.in_dll(so, "stub_flow_calls").value = 0
        ctypes.c_double.in_dll(so, "stub_update_flow").value = 0.0
        ctypes.c_double.in_dll(so, "stub_update_status").value = law_status
        ctypes.c_double.in_dll(so, "stub_update_ref_z").value = -1.0
        status = so.pam_ctrl_step(
            prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
            ref.ctypes.data, out.ctypes.data,
        )  # fmt: skip
        assert status == want
        assert ctypes.c_int.in_dll(so, "stub_calls").value == 2  # the update and the output
        # the law still gets the valve's flow at the measured pressure
        assert ctypes.c_int.in_dll(so, "stub_flow_calls").value == 1
        assert ctypes.c_double.in_dll(so, "stub_update_flow").value == meas[1] + 0.25
        # the stub init stores the rest's position plus its derivatives: 0.25 m
        assert ctypes.c_double.in_dll(so, "stub_update_ref_z").value == 0.25
    assert ctypes.c_int.in_dll(so, "stub_gov_init_calls").value == 2
    assert ctypes.c_double.in_dll(so, "stub_gov_init_ref_z").value == 0.25
    assert state[len(sg.STATE) + sg.index(sg.GOVERNOR_STATE, "z_gov_m")] == dt(0.25)
    for bad in (np.nan, np.inf, -np.inf):
        ref[2] = bad
        so.pam_ctrl_step(
            prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
            ref.ctypes.data, out.ctypes.data,
        )  # fmt: skip
        assert ctypes.c_double.in_dll(so, "stub_update_ref_z").value == 0.0  # the caller's


def test_init_and_ack_pass_braked_as_0_or_1_and_return_the_kernel_status(lib):
    """pam_ctrl_init/pam_ctrl_ack turn any non-zero braked into 1 for the kernel, return its
    status as unsigned int, and the ack updates the state in place."""
    so, real, dt = lib
    state = np.zeros(len(sg.CONTROLLER_STATE), dtype=dt)
    meas = np.array([0.125, 3e5], dtype=dt)
    ref = np.zeros(len(sg.REF), dtype=dt)
    prm, gains = np.zeros(4, dtype=dt), np.zeros(4, dtype=dt)
    for braked, want in ((0, 2), (1, 3), (7, 3)):
        got = so.pam_ctrl_init(
            prm.ctypes.data, gains.ctypes.data, meas.ctypes.data, ref.ctypes.data,
            braked, state.ctypes.data,
        )  # fmt: skip
        assert got == want
        assert state[sg.index(sg.STATE, "z_err_hat_m")] == dt(0.125)
        got = so.pam_ctrl_ack(
            prm.ctypes.data, gains.ctypes.data, state.ctypes.data, meas.ctypes.data,
            ref.ctypes.data, braked,
        )  # fmt: skip
        assert got == want + 2
        assert ctypes.c_int.in_dll(so, "stub_ack_aliased").value == 1


def test_equilibrium_pressure_returns_the_kernel_output(lib):
    so, _, _ = lib
    prm = np.zeros(4)
    # the stub kernel returns z_m * 1000 + mass_kg
    assert so.pam_equilibrium_pressure(prm.ctypes.data, 0.25, 3.0) == pytest.approx(253.0)


def test_prefix_is_substituted_at_word_starts_only():
    nm = Naming("rig")
    text = "pam_real x = PAM_R(1.0); spam_eggs(); SPAM_X; pam_ctrl_step();"
    assert prefixed(text, nm) == "rig_real x = RIG_R(1.0); spam_eggs(); SPAM_X; rig_ctrl_step();"
    body = runtime_source("controller_runtime.c", nm, runtime_specs(nm))
    assert "pam_" not in body and "PAM_" not in body
    assert "unsigned int rig_ctrl_step(const rig_params_t *prm" in body


def test_a_runtime_definition_other_than_its_spec_is_refused_by_name():
    nm = Naming("pam")
    wrong = RuntimeFn(
        "equilibrium_pressure",
        "pam_real",
        [("in", CArg("const pam_params_t *prm", "prm", [])), ("in", CArg("float z_m", "z_m", []))],
        "",
    )
    with pytest.raises(
        RuntimeSourceError,
        match=r"equilibrium_pressure must be defined as .*float z_m.*found .*pam_real z_m",
    ):
        runtime_source("controller_runtime.c", nm, {"equilibrium_pressure": wrong})


ENV_RUNTIME = Path(str(resources.files("pamgen.codegen.runtime").joinpath("envelope_runtime.c")))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_traj_check_runtime_alone_against_a_hand_computed_slowdown(precision, tmp_path):
    """envelope_runtime.c with the generated planner and a stub margin (|zdot| speed / v_lim -
    1): a plan whose peak speed V exceeds v_lim fits when slowed by V / v_lim, which the check
    finds by its bisection to 2^-PAM_TRAJ_CHECK_STEPS; within v_lim it fits as planned."""
    out = tmp_path / "libenv.so"
    compile_c([ENV_RUNTIME, ROOT / "tests" / "codegen" / "envelope_stubs.c", GEN / "pam_traj.c"],
    out,
              precision, include=[GEN])  # fmt: skip
    so = ctypes.CDLL(str(out))
    dt = np.float32 if precision == "float" else np.float64
    real = ctypes.c_float if precision == "float" else ctypes.c_double
    so.pam_traj_plan.argtypes = [real] * 5 + [ctypes.c_void_p]
    so.pam_traj_check.argtypes = [ctypes.c_void_p] * 3
    n_plan = header_macro(GEN / "pam_traj.h", "PAM_N_PLAN")
    steps = header_macro(GEN / "pam_envelope.h", "PAM_TRAJ_CHECK_STEPS")
    plan = np.zeros(n_plan, dtype=dt)
    res = np.zeros(3, dtype=dt)
    so.pam_traj_plan(0.05, 0.30, 0.2, 0.5, 5.0, plan.ctypes.data)  # cruise at 0.2 m/s
    limit = ctypes.c_double.in_dll(so, "stub_v_limit")
    for v_lim in (0.25, 0.2 * 1.001, 0.15, 0.08, 0.031):
        limit.value = v_lim
        code = so.pam_traj_check(None, plan.ctypes.data, res.ctypes.data)
        if v_lim >= 0.2:
            assert code == 0 and res[0] == 1.0  # FITS, as planned
            assert res[1] == pytest.approx(
                0.2 / v_lim - 1.0, abs=1e-6 if dt is np.float64 else 1e-5
            )
        else:
            assert code == 1  # SLOWER
            want = 0.2 / v_lim
            # the bisected factor 1/slowdown lies within one final step of the exact v_lim/0.2
            assert abs(1.0 / res[0] - 1.0 / want) <= 2.0**-steps + 1e-6
    plan[:] = 0.0  # not valid
    assert so.pam_traj_check(None, plan.ctypes.data, res.ctypes.data) == 3  # INVALID


GAINS_RUNTIME = Path(str(resources.files("pamgen.codegen.runtime").joinpath("gains_runtime.c")))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_gains_compute_runtime_alone_sets_the_bit_of_each_unusable_gain(precision, tmp_path):
    """gains_runtime.c with stub kernels: a NaN, an infinite, a subnormal or (in float) a
    beyond-FLT_MAX gain at any flat index sets exactly the bit of its block (model.gains
    GAIN_FIELDS order, GAIN_STATUS_BITS), 0 and normal values none; design_ok = 0 sets
    BAD_DESIGN; the derived constants are computed every time."""
    from pamgen.model.gains import GAIN_FIELDS, GAIN_STATUS_BITS

    out = tmp_path / "libgains.so"
    compile_c(
        [GAINS_RUNTIME, ROOT / "tests" / "codegen" / "gains_stubs.c"], out, precision, include=[GEN]
    )
    so = ctypes.CDLL(str(out))
    so.pam_gains_compute.restype = ctypes.c_uint
    so.pam_gains_compute.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    bits = {name: bit for name, bit, _ in GAIN_STATUS_BITS}
    block = [f"BAD_{g.name.upper()}" for g in GAIN_FIELDS for _ in range(g.length)]
    buf = np.zeros(4096)
    idx, val = (
        ctypes.c_int.in_dll(so, "stub_bad_index"),
        ctypes.c_double.in_dll(so, "stub_bad_value"),
    )
    tiny = 1e-310 if precision == "double" else 1e-40
    bad = [float("nan"), float("inf"), -float("inf"), tiny]
    if precision == "float":
        bad.append(1e39)
    rng = np.random.default_rng(1818)
    for i in range(len(block)):
        idx.value = i
        val.value = float(rng.choice(bad))
        assert so.pam_gains_compute(None, buf.ctypes.data) == bits[block[i]], (i, val.value)
        for good in (0.0, -3.5e-7, 2.0e20):
            val.value = good
            assert so.pam_gains_compute(None, buf.ctypes.data) == 0, (i, good)
    idx.value = -1
    ctypes.c_double.in_dll(so, "stub_design_ok").value = 0.0
    assert so.pam_gains_compute(None, buf.ctypes.data) == bits["BAD_DESIGN"]
    assert ctypes.c_int.in_dll(so, "stub_derive_calls").value == 1 + 4 * len(block)
