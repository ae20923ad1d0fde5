"""SIL of the start-up: ``pam_kernel_startup_update`` against its symbolic function.

The points are the inputs of real start-ups of the three classes, driven by the symbolic kernel
against the independent plant, plus disturbed ones (verify/startup.py); every phase of the
state machine must occur among them and each class must hand over, so the comparison covers
every branch; then C and CasADi agree: in double bit for bit, in float within the derived
tolerance on the points whose decisions input rounding does not flip.
"""

from __future__ import annotations

import pytest

from pamgen.model import startup_signals as ss
from pamgen.verify.golden import Oracle
from pamgen.verify.startup import check_startup_update
from tests.support.sil_support import PRECISIONS, c_controller, reference_params


@pytest.fixture(scope="module")
def oracle():
    return Oracle(reference_params())


@pytest.mark.parametrize("precision", PRECISIONS)
def test_startup_kernel_c_equals_symbolic(oracle, precision):
    res = check_startup_update(c_controller(precision), oracle, precision)
    assert res.passed, res.message
    p = res.properties
    assert p["phases_reached"] == len(ss.PHASES), p
    assert p["handovers"] >= 3, p  # one per class of start
    assert p["points"] > 3000, p
    if precision == "double":
        assert p["outputs.max_abs_err"] == 0.0, p
    else:
        assert p["decision_flips_from_input_rounding"] <= 0.001 * p["points"], p
        assert p["outputs.max_err_over_tol"] <= 1.0, p
