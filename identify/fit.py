"""Shared fitting tools of the identification experiments.

Weighted polynomial least squares, fit statistics, shape and coverage checks on the operating
range, and Savitzky-Golay smoothing/differentiation of sampled signals.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial
from numpy.polynomial import polynomial as npoly

from pamgen.identify.io import IdentificationError
from pamgen.identify.savgol import savgol_filter, window_samples

#: the data may stop this short of either end of the operating range, m
COVERAGE_TOL_M = 5.0e-3
#: uniform grid points added to the exact critical points when a polynomial's shape is checked
_GRID = 401


@dataclass(frozen=True)
class FitStats:
    """Quality of one least-squares fit.

    Attributes
    ----------
    n : int
        Points in the fit.
    rms : float
        Root-mean-square residual (unit of the fitted quantity).
    max_abs : float
        Largest absolute residual.
    r2 : float
        Coefficient of determination (weighted when the fit was), 1.
    """

    n: int
    rms: float
    max_abs: float
    r2: float

    def as_dict(self) -> dict[str, float]:
        """JSON-ready mapping."""
        return {"n": self.n, "rms": self.rms, "max_abs": self.max_abs, "r2": self.r2}


def fit_stats(y: np.ndarray, y_fit: np.ndarray, w: np.ndarray | None = None) -> FitStats:
    """Residual statistics of a fit.

    Parameters
    ----------
    y, y_fit : numpy.ndarray
        Data and fitted values.
    w : numpy.ndarray, optional
        Weights of the fit (R^2 then uses the same weights).

    Returns
    -------
    FitStats
        n, rms, max |residual|, R^2.
    """
    r = np.asarray(y, float) - np.asarray(y_fit, float)
    ww = np.ones_like(r) if w is None else np.asarray(w, float) ** 2
    ybar = np.sum(ww * y) / np.sum(ww)
    ss_tot = float(np.sum(ww * (y - ybar) ** 2))
    ss_res = float(np.sum(ww * r**2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return FitStats(int(r.size), float(np.sqrt(np.mean(r**2))), float(np.max(np.abs(r))), r2)


def polyfit(
    x: np.ndarray, y: np.ndarray, degree: int, w: np.ndarray | None = None
) -> tuple[tuple[float, ...], FitStats]:
    """Least-squares polynomial of given degree, ascending coefficients in the raw variable.

    The fit runs on the data window mapped to [-1, 1] (well conditioned) and is converted back.

    Parameters
    ----------
    x, y : numpy.ndarray
        Data.
    degree : int
        Polynomial degree.
    w : numpy.ndarray, optional
        Weights (multiplying the residuals, i.e. 1/sigma).

    Returns
    -------
    coeffs : tuple of float
        ``c_0 .. c_degree`` of ``sum c_i x^i``.
    stats : FitStats
        Residuals of the fit.
    """
    poly = Polynomial.fit(x, y, degree, w=w).convert()
    c = np.zeros(degree + 1)
    c[: poly.coef.size] = poly.coef
    return tuple(float(v) for v in c), fit_stats(y, npoly.polyval(x, c), w)


def extrema(coeffs: tuple[float, ...], lo: float, hi: float) -> tuple[float, float, float, float]:
    """Exact (min, argmin, max, argmax) of ``sum c_i z^i`` on ``[lo, hi]``.

    Parameters
    ----------
    coeffs : tuple of float
        Ascending coefficients.
    lo, hi : float
        Interval.

    Returns
    -------
    tuple of float
        Minimum, where, maximum, where.
    """
    c = np.asarray(coeffs, float)
    cand = [np.linspace(lo, hi, _GRID)]
    if np.trim_zeros(c, "b").size > 2:
        roots = npoly.polyroots(npoly.polyder(np.trim_zeros(c, "b")))
        real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots.real))].real
        cand.append(real[(real >= lo) & (real <= hi)])
    z = np.concatenate(cand)
    v = npoly.polyval(z, c)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return float(v[i]), float(z[i]), float(v[j]), float(z[j])


def require_shape(
    source: str | Path,
    name: str,
    coeffs: tuple[float, ...],
    lo: float,
    hi: float,
    *,
    positive: bool,
    slope: int,
) -> None:
    """Raise unless a fitted polynomial is positive and strictly monotone on the range.

    Parameters
    ----------
    source : str or Path
        The file the fit comes from (named in the error).
    name : str
        What the polynomial is, e.g. ``"A(z)"``.
    coeffs : tuple of float
        Ascending coefficients.
    lo, hi : float
        Operating range.
    positive : bool
        Require values > 0.
    slope : {-1, 0, 1}
        Require a strictly decreasing (-1) or increasing (+1) polynomial; 0 skips.

    Raises
    ------
    IdentificationError
        Naming the file, the fit, the offending value and where.
    """
    rng = f"on the operating range [{lo:g}, {hi:g}] m"
    if positive:
        vmin, zmin, _, _ = extrema(coeffs, lo, hi)
        if not vmin > 0:
            raise IdentificationError(
                source, f"the fitted {name} is not positive {rng}: {vmin:.4g} at z = {zmin:.4f} m"
            )
    if slope:
        d = tuple(float(x) for x in npoly.polyder(np.asarray(coeffs, float)))
        dmin, zmin, dmax, zmax = extrema(d, lo, hi)
        bad, where = (dmax, zmax) if slope < 0 else (dmin, zmin)
        if (slope < 0 and not dmax < 0) or (slope > 0 and not dmin > 0):
            trend = "decrease" if slope < 0 else "increase"
            raise IdentificationError(
                source,
                f"the fitted {name} does not {trend} monotonically "
                f"{rng}: slope {bad:.4g} at z = {where:.4f} m",
            )


def smooth(
    t: np.ndarray, x: np.ndarray, window_s: float, order: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Savitzky-Golay value, first and second derivative of a uniformly sampled signal.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times, s (uniform spacing required).
    x : numpy.ndarray
        Samples.
    window_s : float
        Length of the local polynomial fit, s (rounded to an odd number of samples).
    order : int
        Degree of the local polynomial.

    Returns
    -------
    x_s, dx, ddx : numpy.ndarray
        Smoothed value, derivative and second derivative (per second); the first and last
        ``window_s / 2`` are not valid (drop them, e.g. with :func:`edge_mask`).

    Raises
    ------
    ValueError
        For non-uniform sampling or a run shorter than the window.
    """
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) > 1e-3 * dt + 1e-9:
        raise ValueError("sampling is not uniform")
    n = window_samples(window_s, dt, order)
    if x.size < n:
        raise ValueError(f"{x.size} samples, the window needs {n}")
    # "nearest" edges: the first and last n // 2 samples are not fits (callers cut them)
    out = [savgol_filter(x, n, order, deriv=k, delta=dt) for k in range(3)]
    return out[0], out[1], out[2]


