"""The float build's gains, computed in single precision: the interpreter against the C float build.

:mod:`pamgen.model.float_build` evaluates the gain graph instruction by instruction in float32;
the evidence that this is what the float build computes is the float build itself: the
checked-in ``generated/`` compiled with ``-DPAM_USE_FLOAT`` and its ``pam_kernel_gains`` called
on the same (perturbed) parameters.  The loader refuses every set whose float gains the C
computes non-finite.
"""

from __future__ import annotations

import copy
import ctypes
import math
import warnings

import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c
from pamgen.core.resources import cache_dir
from pamgen.model.float_build import FLOAT_REL_TOL, compare, evaluate
from pamgen.model.float_checks import float_gain_violations, float_violations, gain_names
from pamgen.model.gains import gains_function
from pamgen.model.param_io import ParameterError, load_params, params_from_dict
from pamgen.model.parameters import flatten
from tests.support.hostile_params import REFERENCE, REPO, reference_data

N_GAINS = 25


@pytest.fixture(scope="module")
def float_gains_lib():
    """``pam_kernel_gains`` of the checked-in generated C, built in float."""
    gen = REPO / "generated"
    srcs = sorted(gen.glob("*.c"))
    out = cache_dir("test_float_build") / "libpam_float_gains.so"
    lib = ctypes.CDLL(str(compile_c(srcs, out, "float", include=[gen])))
    lib.pam_kernel_gains.restype = None
    return lib


def _c_float_gains(lib, prm: list[float]) -> np.ndarray:
    p = np.asarray(prm, np.float32)
    g = np.zeros(N_GAINS + 64, np.float32)  # the gains, then derived[] (not written)
    ok = np.zeros(1, np.float32)
    lib.pam_kernel_gains(
        p.ctypes.data_as(ctypes.c_void_p),
        g.ctypes.data_as(ctypes.c_void_p),
        ok.ctypes.data_as(ctypes.c_void_p),
    )
    return g[:N_GAINS].astype(float)


def _perturbed(rng: np.random.Generator) -> list[float]:
    ref = load_params(REFERENCE)
    eta = 1.0 + 10.0 ** rng.uniform(-8.5, -0.3)
    chi = min(1.0 + rng.uniform(0, 1) * (eta - 1.0), eta)
    p = ref.replace(
        gas__heat_capacity_ratio=eta,
        gas__polytropic_exponent=chi,
        load__mass_kg=float(rng.uniform(20, 90)),
        controller__sample_period_s=float(10.0 ** rng.uniform(-4, -2.5)),
    )
    return flatten(p)


def test_interpreter_in_double_is_casadi_bit_for_bit():
    fn = gains_function()
    rng = np.random.default_rng(1)
    for _ in range(10):
        x = np.asarray(_perturbed(rng))
        mine = evaluate(fn, [x], np.float64)[0].ravel()
        assert np.array_equal(mine, np.asarray(fn(x), float).ravel())


def test_interpreter_in_float_is_the_c_float_build(float_gains_lib):
    """Same finiteness, and finite gains within float rounding of the C build's."""
    fn = gains_function()
    rng = np.random.default_rng(2)
    n_bad = 0
    for _ in range(40):
        prm = _perturbed(rng)
        mine = evaluate(fn, [np.asarray(prm)], np.float32)[0].ravel().astype(float)
        c = _c_float_gains(float_gains_lib, prm)
        assert np.array_equal(np.isfinite(mine), np.isfinite(c)), (prm[4], mine, c)
        fin = np.isfinite(c)
        assert np.allclose(mine[fin], c[fin], rtol=2e-4, atol=0.0), prm[4]
        n_bad += int(not fin.all())
    assert n_bad > 0  # the draws reach the heat-capacity ratios the float build cannot use


@pytest.mark.parametrize("eta_minus_1", [5e-8, 2e-8, 1e-7, 2.5e-7, 4e-7, 1e-6, 3e-6, 1e-4])
def test_loader_refuses_iff_the_c_float_build_gets_a_gain_wrong(float_gains_lib, eta_minus_1):
    """eta - 1 near float resolution: the C float build's gains decide, not the formula."""
    d = copy.deepcopy(reference_data())
    d["gas"]["heat_capacity_ratio"] = 1.0 + eta_minus_1
    d["gas"]["polytropic_exponent"] = 1.0
    ref = load_params(REFERENCE)
    p = ref.replace(gas__heat_capacity_ratio=1.0 + eta_minus_1, gas__polytropic_exponent=1.0)
    dbl = np.asarray(gains_function()(flatten(p)), float).ravel()
    c = _c_float_gains(float_gains_lib, flatten(p))
    with np.errstate(all="ignore"):
        off = np.abs(c - dbl) > FLOAT_REL_TOL * np.abs(dbl)
    bad = ~np.isfinite(c) | off
    margin = np.abs(np.abs(c - dbl) / np.abs(dbl) / FLOAT_REL_TOL - 1.0)
    if np.isfinite(c).all() and np.min(margin) < 0.05:
        pytest.skip("on the tolerance's edge: float rounding decides")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if not bad.any():
            params_from_dict(d)
            return
        with pytest.raises(ParameterError) as ei:
            params_from_dict(d)
    keys = {v.key for v in ei.value.violations}
    names = [f"gains.{n}" for n in gain_names()]
    assert keys == {names[i] for i in np.flatnonzero(bad)}
    assert all("gas.heat_capacity_ratio" in v.rule for v in ei.value.violations)


def test_reference_and_random_valid_sets_pass_the_float_check(ref_params, random_params):
    for p in (ref_params, random_params):
        assert float_gain_violations(p) == []
        problems = compare(gains_function(), [np.asarray(flatten(p))])
        assert problems == []


def test_float_violation_names_output_and_dependencies():
    fn = gains_function()
    ref = load_params(REFERENCE)
    bad = ref.replace(gas__heat_capacity_ratio=1.0 + 5e-8, gas__polytropic_exponent=1.0)
    names = [f"g{i}" for i in range(fn.nnz_out(0))]
    out = float_violations(fn, [flatten(bad)], names)
    assert len(out) == 3  # the figure: 3 of 25 gains non-finite in the float build
    assert all("not finite" in v.rule and "gas.heat_capacity_ratio" in v.rule for v in out)
    assert all(math.isfinite(float(v.rule.rsplit("double ", 1)[1].rstrip(")"))) for v in out)
