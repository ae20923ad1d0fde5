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
import scipy.linalg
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
        X = scipy.linalg.solve_discrete_lyapunov(A, Bw @ W @ Bw.T)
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
