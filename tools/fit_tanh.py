#!/usr/bin/env python3
"""Fit the rational tanh of pamgen.model.fastmath (prints TANH_P, TANH_Q and the error).

tanh(x)/x ~ P(s)/Q(s), s = x^2, degrees (4, 4), Q(0) = 1, on [0, TANH_CLAMP]: the relative
error is minimised in the max norm by Lawson's iteration on linearised least squares
(residual P - y Q weighted by 1/(y Q_previous)).  Deterministic (no randomness); the stored
coefficients are this script's output, rounded to 17 significant digits.

usage: python tools/fit_tanh.py
"""

from __future__ import annotations

import numpy as np

from pamgen.model.fastmath import TANH_CLAMP

N_P, N_Q, ITERATIONS, POINTS = 4, 4, 200, 40001


def fit() -> tuple[float, np.ndarray, np.ndarray]:
    """Return (max relative error, P, Q)."""
    x = np.linspace(0.0, TANH_CLAMP, POINTS)
    s = x * x
    y = np.where(x > 0, np.tanh(x) / np.where(x > 0, x, 1.0), 1.0)
    q_prev, w = np.ones_like(x), np.full(x.shape, 1.0 / POINTS)
    best = (np.inf, np.zeros(N_P + 1), np.zeros(N_Q + 1))
    for _ in range(ITERATIONS):
        a = np.column_stack([s**k for k in range(N_P + 1)] + [-y * s**k for k in range(1, N_Q + 1)])
        sw = np.sqrt(w) / (q_prev * y)
        coef = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)[0]
        p, q = coef[: N_P + 1], np.concatenate([[1.0], coef[N_P + 1 :]])
        qv = np.polyval(q[::-1], s)
        rel = (np.polyval(p[::-1], s) / qv - y) / y
        m = float(np.max(np.abs(rel)))
        if m < best[0]:
            best = (m, p.copy(), q.copy())
        q_prev = qv
        w = w * np.abs(rel) + 1e-300
        w /= w.sum()
    return best


def main() -> None:
    """Print the coefficients and the error of the fit."""
    m, p, q = fit()
    print(f"max relative error on [0, {TANH_CLAMP}]: {m:.3e}")
    print("TANH_P =", tuple(float(f"{v:.17g}") for v in p))
    print("TANH_Q =", tuple(float(f"{v:.17g}") for v in q))


if __name__ == "__main__":
    main()
