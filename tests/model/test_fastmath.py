"""The rational tanh of the controller (pamgen.model.fastmath) against libm's tanh."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from pamgen.model.fastmath import (
    TANH_CLAMP,
    TANH_FLOAT_EXTRA,
    TANH_P,
    TANH_Q,
    TANH_REL_ERROR,
    tanh_rational,
)


def _points() -> np.ndarray:
    rng = np.random.default_rng(17)
    dense = np.linspace(-20.0, 20.0, 2_000_001)
    tiny = np.geomspace(1e-30, 1e-2, 2000)
    special = [0.0, TANH_CLAMP, np.nextafter(TANH_CLAMP, 0), 1e6, 1e30, np.inf]
    return np.concatenate(
        [dense, tiny, -tiny, special, np.negative(special), rng.normal(0, 3, 10_000)]
    )


def _rel_err(got: np.ndarray, x: np.ndarray) -> np.ndarray:
    want = np.tanh(x)
    return np.abs(got - want) / np.maximum(np.abs(want), np.finfo(float).tiny)


def test_double_precision_error_bound():
    x = _points()
    s = ca.SX.sym("x")
    f = ca.Function("r", [s], [tanh_rational(s)]).map(x.size)
    got = np.asarray(f(x[None, :])).ravel()
    err = _rel_err(got, x)
    assert err.max() <= TANH_REL_ERROR, float(err.max())
    assert err.max() > 0.5 * TANH_REL_ERROR  # the stated bound is the fit's, not a loose one
    np.testing.assert_array_equal(got[x == 0.0], 0.0)
    np.testing.assert_array_equal(np.asarray(f(-x[None, :])).ravel(), -got)  # odd


def test_single_precision_evaluation_bound():
    """The operations of the printed C in float32 (no contraction: -std=c99)."""
    x = _points()
    xf = x.astype(np.float32)
    c = np.float32(TANH_CLAMP)
    xc = np.minimum(np.maximum(xf, -c), c)
    sq = xc * xc

    def horner(coeffs):
        acc = np.float32(coeffs[-1])
        for k in reversed(coeffs[:-1]):
            acc = acc * sq + np.float32(k)
        return acc

    got = (xc * horner(TANH_P) / horner(TANH_Q)).astype(float)
    err = _rel_err(got, xf.astype(float))
    assert err.max() <= TANH_REL_ERROR + TANH_FLOAT_EXTRA, float(err.max())


def test_denominator_has_no_zero():
    s = np.linspace(0.0, TANH_CLAMP**2, 100_001)
    q = np.polyval(np.asarray(TANH_Q)[::-1], s)
    assert np.all(q >= 1.0) and np.all(np.diff(q) > 0)


def test_the_rational_off_zero_is_the_plain_rational_everywhere():
    """``r(0) = 0`` is taken without the rational's work; everywhere else (NaN included) the
    value is the plain clamped rational's, bit for bit in double precision, and the printed
    kernels guard the rational's work (the law's compensation, the envelope's friction)."""
    x = np.concatenate([_points(), [np.nan, -0.0, 5e-324, -5e-324]])
    s = ca.SX.sym("x")
    xc = ca.fmin(ca.fmax(s, -TANH_CLAMP), TANH_CLAMP)
    q = xc * xc

    def horner(c):
        acc = c[-1]
        for k in reversed(c[:-1]):
            acc = acc * q + k
        return acc

    plain = ca.Function("p", [s], [xc * horner(TANH_P) / horner(TANH_Q)]).map(x.size)
    guarded = ca.Function("g", [s], [tanh_rational(s)]).map(x.size)
    want = np.asarray(plain(x[None, :])).ravel()
    got = np.asarray(guarded(x[None, :])).ravel()
    assert np.array_equal(got, want, equal_nan=True)
    # the printed law and governor compute the rational only in a guarded block (indented
    # beyond the kernel's own statements), not at every sample
    text = (Path(__file__).resolve().parents[2] / "generated" / "pam_controller.c").read_text()
    lead = f"{TANH_P[-1]!r}"
    for kernel in ("pam_kernel_ctrl_update(", "pam_kernel_ref_governor("):
        body = text[text.index(f"void {kernel}") :]
        body = body[: body.index("\n}\n")]
        lines = [ln for ln in body.splitlines() if lead in ln]
        assert lines, kernel
        assert all(ln.startswith(" " * 8) for ln in lines), (kernel, lines)
