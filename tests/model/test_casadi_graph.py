"""The reciprocal rewrite (pamgen.model.casadi_graph) against numpy's IEEE arithmetic.

Evidence: numpy's own division and reciprocal on the same doubles, and the kernels' graphs
read instruction by instruction (no per-sample division by a parameter-only value is left).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pamgen.model.casadi_graph import divisions_as_products, reciprocal
from pamgen.model.controller_kernels import build_kernels
from pamgen.model.governor_kernels import build_governor
from tests.conftest import DRAW_SPECS, draw_params
from tests.support.graph_checks import divisions_by_fixed

EPS = np.finfo(float).eps


def test_reciprocal_is_one_over_b_for_every_b():
    b = ca.SX.sym("b")
    f = ca.Function("r", [b], [reciprocal(b)])
    rng = np.random.default_rng(7)
    values = [0.0, -0.0, np.inf, -np.inf, 5e-324, -1e-310, 1e308, -3.0, 0.0625, np.nan]
    values += list(rng.standard_normal(50) * 10.0 ** rng.integers(-30, 30, 50))
    with np.errstate(divide="ignore", over="ignore"):
        for v in values:
            got, want = float(f(v)), np.float64(1.0) / np.float64(v)
            if np.isnan(want):
                assert np.isnan(got), v
            else:
                assert got == want and np.signbit(got) == np.signbit(want), v


def _division_graph():
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    b, c = ca.SX.sym("b"), ca.SX.sym("c")
    outs = [
        x / b,  # rewritten
        (x * y + 1.0) / (b * c),  # rewritten: the divisor is a product of fixed inputs
        b / c,  # fixed only: kept (it is a derived constant as a whole)
        y / x,  # varying divisor: kept
        ca.if_else(x > 0.0, x / c, y),  # inside a select: rewritten
        x / 0.0625,  # a power of two: exact
        x / 3.0,  # a constant: a product with the rounded 1/3
    ]
    return [x, y, b, c], outs


def _within(got, want, ulps):
    return np.abs(got - want) <= ulps * EPS * np.abs(want)


def test_rewrite_keeps_each_value_within_the_reciprocals_rounding():
    ins, outs = _division_graph()
    before = ca.Function("f", ins, outs)
    after = ca.Function("g", ins, divisions_as_products(ins, outs, (2, 3)))
    rng = np.random.default_rng(31)
    for _ in range(500):
        x, y = rng.standard_normal(2) * 10.0 ** rng.integers(-6, 6, 2)
        b, c = rng.uniform(0.5, 2.0, 2) * 10.0 ** rng.integers(-6, 6, 2)
        got = np.array([float(v) for v in after(x, y, b, c)])
        old = np.array([float(v) for v in before(x, y, b, c)])
        # a * (1/b): the reciprocal's rounding and the product's, against the quotient's one
        want = [x / b, (x * y + 1.0) / (b * c), b / c, y / x, x / c if x > 0 else y, 16 * x]
        assert np.all(_within(got[[0, 1, 4]], np.array(want)[[0, 1, 4]], 2.0))
        assert got[1] == (x * y + 1.0) * (1.0 / (b * c))
        assert got[2] == old[2] and got[3] == old[3]  # not divisions by fixed values only
        assert got[5] == 16.0 * x and got[6] == x * (1.0 / 3.0)


@pytest.mark.parametrize("which", ["reference", DRAW_SPECS[0].id])
def test_no_per_sample_kernel_divides_by_a_parameter_only_value(ref_params, which):
    params = ref_params if which == "reference" else draw_params(ref_params, DRAW_SPECS[0])
    k, gov = build_kernels(params), build_governor(params)
    plain = build_kernels(params, merge_repeated=False)
    printed = (k.update_traced, k.valve_flow, gov.step_with_flow)  # the kernels pamgen prints
    for fn, fixed in ((k.update, {0, 1}), (k.output, {0}), *((f, {0, 1}) for f in printed)):
        assert divisions_by_fixed(fn, fixed) == 0, fn.name()
    assert divisions_by_fixed(gov.step, {0, 1}) == 0
    assert divisions_by_fixed(plain.update, {0, 1}) == 0
    # the law does divide by parameters (the rewrite had work to do): the start-up kernels,
    # which run once and are not rewritten, still do
    assert divisions_by_fixed(k.init, {0, 1}) > 0
