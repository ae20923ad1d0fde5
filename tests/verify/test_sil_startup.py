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


@pytest.mark.parametrize("precision", PRECISIONS)
def test_start_ok_is_pam_ctrl_init_s_refusal_in_c(precision):
    """``pam_startup_start_ok`` is 1 exactly when ``pam_ctrl_init`` (a reference at rest) starts:
    the generated C of both, on drawn readings around the hold pressure of the parameter file's
    own formula (|(p - p0) A(z) - m g| <= hold_band m g), invalid readings, braked and not."""
    import ctypes

    import numpy as np

    from pamgen.model.parameters import flatten
    from tests.support.sil_support import reference_controller

    P = reference_params()
    cc = c_controller(precision)
    f = cc.lib.pam_startup_start_ok
    f.restype, f.argtypes = None, [ctypes.c_void_p] * 2 + [cc.real, ctypes.c_void_p]
    prm = cc.buf(flatten(P))
    gains = reference_controller().gains
    g, ld, c = P.gas, P.load, P.controller
    weight = ld.mass_kg * ld.gravity_m_per_s2
    rng = np.random.default_rng(3007)
    n_in = n_out = 0
    points = [(np.nan, 2e5), (0.1, np.nan), (0.1, 0.0), (0.1, 1.01e6), (1e3, 2e5), (0.1, np.inf)]
    for _ in range(1500):
        z = float(rng.uniform(c.z_min_m, c.z_max_m))
        area = sum(ci * z**i for i, ci in enumerate(P.muscle.area_coeffs))
        p_eq = g.ambient_pressure_Pa + weight / area
        points.append(
            (z, float(p_eq + rng.uniform(-2.0, 2.0) * P.supervision.hold_band * weight / area))
        )
    for z, p in points:
        for braked in (0, 1):
            ok = cc.buf(1)
            f(prm.ctypes.data, cc.buf([z, p]).ctypes.data, braked, ok.ctypes.data)
            ref = [min(max(z, c.z_min_m), c.z_max_m) if np.isfinite(z) else c.z_min_m, 0, 0, 0]
            _, bits = cc.start(prm, gains, [z, p], ref, bool(braked))
            assert (float(ok[0]) == 1.0) == (bits == 0), (z, p, braked, bits)
            if not braked:
                n_in, n_out = n_in + (bits == 0), n_out + (bits != 0)
    assert n_in > 400 and n_out > 400
