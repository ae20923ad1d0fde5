"""Accuracy of the truth integration against a tight reference solution (scipy ``solve_ivp``).

A closed-loop run records, at every sample ``k``, the true state ``x_k`` and the command
``u_k`` that is then held for one period.  The reference integrates each period again from the
recorded ``x_k`` with ``u_k`` held, with DOP853 at ``rtol`` 1e-10 (absolute tolerance
``1e-10 * STATE_SCALE``, restarted where the spool crosses a dead-zone edge), on the same
right-hand side (:func:`build_truth_rhs`), and compares
with the recorded ``x_{k+1}``: the *per-sample* error of the integrator, which is what the
closed loop sees (the controller closes the loop around every sample).  Used by
``benchmarks/bench_sim.py`` (whole scenarios) and ``tests/model/test_truth_integrator.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pamgen.model.truth.integrator import STATE_SCALE
from pamgen.model.truth.symbolic import build_truth_rhs, build_truth_sample_start

#: tolerance of the reference solution
REFERENCE_RTOL = 1.0e-10


@dataclass(frozen=True)
class SampleErrors:
    """Per-sample integration errors, one row per checked sample.

    Attributes
    ----------
    abs_err : numpy.ndarray
        ``|x_{k+1} - x_ref|`` per state (p in Pa, z in m, zdot in m/s, u_spool in V).
    """

    abs_err: np.ndarray

    @property
    def max_abs(self) -> np.ndarray:
        """Largest error of each state."""
        return self.abs_err.max(axis=0)

    @property
    def max_scaled(self) -> float:
        """Largest error relative to :data:`STATE_SCALE` over all states and samples."""
        return float((self.abs_err / np.asarray(STATE_SCALE)).max())


def reference_period(
    prm: np.ndarray, x0: np.ndarray, u: float, mass: float, tau: float, dt: float
) -> np.ndarray:
    """State after ``dt`` seconds from ``x0`` with ``u`` held, by DOP853 at REFERENCE_RTOL.

    Parameters
    ----------
    prm : numpy.ndarray
        Flat truth parameters.
    x0 : numpy.ndarray
        ``[p, z, zdot, u_spool]``.
    u, mass, tau, dt : float
        Command (V), mass (kg), spool time constant (s), period (s).

    Returns
    -------
    numpy.ndarray
        The reference state.
    """
    # deferred: importing it at the top would load SciPy with this module
    from scipy.integrate import solve_ivp

    rhs = build_truth_rhs()

    def f(_t: float, x: np.ndarray) -> np.ndarray:
        return np.asarray(rhs(x, u, prm, mass, tau), float).ravel()

    atol = REFERENCE_RTOL * np.asarray(STATE_SCALE)
    # restart at the spool's dead-zone crossings (kinks of the flow), as the integrator does
    events = np.asarray(build_truth_sample_start()(prm, x0, u, tau, dt)[0], float).ravel()
    x, t0 = np.asarray(x0, float), 0.0
    for t1 in [*events, dt]:
        if t1 <= t0:
            continue
        sol = solve_ivp(f, (t0, t1), x, method="DOP853", rtol=REFERENCE_RTOL, atol=atol)
        if not sol.success:
            raise RuntimeError(f"reference integration failed: {sol.message}")
        x, t0 = sol.y[:, -1], t1
    return x


def sample_errors(
    prm: np.ndarray,
    states: np.ndarray,
    commands: np.ndarray,
    mass: np.ndarray,
    tau: float,
    dt: float,
    samples: np.ndarray,
) -> SampleErrors:
    """Per-sample errors of a recorded run at the sample indices ``samples``.

    Parameters
    ----------
    prm : numpy.ndarray
        Flat truth parameters.
    states : numpy.ndarray
        (n, 4) true states ``[p, z, zdot, u_spool]`` at the samples.
    commands : numpy.ndarray
        (n,) command held after each sample, V.
    mass : numpy.ndarray
        (n,) moving mass over each period, kg.
    tau, dt : float
        Spool time constant and period, s.
    samples : numpy.ndarray
        Indices ``k < n - 1`` to check.

    Returns
    -------
    SampleErrors
        ``|states[k + 1] - reference(states[k])|`` per checked sample.
    """
    err = [
        np.abs(states[k + 1] - reference_period(prm, states[k], commands[k], mass[k], tau, dt))
        for k in samples
    ]
    return SampleErrors(np.array(err))
