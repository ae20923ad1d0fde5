"""The start-up's runtime C (codegen/runtime/startup_runtime.c), compiled and tested alone.

With stub kernels (tests/codegen/startup_stubs.c): ``pam_startup_step`` passes its state in
place, returns the kernel's status, and only in the sample of the hand-over calls
``pam_ctrl_init`` with a reference at rest at the hold position and then writes the kernel's
bumpless controller state; before it, the controller's state is not touched.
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
from tests.support.sil_support import GENERATED, ROOT

RUNTIME = Path(str(resources.files("pamgen.codegen.runtime").joinpath("startup_runtime.c")))
STUBS = ROOT / "tests" / "codegen" / "startup_stubs.c"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_startup_step_hands_over_through_ctrl_init_then_the_bumpless_state(precision, tmp_path):
    out = tmp_path / "libsu.so"
    compile_c([RUNTIME, STUBS], out, precision, include=[GENERATED])
    so = ctypes.CDLL(str(out))
    dt = np.float32 if precision == "float" else np.float64
    so.pam_startup_step.restype = ctypes.c_uint
    so.pam_startup_step.argtypes = [ctypes.c_void_p] * 7
    bufs = {
        "prm": np.zeros(4, dt),
        "gains": np.zeros(4, dt),
        "cfg": np.zeros(len(ss.CONFIG), dt),
        "state": np.zeros(len(ss.STATE), dt),
        "meas": np.array([0.1, 2e5], dt),
        "ctrl": np.full(len(sg.STATE), 7.0, dt),
        "out": np.zeros(len(ss.OUTPUT), dt),
    }

    def step() -> int:
        return int(so.pam_startup_step(*(b.ctypes.data for b in bufs.values())))

    assert step() == 2  # the kernel's status
    assert ctypes.c_int.in_dll(so, "stub_state_aliased").value == 1  # updated in place
    assert ctypes.c_int.in_dll(so, "stub_init_calls").value == 0
    assert np.all(bufs["ctrl"] == 7.0)  # untouched before the hand-over
    assert bufs["out"][sg.index(ss.OUTPUT, "valve_V")] == 0.25
    ctypes.c_int.in_dll(so, "stub_handover").value = 1
    assert step() == 3
    assert ctypes.c_int.in_dll(so, "stub_init_calls").value == 1
    ref = np.ctypeslib.as_array((ctypes.c_double * len(sg.REF)).in_dll(so, "stub_init_ref"))
    np.testing.assert_array_equal(ref, [0.125, 0.0, 0.0, 0.0])  # at rest at the hold position
    np.testing.assert_array_equal(bufs["ctrl"], 100.0 + np.arange(len(sg.STATE)))


def test_the_runtime_is_prefixed_and_its_signature_checked():
    body = runtime_source("startup_runtime.c", Naming("rig"), startup_runtime_specs(Naming("rig")))
    assert "pam_" not in body and "PAM_" not in body
    assert "unsigned int rig_startup_step(const rig_params_t *prm" in body
