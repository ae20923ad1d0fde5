"""The sampled loop against its design: stability at Ts and the error the poles let through.

The outer loop is designed in continuous time (eq. 25-27) and runs every Ts.  Within one sample
the controller holds its pressure-rate command, so the muscle force ramps,
``F_m' = Kp (u[k] - F_m[k])`` (the force loop of eq. 19-22, sampled), and the mechanics
integrate it.  The exact discretisation of that (a zero-order hold on ``F_m'``) with the state
feedback ``u = -K x`` gives the sampled tracking loop; its spectral radius must be below 1.
(The existing rules bound Kp Ts, |O| Ts and the design rate; this one is the loop as a whole.)

The expected closed-loop error on the reference move: the state feedback acts on the measured
muscle force with K1 (eq. 27), ``u = F_ff - K1 F_m - K2 e - K3 e'``, so the force loop closes
with the gain ``1 + K1 = -(f_v / m + sum P) / Kp``; slow tracking poles make it small and
leave the force loop's residual (the lags the design model lacks: spool, sampling) to the
position feedback, which corrects it at the slowest pole.  The error is
``RESIDUAL_RATE / (|1 + K1| |P_slowest|)``, with the residual rate measured on fig5 (within
a factor 1.4 from -1 to -30 1/s: the reference design gives 0.09 mm, poles at -1 1/s 49 mm).

The stability rule is the linear loop's: a design whose sampled loop is unstable is held only
by the valve's saturation (the closed loop limit-cycles; poles at -600 .. -800 1/s and 1 ms
give 13 mm on fig5, measured with the loader of main).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pamgen.model.param_rules.base import WARNING, _rule, _UnavailableError
from pamgen.model.param_rules.design import expm, state_feedback

#: the project's bound on the dynamic tracking error (tests/sim/test_closed_loop.py), m
DYNAMIC_ERROR_BOUND_M = 1.0e-3
#: the force loop's residual on the reference move as a rate: fig5's error times |1 + K1| times
#: the slowest tracking pole, nearly the same for tracking poles from -1 to -30 1/s (measured
#: with ``python -m benchmarks.bad_params_table --poles``: 0.91-1.33 mm/s), m/s
RESIDUAL_RATE_M_PER_S = 1.0e-3


def _design(p: Any) -> tuple[float, float, float, tuple[float, ...], float]:
    c, ld = p.controller, p.load
    m, fv, kp, ts = (
        ld.mass_kg,
        ld.viscous_friction_Ns_per_m,
        c.force_loop_gain_per_s,
        (c.sample_period_s),
    )
    poles = tuple(c.tracking_poles_per_s)
    if not (m > 0 and fv >= 0 and kp > 0 and ts > 0 and all(x < 0 for x in poles)):
        raise _UnavailableError("controller")  # the sign rules report these
    return m, fv, kp, poles, ts


def sampled_loop(m: float, fv: float, kp: float, poles: tuple[float, ...], ts: float) -> np.ndarray:
    """Transition matrix of the sampled tracking loop, ``x[k+1] = M x[k]``, x = [F_m, z, z'].

    Parameters
    ----------
    m, fv, kp : float
        Mass (kg), viscous friction (N s/m), force-loop gain (1/s).
    poles : tuple of float
        Tracking poles (1/s) the continuous gains are placed at.
    ts : float
        Sample period, s.

    Returns
    -------
    numpy.ndarray
        3x3 matrix ``Phi - Gamma Kp (K + e1)``.
    """
    k = state_feedback(m, fv, kp, poles)
    aug = np.zeros((4, 4))
    aug[1, 2] = 1.0
    aug[2, 0], aug[2, 2] = 1.0 / m, -fv / m
    aug[0, 3] = 1.0  # the held input: F_m' over the sample
    e = expm(aug * ts)
    phi, gamma = e[:3, :3], e[:3, 3:]
    return phi - gamma @ (kp * (k + np.eye(3)[0]))[None, :]


@_rule(
    "controller.tracking_poles_per_s",
    "the sampled tracking loop must be stable: the continuous design (eq. 27) applied every "
    "controller.sample_period_s, the force ramping at Kp (u - F_m) within a sample, must have "
    "a spectral radius below 1",
    derived=True,
)
def _sampled_stable(p: Any) -> str | None:
    m, fv, kp, poles, ts = _design(p)
    if not kp * ts < 1.0:
        return None  # the force loop itself: its own rule
    rho = float(np.max(np.abs(np.linalg.eigvals(sampled_loop(m, fv, kp, poles, ts)))))
    return None if rho < 1.0 else f"spectral radius {rho:.4g} at Ts = {ts:.4g} s"


def expected_error(p: Any) -> float:
    """Expected closed-loop error on the reference move (fig5), m.

    Parameters
    ----------
    p : parameter view
        ``load`` and ``controller``.

    Returns
    -------
    float
        :data:`RESIDUAL_RATE_M_PER_S` / (|1 + K1| |P_slowest|).
    """
    m, fv, kp, poles, _ts = _design(p)
    k1 = float(state_feedback(m, fv, kp, poles)[0])
    slow = min(abs(x) for x in poles)
    return RESIDUAL_RATE_M_PER_S / (abs(1.0 + k1) * slow)


@_rule(
    "controller.tracking_poles_per_s",
    f"should give an expected closed-loop error below {1e3 * DYNAMIC_ERROR_BOUND_M:g} mm "
    "(the project's dynamic bound) on the reference move: "
    f"{1e3 * RESIDUAL_RATE_M_PER_S:g} mm/s / (|1 + K1| |P_slowest|) (slow poles leave the "
    "force loop's residual uncorrected; K1 of eq. 27)",
    WARNING,
    derived=True,
)
def _expected_error(p: Any) -> str | None:
    err = expected_error(p)
    if err <= DYNAMIC_ERROR_BOUND_M:
        return None
    stroke = p.controller.z_max_m - p.controller.z_min_m
    if err > stroke:  # beyond the linear estimate: the loop does not follow at all
        return (
            f"expected error beyond the operating range ({1e3 * err:.3g} mm > "
            f"{1e3 * stroke:.4g} mm): the loop does not follow the reference"
        )
    return f"expected error {1e3 * err:.3g} mm"
