"""The stationary covariance of the noise-driven loop (pamgen.model.loop_noise).

Evidence: the series sum_k A^k Q A^k^T term by term, SciPy's Kronecker-form solve on
well-scaled loops, and the covariance's transformation under a change of units (a badly scaled
loop is a well-scaled one in other units: its covariance must follow exactly).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from pamgen.model.loop_noise import stationary_covariance


def _stable(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    a = rng.standard_normal((n, n))
    return a * (radius / np.max(np.abs(np.linalg.eigvals(a))))


def _series(A: np.ndarray, Q: np.ndarray, n_terms: int) -> np.ndarray:
    X, P = np.zeros_like(Q), Q.copy()
    for _ in range(n_terms):
        X, P = X + P, A @ P @ A.T
    return X


@pytest.mark.parametrize("seed", range(6))
def test_covariance_is_the_series_and_scipys_on_well_scaled_loops(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 15))
    A = _stable(rng, n, rng.uniform(0.3, 0.99))
    B = rng.standard_normal((n, 2))
    Q = B @ B.T
    X = stationary_covariance(A, Q)
    scale = np.abs(X).max()
    assert np.abs(X - A @ X @ A.T - Q).max() <= 1e-12 * scale
    assert np.abs(X - _series(A, Q, 6000)).max() <= 1e-11 * scale
    kron = scipy.linalg.solve_discrete_lyapunov(A, Q, method="direct")
    assert np.abs(X - kron).max() <= 1e-9 * scale


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [4, 14])
def test_covariance_follows_a_change_of_units(n, seed):
    """x' = T x: A' = T A T^-1, Q' = T Q T^T, so X' = T X T^T, entry by entry to rounding.

    14 states is the size of the loop pamgen tune analyses (plant, controller, delay).
    """
    rng = np.random.default_rng(100 + seed)
    A = _stable(rng, n, 0.98)
    B = rng.standard_normal((n, 2))
    t = 10.0 ** rng.uniform(-9, 6, n)  # pascals next to micrometres next to volts
    A2, B2 = (t[:, None] * A) / t[None, :], t[:, None] * B
    X, X2 = stationary_covariance(A, B @ B.T), stationary_covariance(A2, B2 @ B2.T)
    want = t[:, None] * X * t[None, :]
    scale = np.sqrt(np.outer(np.diag(want), np.diag(want)))  # the entries' own size
    assert np.all(np.abs(X2 - want) <= 1e-10 * scale)
    # and a perturbation of A by its rounding moves it by rounding only
    X3 = stationary_covariance(A2 * (1.0 + 1e-16 * rng.standard_normal(A2.shape)), B2 @ B2.T)
    assert np.all(np.abs(X3 - X2) <= 1e-10 * scale)


def test_an_unstable_loop_is_refused():
    A = np.diag([0.5, 1.0 + 1e-3])
    with pytest.raises(ValueError, match="not converge"):
        stationary_covariance(A, np.eye(2))
