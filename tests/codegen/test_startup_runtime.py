"""The start-up's runtime C (codegen/runtime/startup_runtime.c), compiled and tested alone.

With stub kernels (tests/codegen/startup_stubs.c): ``pam_startup_step`` passes its state in
place, returns the kernel's status, and only in the sample of the hand-over calls
``pam_ctrl_init`` unbraked with a reference at rest at the hold position and then writes the
kernel's bumpless controller state; before it, the controller's state is not touched.  A
refusal of ``pam_ctrl_init`` stops the sequence (FAULT_REFUSED, the safe voltage, the brake of a
fitted rig) and keeps init's not-started state.
"""

from __future__ import annotations

import ctypes
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c
from pamgen.codegen.kernels import Naming
from pamgen.codegen.runtime_c import runtime_source
from pamgen.codegen.startup_specs import startup_runtime_specs
from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.parameters import flatten
from tests.support.sil_support import GENERATED, ROOT, reference_params

RUNTIME = Path(str(resources.files("pamgen.codegen.runtime").joinpath("startup_runtime.c")))
STUBS = ROOT / "tests" / "codegen" / "startup_stubs.c"


def _runtime(precision, tmp_path):
    out = tmp_path / "libsu.so"
    compile_c([RUNTIME, STUBS], out, precision, include=[GENERATED])
    so = ctypes.CDLL(str(out))
    dt = np.float32 if precision == "float" else np.float64
    so.pam_startup_step.restype = ctypes.c_uint
    so.pam_startup_step.argtypes = [ctypes.c_void_p] * 7
    bufs = {
        "prm": np.asarray(flatten(reference_params()), dt),
        "gains": np.zeros(4, dt),
        "cfg": np.zeros(len(ss.CONFIG), dt),
        "state": np.zeros(len(ss.STATE), dt),
        "meas": np.array([0.1, 2e5], dt),
        "ctrl": np.full(len(sg.CONTROLLER_STATE), 7.0, dt),
        "out": np.zeros(len(ss.OUTPUT), dt),
    }

    def step() -> int:
        return int(so.pam_startup_step(*(b.ctypes.data for b in bufs.values())))

    return so, bufs, step


@pytest.mark.parametrize("precision", ["double", "float"])
def test_startup_step_hands_over_through_ctrl_init_then_the_bumpless_state(precision, tmp_path):
    so, bufs, step = _runtime(precision, tmp_path)
    assert step() == 2  # the kernel's status
    assert ctypes.c_int.in_dll(so, "stub_state_aliased").value == 1  # updated in place
    assert ctypes.c_int.in_dll(so, "stub_init_calls").value == 0
    assert np.all(bufs["ctrl"] == 7.0)  # untouched before the hand-over
    assert bufs["out"][sg.index(ss.OUTPUT, "valve_V")] == 0.25
    ctypes.c_int.in_dll(so, "stub_handover").value = 1
    assert step() == 3
    assert ctypes.c_int.in_dll(so, "stub_init_calls").value == 1
    assert ctypes.c_uint.in_dll(so, "stub_init_braked").value == 0  # handed over unbraked
    ref = np.ctypeslib.as_array((ctypes.c_double * len(sg.REF)).in_dll(so, "stub_init_ref"))
    np.testing.assert_array_equal(ref, [0.125, 0.0, 0.0, 0.0])  # at rest at the hold position
    # the law's part is the kernel's bumpless state, the governor's its init at the same hold
    assert ctypes.c_int.in_dll(so, "stub_gov_init_calls").value == 1
    gov_ref = np.ctypeslib.as_array((ctypes.c_double * len(sg.REF)).in_dll(so, "stub_gov_init_ref"))
    np.testing.assert_array_equal(gov_ref, [0.125, 0.0, 0.0, 0.0])
    n_law, n_gov = len(sg.STATE), len(sg.GOVERNOR_STATE)
    np.testing.assert_array_equal(bufs["ctrl"][:n_law], 100.0 + np.arange(n_law))
    np.testing.assert_array_equal(bufs["ctrl"][n_law:], 200.0 + np.arange(n_gov))


@pytest.mark.parametrize("brake_fitted", [0.0, 1.0])
def test_a_refused_hand_over_stops_the_sequence_and_keeps_the_not_started_state(
    brake_fitted, tmp_path
):
    so, bufs, step = _runtime("double", tmp_path)
    bufs["cfg"][sg.index(ss.CONFIG, "brake_fitted")] = brake_fitted
    ctypes.c_int.in_dll(so, "stub_handover").value = 1
    ctypes.c_uint.in_dll(so, "stub_init_refuse").value = sg.start_bit("HOLD_BAND")
    status = step()
    engaged = ss.status_bit("BRAKE_ENGAGED") if brake_fitted else 0
    assert status == ss.status_bit("FAULT_REFUSED") | engaged  # no DONE
    assert status & ss.FAULT_MASK
    np.testing.assert_array_equal(bufs["ctrl"], -1.0)  # init's state, not the bumpless one
    assert ctypes.c_int.in_dll(so, "stub_gov_init_calls").value == 0
    out, st = bufs["out"], bufs["state"]
    assert out[sg.index(ss.OUTPUT, "valve_V")] == reference_params().valve.safe_voltage_V
    assert out[sg.index(ss.OUTPUT, "brake")] == brake_fitted
    assert out[sg.index(ss.OUTPUT, "phase")] == ss.phase("FAULT")
    assert st[sg.index(ss.STATE, "phase")] == ss.phase("FAULT")
    assert st[sg.index(ss.STATE, "faults")] == ss.status_bit("FAULT_REFUSED")


def test_the_runtime_is_prefixed_and_its_signature_checked():
    body = runtime_source("startup_runtime.c", Naming("rig"), startup_runtime_specs(Naming("rig")))
    assert "pam_" not in body and "PAM_" not in body
    assert "unsigned int rig_startup_step(const rig_params_t *prm" in body