def edge_mask(n: int, t: np.ndarray, skip_start_s: float, skip_end_s: float) -> np.ndarray:
    """Mask dropping the start and end of a run (transients, filter edges).

    Parameters
    ----------
    n : int
        Samples of the run.
    t : numpy.ndarray
        Their times, s.
    skip_start_s, skip_end_s : float
        Time cut off at either end, s.

    Returns
    -------
    numpy.ndarray
        Boolean mask of the samples kept.
    """
    keep = (t >= t[0] + skip_start_s) & (t <= t[-1] - skip_end_s)
    if keep.size != n:
        raise ValueError(f"{keep.size} times for {n} samples")
    return keep


def check_coverage(
    source: str | Path, z: np.ndarray, z_range: tuple[float, float], what: str
) -> None:
    """Raise if the measured positions do not span the operating range.

    Parameters
    ----------
    source : Path
        The file (named in the error).
    z : numpy.ndarray
        Measured positions, m.
    z_range : tuple of float
        ``(z_min, z_max)`` of the controller, m.
    what : str
        The fitted function, for the message.

    Raises
    ------
    IdentificationError
        If the fit would be extrapolated by more than :data:`COVERAGE_TOL_M`.
    """
    lo, hi = z_range
    if z.min() > lo + COVERAGE_TOL_M or z.max() < hi - COVERAGE_TOL_M:
        raise IdentificationError(
            source,
            f"the data cover z = {z.min():.4f} .. {z.max():.4f} m, not the operating "
            f"range [{lo:g}, {hi:g}] m: {what} would be extrapolated",
        )


#: travel after a reversal of the motion over which the samples are excluded, m: muscle
#: hysteresis (and the friction's sign) settle within a fraction of a millimetre after a
#: reversal (Dahl length 0.5 mm in the independent plant; typical measured values 0.1-1 mm)
REVERSAL_TRAVEL_M = 2.0e-3


def since_reversal(z: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Travel since the last change of the direction of motion, m (per sample).

    Parameters
    ----------
    z, v : numpy.ndarray
        Smoothed position (m) and velocity (m/s) of one run.

    Returns
    -------
    numpy.ndarray
        ``|z - z(last sign change of v)|``; from the run's start before the first change.
    """
    s = np.sign(v)
    change = np.zeros(z.size, dtype=bool)  # a new direction of motion starts at sample k
    change[1:] = (s[1:] != s[:-1]) & (s[1:] != 0)
    last = np.where(change, np.arange(z.size), 0)  # the latest start at or before each k
    np.maximum.accumulate(last, out=last)
    return np.abs(z - z[last])
