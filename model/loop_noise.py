"""What the sensors' noise does to the valve, and the tracking loop's bandwidth (``pamgen tune``).

**Noise-driven valve activity.**  The linearised loop at an operating point
(:class:`pamgen.model.loop_types.LinearLoop`), closed, driven by the reading errors of the two
sensors: the encoder's quantisation, uniform within one count q (variance q^2 / 12, white: the
trolley moves many counts between samples), and the pressure reading's noise (standard
deviation sigma, white).  The stationary covariance X of the closed loop's state solves the
discrete Lyapunov equation X = A X A^T + Bw W Bw^T (W = diag(q^2/12, sigma^2)), and the RMS of
the valve command the controller computes is sqrt(Cu X Cu^T + Du W Du^T): each sensor's share
alone, and both.  ``tests/sim/test_tune.py`` checks the prediction against the nonlinear C loop
with the same noise.

**Tracking bandwidth.**  The feedback loop's position response on the design model (eq. 25
with the state feedback of eq. 27, the feed-forward off): Z/Z_ref = prod(-P_i) / prod(s - P_i),
whose -3 dB frequency is the bandwidth (rad/s).  The feed-forward (eq. 34-37) makes the nominal
reference response 1 at every frequency; the feedback bandwidth is what rejects a disturbance
and corrects a model error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from pamgen.model.loop_types import LinearLoop


@dataclass(frozen=True)
class ValveNoise:
    """RMS of the noise-driven valve command at one operating point, V.

    Attributes
    ----------
    encoder_V, pressure_V, total_V : float
        Driven by the encoder's quantisation alone, by the pressure noise alone, by both.
    """

    encoder_V: float
    pressure_V: float
    total_V: float


#: the doubling stops when a step adds less than this share of the covariance (every entry)
COVARIANCE_RTOL = 1.0e-15
#: at most this many doublings: 2^60 samples of a stable loop
COVARIANCE_MAX_DOUBLINGS = 60


def stationary_covariance(A: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """X = sum_k A^k Q (A^k)^T, the solution of X = A X A^T + Q for a stable A, by doubling.

    X_{j+1} = X_j + A_j X_j A_j^T with A_{j+1} = A_j^2 sums 2^j terms after j steps, each a
    covariance (no term cancels another).  A linear solve of the Lyapunov equation (SciPy's
    bilinear transform, or the Kronecker form) divides by the loop's badly scaled matrix (its
    states are pascals, metres and volts: entries from 1e-17 to 1e8): on the reference rig it
    was off by 6e-4 of the valve noise and moved by 1e-4 under a perturbation of 1e-16 of A,
    enough to move ``pamgen tune``'s choice across a rounding of the velocity pole.

    Parameters
    ----------
    A : numpy.ndarray
        The closed loop's state matrix (n x n), stable.
    Q : numpy.ndarray
        The covariance the noise adds per sample (n x n, symmetric).

    Returns
    -------
    numpy.ndarray
        X (n x n, symmetric).

    Raises
    ------
    ValueError
        When the sum does not converge within :data:`COVARIANCE_MAX_DOUBLINGS` doublings.
    """
    X, Aj = np.array(Q, float), np.array(A, float)
    for _ in range(COVARIANCE_MAX_DOUBLINGS):
        step = Aj @ X @ Aj.T
        X = X + step
        if not np.all(np.isfinite(X)):
            break
        if np.all(np.abs(step) <= COVARIANCE_RTOL * np.abs(X)):
            return 0.5 * (X + X.T)
        Aj = Aj @ Aj
    raise ValueError("stationary_covariance: the sum does not converge (the loop is not stable)")


def valve_noise(
    loop: LinearLoop, encoder_resolution_m: float, pressure_noise_Pa: float
) -> ValveNoise:
    """The noise-driven valve activity of a linearised loop (module docstring).

    Parameters
    ----------
    loop : LinearLoop
        The loop at a moving operating point (its closed loop must be stable).
    encoder_resolution_m : float
        Encoder count q, m.
    pressure_noise_Pa : float
        Standard deviation of the pressure reading's noise, Pa.

    Returns
    -------
    ValveNoise
        The RMS command, V.

    Raises
    ------
    ValueError
        When the closed loop is not stable (no stationary covariance).
    """
    A, Bw, Cu, Du = loop.measurement_noise_loop()
    if not np.all(np.abs(np.linalg.eigvals(A)) < 1.0):
        raise ValueError("valve_noise: the closed loop is not stable")

    def rms(w: np.ndarray) -> float:
        W = np.diag(w)
        X = stationary_covariance(A, Bw @ W @ Bw.T)
        return math.sqrt(max(float((Cu @ X @ Cu.T + Du @ W @ Du.T)[0, 0]), 0.0))

    enc = rms(np.array([encoder_resolution_m**2 / 12.0, 0.0]))
    prs = rms(np.array([0.0, pressure_noise_Pa**2]))
    return ValveNoise(enc, prs, math.hypot(enc, prs))  # independent: the variances add


def tracking_bandwidth(poles: Sequence[float]) -> float:
    """-3 dB frequency of prod(-P_i) / prod(s - P_i), rad/s (module docstring).

    Parameters
    ----------
    poles : sequence of float
        The tracking poles P_i < 0, 1/s.

    Returns
    -------
    float
        The bandwidth, rad/s.
    """
    p = np.abs(np.asarray(poles, float))

    def excess(logw: float) -> float:
        w = math.exp(logw)
        return float(np.sum(np.log1p((w / p) ** 2))) - math.log(2.0)

    lo, hi = math.log(float(p.min()) * 1e-3), math.log(float(p.max()) * 10.0)
    return math.exp(brentq(excess, lo, hi, xtol=1e-12))
