"""Model-adequacy checks of the identification fits (issue 16).

A fit that explains its data leaves residuals of the size the sensors' noise explains, and
without structure.  Every check here compares one fit's residuals with what the data
themselves show, and gives a named :class:`Finding` when they disagree:

* :func:`noise_level` estimates a raw signal's noise from its second differences (a slowly
  varying signal has almost none, white noise ``6 sigma^2``), :func:`smoothing_gains` the
  factor the Savitzky-Golay smoothing applies to it;
* :func:`residual_size` compares the residual RMS with the noise propagated through the fit;
* :func:`residual_structure` bins the residuals against a variable (position, pressure, load,
  direction) and reports bins whose mean is both significant (beyond :data:`SIGNIFICANCE`
  standard errors, the samples' correlation over the smoothing window counted) and relevant
  (beyond a relative threshold of the quantity fitted).

Thresholds, their reasoning and the effect each finding names: ``docs/identification.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pamgen.identify.savgol import savgol_coeffs, window_samples

__all__ = [
    "Finding",
    "derivative_gain",
    "noise_level",
    "residual_size",
    "residual_structure",
    "size_floor",
    "smoothing_gains",
    "window_samples",
]

#: a residual RMS beyond this many times the noise the data show is a misfit
SIZE_RATIO_MAX = 3.0
#: a bin mean counts when beyond this many of its standard errors
SIGNIFICANCE = 5.0
#: fewest samples in a bin
MIN_BIN = 30


@dataclass(frozen=True)
class Finding:
    """One adequacy check's result.

    Attributes
    ----------
    name : str
        Check name, e.g. ``"area.direction"``.
    ok : bool
        False: a warning.
    value : float
        The measured figure (ratio or relative bias).
    threshold : float
        Its limit.
    message : str
        What was found and the likely effect.
    """

    name: str
    ok: bool
    value: float
    threshold: float
    message: str

    def as_dict(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "name": self.name,
            "ok": self.ok,
            "value": self.value,
            "threshold": self.threshold,
            "message": self.message,
        }


def noise_level(x: np.ndarray) -> float:
    """Noise standard deviation of a uniformly sampled signal from its second differences.

    ``Var(x[k+1] - 2 x[k] + x[k-1]) = 6 sigma^2`` for white noise; the signal's own curvature
    is negligible at the sampling rates of the experiments.  Robust (median absolute
    deviation), so steps and outliers do not inflate it.

    Parameters
    ----------
    x : numpy.ndarray
        Samples.

    Returns
    -------
    float
        Estimated standard deviation, in the unit of ``x``.
    """
    d2 = np.diff(np.asarray(x, float), 2)
    if d2.size < 3:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    sd = 1.4826 * mad if mad > 0 else float(np.std(d2))
    return sd / np.sqrt(6.0)


def smoothing_gains(window_s: float, dt: float, order: int = 2) -> tuple[float, float]:
    """Factors from white noise to the smoothed value and to the second derivative.

    Parameters
    ----------
    window_s, dt : float
        Smoothing window and sample period, s (as :func:`pamgen.identify.fit.smooth`).
    order : int
        Local polynomial degree.

    Returns
    -------
    tuple of float
        ``(g0, g2)``: the smoothed value's noise is ``g0 sigma``, the second derivative's
        ``g2 sigma`` (per s^2).
    """
    return derivative_gain(window_s, dt, 0, order), derivative_gain(window_s, dt, 2, order)


def derivative_gain(window_s: float, dt: float, deriv: int, order: int = 2) -> float:
    """Factor from white noise to the noise of a Savitzky-Golay derivative (per s^deriv).

    Parameters
    ----------
    window_s, dt : float
        Smoothing window and sample period, s.
    deriv : int
        Derivative order (0: the smoothed value).
    order : int
        Local polynomial degree.

    Returns
    -------
    float
        ``sqrt(sum h_k^2)`` of the filter's coefficients.
    """
    n = window_samples(window_s, dt, order)
    h = savgol_coeffs(n, order, deriv=deriv, delta=dt)
    return float(np.sqrt(np.sum(h**2)))


def residual_size(name: str, rms: float, noise: float, what: str, floor: float = 0.0) -> Finding:
    """Residual RMS against the noise level the data show, but never below a relevance floor.

    The noise of a smoothed signal falls as the sample rate rises (the window holds more
    samples), a model's own small errors do not: at 50 times the example's rate the noise of
    the ramps' force balance is 0.03 N, a residual of 0.4 N is 0.06 % of the force held.  The
    comparison is with ``max(noise, floor)``, the floor being a residual too small for any
    structure check to call relevant (a third of its threshold), so that precise data are no
    misfit.

    Parameters
    ----------
    name : str
        Check name.
    rms : float
        Residual RMS of the fit.
    noise : float
        RMS the data's noise explains (same unit).
    what : str
        Likely causes, for the message.
    floor : float
        Smallest RMS that counts (same unit), see above.

    Returns
    -------
    Finding
        Not ok beyond :data:`SIZE_RATIO_MAX` times ``max(noise, floor)``.
    """
    ref = max(noise, floor)
    ratio = rms / ref if ref > 0 else float("inf")
    ok = ratio <= SIZE_RATIO_MAX
    basis = (
        f"the {noise:.4g} the data's noise explains"
        if noise >= floor
        else f"the relevance floor {floor:.4g} (the data's noise explains {noise:.4g})"
    )
    msg = f"residual RMS {rms:.4g} is {ratio:.1f}x {basis}" + (
        "" if ok else f" (limit {SIZE_RATIO_MAX:g}x): the model does not fit; {what}"
    )
    return Finding(name, ok, ratio, SIZE_RATIO_MAX, msg)


def size_floor(bias_max: float, scale: np.ndarray) -> float:
    """The relevance floor of a size check: a third of a structure threshold, as an RMS.

    Parameters
    ----------
    bias_max : float
        The structure checks' threshold, relative to ``scale``.
    scale : numpy.ndarray
        What the residuals are relative to (the force held, the flow).

    Returns
    -------
    float
        ``bias_max / SIZE_RATIO_MAX * RMS(scale)``: a residual this small is below what any
        structure check could call relevant, at any sample rate.
    """
    return float(bias_max / SIZE_RATIO_MAX * np.sqrt(np.mean(np.asarray(scale, float) ** 2)))


def residual_structure(
    name: str,
    r: np.ndarray,
    scale: np.ndarray,
    key: np.ndarray,
    edges: np.ndarray | None,
    corr_samples: float,
    threshold: float,
    label: str,
    effect: str,
) -> Finding:
    """Bin means of relative residuals ``r / scale`` against a variable.

    Parameters
    ----------
    name : str
        Check name.
    r, scale : numpy.ndarray
        Residuals and the quantity they are relative to (e.g. the force held).
    key : numpy.ndarray
        The variable binned on (position, pressure) or a label (load, direction).
    edges : numpy.ndarray or None
        Bin edges; None bins every distinct value of ``key``.
    corr_samples : float
        Samples per independent error (the smoothing window).
    threshold : float
        Relative bias beyond which a significant bin is a warning.
    label : str
        The variable's name and unit, for the message.
    effect : str
        The likely effect, for the message.

    Returns
    -------
    Finding
        The worst bin.
    """
    e = r / scale
    if edges is None:
        groups = [key == k for k in np.unique(key)]
        where = [f"{k:g}" for k in np.unique(key)]
    else:
        groups = [(key >= lo) & (key < hi) for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
        where = [f"{lo:.4g}..{hi:.4g}" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    sd = float(np.std(e))
    worst, worst_at, worst_sig = 0.0, "", 0.0
    for sel, at in zip(groups, where, strict=True):
        n = int(sel.sum())
        if n < MIN_BIN:
            continue
        mean = float(np.mean(e[sel]))
        se = sd / np.sqrt(max(1.0, n / corr_samples))
        sig = abs(mean) / se if se > 0 else float("inf")
        if sig >= SIGNIFICANCE and abs(mean) > abs(worst):
            worst, worst_at, worst_sig = mean, at, sig
    ok = abs(worst) <= threshold
    if worst_at:
        msg = (
            f"largest significant mean residual {100 * worst:+.3f} % at {label} {worst_at} "
            f"({worst_sig:.0f} standard errors)"
        )
    else:
        msg = "no significant structure"
    if not ok:
        msg += f", beyond {100 * threshold:g} %: {effect}"
    return Finding(name, ok, abs(worst), threshold, msg)
