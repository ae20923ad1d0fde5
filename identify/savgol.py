"""Savitzky-Golay smoothing and differentiation in NumPy alone (odd windows).

The same filter as :func:`scipy.signal.savgol_coeffs` and :func:`scipy.signal.savgol_filter`
(``mode="nearest"``): the least-squares polynomial of degree ``order`` through a window of
``n`` samples, evaluated (or differentiated) at the window's centre, applied by convolution
with the edge samples repeated.  Importing :mod:`scipy.signal` costs about 1.5 s of CPU
(it parses the docstrings of its whole API), three times the identification's own filtering;
this module needs NumPy only.  ``tests/codegen/test_speed_caches.py`` compares both with SciPy.
"""

from __future__ import annotations

import math

import numpy as np


def window_samples(window_s: float, dt: float, order: int = 2) -> int:
    """Samples in a smoothing window of ``window_s`` at period ``dt``: odd, at least order + 2.

    Parameters
    ----------
    window_s, dt : float
        Window and sample period, s.
    order : int
        Local polynomial degree.

    Returns
    -------
    int
        The odd number of samples of the filter.
    """
    return max(order + 2, int(round(window_s / dt))) | 1


def _check(n: int, order: int, deriv: int) -> None:
    if n < 1 or n % 2 == 0:
        raise ValueError(f"window length must be a positive odd number, got {n}")
    if not 0 <= order < n:
        raise ValueError(f"polynomial order must be in [0, window length), got {order}")
    if not 0 <= deriv:
        raise ValueError(f"derivative order must be >= 0, got {deriv}")


def savgol_coeffs(n: int, order: int, deriv: int = 0, delta: float = 1.0) -> np.ndarray:
    """Convolution coefficients of the filter (as ``scipy.signal.savgol_coeffs(use="conv")``).

    Parameters
    ----------
    n : int
        Window length, samples (odd).
    order : int
        Polynomial degree (< n).
    deriv : int
        Derivative order (0: the smoothed value).
    delta : float
        Sample spacing (the derivative is per unit of it), s.

    Returns
    -------
    numpy.ndarray
        ``n`` coefficients; zeros when ``deriv > order``.
    """
    _check(n, order, deriv)
    if deriv > order:
        return np.zeros(n)
    half = n // 2
    x = np.arange(half, -half - 1, -1, dtype=float)  # reversed: convolution order
    a = x[None, :] ** np.arange(order + 1)[:, None]
    y = np.zeros(order + 1)
    y[deriv] = math.factorial(deriv) / delta**deriv
    coeffs, *_ = np.linalg.lstsq(a, y, rcond=None)
    return coeffs


def savgol_filter(
    x: np.ndarray, n: int, order: int, deriv: int = 0, delta: float = 1.0
) -> np.ndarray:
    """Filter a 1-D signal (as ``scipy.signal.savgol_filter(..., mode="nearest")``).

    Parameters
    ----------
    x : numpy.ndarray
        Uniformly sampled signal (1-D, at least one sample).
    n, order, deriv, delta
        As :func:`savgol_coeffs`.

    Returns
    -------
    numpy.ndarray
        Same length as ``x``; within ``n // 2`` samples of either end the window holds
        repeated edge samples.
    """
    x = np.asarray(x, float)
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"x must be a non-empty 1-D array, got shape {x.shape}")
    h = savgol_coeffs(n, order, deriv, delta)
    half = n // 2
    padded = np.concatenate([np.full(half, x[0]), x, np.full(half, x[-1])])
    return np.convolve(padded, h, mode="valid")
