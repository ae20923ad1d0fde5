"""Margins and poles of the linearised loop, with NumPy and SciPy only (no python-control).

For a grid of operating points (positions across the operating range, velocities up to the
paper's move, at rest) the loop is linearised (:mod:`pamgen.model.loop_linear`), broken at the
valve command and characterised by:

* the gain margin (the smallest gain increase that destabilises: ``gain_margin_dB``) and, for
  a conditionally stable loop, the gain-reduction margin (``gain_reduction_margin_dB``, < 0),
  the phase margin and the delay margin (phase margin / crossover frequency, the extra delay
  the loop tolerates), with their crossover frequencies;
* the closed-loop poles against the designed ones (eq. 27 tracking poles, eq. 33 observer
  poles, the velocity estimator's triple pole, each mapped to discrete time by e^{p Ts}).

The margins are found on the exact frequency response of the state space (:func:`loop_margins`:
crossings on a dense grid, refined by Brent's method on the response solved directly).  The
grid's response is computed through the complex Schur form A = Q T Q^H once per loop, so that
each frequency costs one triangular back-substitution (:func:`frequency_response`); the
refinement solves (zI - A) x = B itself.  ``tests/sim/test_analysis.py`` checks the margins
against python-control's ``stability_margins`` and a frequency sweep of the nonlinear C loop.
This module is what ``pamgen generate``'s margin gate (:mod:`pamgen.model.margin_gate`),
``pamgen analyze`` and ``pamgen tune`` share.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from pamgen.core.resources import planner_defaults
from pamgen.model.envelope import move_margin
from pamgen.model.loop_linear import AnalysisError, Linearizer, LinearLoop, LoopSettings
from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view

__all__ = [
    "AnalysisError",
    "LoopSettings",
    "Margins",
    "OperatingResult",
    "analyze_params",
    "designed_poles",
    "frequency_response",
    "loop_margins",
    "margins_and_response",
    "match_poles",
    "omega_grid",
    "operating_grid",
]

#: positions of the grid across [z_min, z_max]
GRID_POSITIONS = 6
#: velocities of the grid as fractions of the fig5 move's velocity limit
GRID_VELOCITY_FRACTIONS = (-1.0, -1.0 / 3.0, -1.0 / 30.0, 0.0, 1.0 / 30.0, 1.0 / 3.0, 1.0)
#: frequency grid: points per decade, lowest frequency (rad/s)
OMEGA_PER_DECADE = 400
OMEGA_MIN = 1.0e-2

Abcd = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def omega_grid(sample_period_s: float) -> np.ndarray:
    """Frequencies of the margin search and the plots, up to just below Nyquist, rad/s."""
    top = math.pi / sample_period_s * 0.999
    n = int(OMEGA_PER_DECADE * math.log10(top / OMEGA_MIN)) + 1
    return np.logspace(math.log10(OMEGA_MIN), math.log10(top), n)


@dataclass(frozen=True)
class Margins:
    """Stability margins of one loop (see the module docstring).

    Attributes
    ----------
    gain_margin_dB, gain_reduction_margin_dB : float or None
        Upper margin (> 0 dB) and, for a conditionally stable loop, the lower one (< 0 dB).
    phase_crossover_rad_per_s, reduction_crossover_rad_per_s : float or None
        Where the phase crosses -180 deg for each.
    phase_margin_deg, gain_crossover_rad_per_s : float or None
        The smallest phase margin over the gain crossovers, and its crossover.
    delay_margin_s : float or None
        The smallest phase margin / crossover frequency over the gain crossovers.
    closed_loop_stable : bool
        All closed-loop poles inside the unit circle.
    """

    gain_margin_dB: float | None
    phase_crossover_rad_per_s: float | None
    gain_reduction_margin_dB: float | None
    reduction_crossover_rad_per_s: float | None
    phase_margin_deg: float | None
    gain_crossover_rad_per_s: float | None
    delay_margin_s: float | None
    closed_loop_stable: bool


def frequency_response(abcd: Abcd, Ts: float, omega: np.ndarray) -> np.ndarray:
    """L(e^{j omega Ts}) of a discrete SISO state space on a grid, complex.

    Through the complex Schur form A = Q T Q^H (backward stable, defective A included): with
    b = Q^H B and c = C Q, L(z) = c (zI - T)^-1 b + D, one back-substitution per frequency,
    vectorised over the grid.

    Parameters
    ----------
    abcd : tuple of numpy.ndarray
        (A, B, C, D) of the loop, SISO.
    Ts : float
        Sample period, s.
    omega : numpy.ndarray
        Frequencies, rad/s.

    Returns
    -------
    numpy.ndarray
        L at each frequency.
    """
    A, B, C, D = abcd
    T, Q = scipy.linalg.schur(np.asarray(A, float), output="complex")
    b = Q.conj().T @ np.asarray(B, float)[:, 0]
    c = np.asarray(C, float)[0] @ Q
    z = np.exp(1j * np.asarray(omega, float) * Ts)
    n = b.size
    x = np.empty((n, z.size), complex)
    for i in range(n - 1, -1, -1):
        x[i] = (b[i] + T[i, i + 1 :] @ x[i + 1 :]) / (z - T[i, i])
    return c @ x + D[0, 0]


def _response_at(abcd: Abcd, Ts: float) -> Callable[[float], complex]:
    """L at one frequency exp(x) rad/s, (zI - A) x = B solved directly (the refinement's)."""
    A, B, C, D = abcd
    eye = np.eye(A.shape[0])

    def at(x: float) -> complex:
        for nudge in (0.0, 1e-9):  # a pole exactly at the frequency: just beside it
            w = math.exp(x) * (1.0 + nudge) * Ts
            z = complex(math.cos(w), math.sin(w))
            try:
                return complex(
                    (C @ np.linalg.solve(z * eye - A, B.astype(complex)))[0, 0] + D[0, 0]
                )
            except np.linalg.LinAlgError:
                continue
        raise np.linalg.LinAlgError(
            f"the loop has a pole on the unit circle at {math.exp(x):.6g} rad/s"
        )

    return at


def _refine(f: Callable[[float], float], a: float, b: float) -> float:
    """The root of f between a sign change on [a, b] (log frequency), Brent's method.

    ``xtol`` 1e-13 in log frequency: a relative frequency error of 1e-13.  The grid's response
    and the direct solve differ by rounding: where the direct one shows no sign change on the
    interval (a tangency within rounding), the end closer to zero is the crossing.
    """
    fa, fb = f(a), f(b)
    if fa * fb < 0.0:
        return float(brentq(f, a, b, xtol=1e-13))
    return a if abs(fa) <= abs(fb) else b


def loop_margins(loop: LinearLoop, omega: np.ndarray | None = None) -> Margins:
    """Margins of the loop transfer L at the valve command (:func:`margins_and_response`).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    omega : numpy.ndarray, optional
        Search grid, rad/s.

    Returns
    -------
    Margins
        The margins; ``None`` where a crossing does not exist.
    """
    return margins_and_response(loop, omega)[0]


def margins_and_response(
    loop: LinearLoop, omega: np.ndarray | None = None
) -> tuple[Margins, np.ndarray]:
    """:func:`loop_margins` and L on the search grid (the plots draw every fourth point).

    The gain crossovers (|L| = 1) and the phase crossovers (Im L = 0 with Re L < 0) are found
    as sign changes on a dense grid (:func:`omega_grid`, 400 points per decade) and refined by
    Brent's method on the exact response; Nyquist itself (z = -1, where L is real) counts as a
    phase crossover when L(-1) < 0.

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.
    omega : numpy.ndarray, optional
        Search grid, rad/s.

    Returns
    -------
    Margins
        The margins; ``None`` where a crossing does not exist.
    numpy.ndarray
        L(e^{j omega Ts}) on the grid, complex.
    """
    abcd, Ts = loop.open_loop(), loop.sample_period_s
    w = omega_grid(Ts) if omega is None else omega
    lw = np.log(w)
    at = _response_at(abcd, Ts)
    resp = frequency_response(abcd, Ts, w)
    mag, im = np.log(np.abs(resp)), resp.imag
    gains, phases = [], []
    for k in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        x = _refine(lambda t: math.log(abs(at(t))), lw[k], lw[k + 1])
        lval = at(x)
        pm = 180.0 + math.degrees(math.atan2(lval.imag, lval.real))
        pm = pm - 360.0 if pm > 180.0 else pm
        gains.append((pm, math.exp(x)))
    for k in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        if resp[k].real >= 0 and resp[k + 1].real >= 0:
            continue
        x = _refine(lambda t: at(t).imag, lw[k], lw[k + 1])
        lval = at(x)
        if lval.real < 0:
            phases.append((-1.0 / lval.real, math.exp(x)))
    l_nyq = at(math.log(math.pi / Ts))
    if l_nyq.real < 0:
        phases.append((-1.0 / l_nyq.real, math.pi / Ts))
    up = [(g, f) for g, f in phases if g > 1.0]
    down = [(g, f) for g, f in phases if g < 1.0]
    g_up, g_down = (min(up) if up else None), (max(down) if down else None)
    p_min = min(gains) if gains else None
    poles = np.linalg.eigvals(loop.closed_loop_matrix())
    margins = Margins(
        20.0 * math.log10(g_up[0]) if g_up else None,
        g_up[1] if g_up else None,
        20.0 * math.log10(g_down[0]) if g_down else None,
        g_down[1] if g_down else None,
        p_min[0] if p_min else None,
        p_min[1] if p_min else None,
        min(math.radians(p) / f for p, f in gains) if gains and p_min[0] > 0 else None,
        bool(np.all(np.abs(poles) < 1.0)),
    )
    return margins, resp


def designed_poles(params: RigParams) -> dict[str, list[complex]]:
    """The designed continuous poles, 1/s.

    Tracking (eq. 27), observer (eq. 33), the velocity estimator's triple pole.
    """
    c = params.controller
    return {
        "tracking": [complex(p) for p in c.tracking_poles_per_s],
        "observer": [complex(p) for p in c.observer_poles_per_s],
        "velocity_estimator": [complex(c.velocity_observer_pole_per_s)] * 3,
    }


def match_poles(closed: np.ndarray, designed: dict[str, list[complex]], Ts: float) -> list[dict]:
    """Each designed pole, mapped to e^{p Ts}, with the nearest closed-loop pole (each used once).

    Returns
    -------
    list of dict
        ``group``, ``designed_per_s``, ``designed_z``, ``closed_loop_z``, ``closed_loop_per_s``
        (ln(z)/Ts), ``distance_z``.
    """
    free = list(closed.astype(complex))
    out = []
    wanted = [(g, p) for g, ps in designed.items() for p in ps]
    # greedy on the globally closest pair first
    pairs = sorted(
        (
            (abs(np.exp(p * Ts) - z), i, j)
            for i, (_, p) in enumerate(wanted)
            for j, z in enumerate(free)
        )
    )
    used_i: set[int] = set()
    used_j: set[int] = set()
    chosen: dict[int, int] = {}
    for _, i, j in pairs:
        if i in used_i or j in used_j:
            continue
        chosen[i] = j
        used_i.add(i)
        used_j.add(j)
    for i, (g, p) in enumerate(wanted):
        z = free[chosen[i]]
        out.append(
            {
                "group": g,
                "designed_per_s": p,
                "designed_z": complex(np.exp(p * Ts)),
                "closed_loop_z": complex(z),
                "closed_loop_per_s": complex(np.log(z) / Ts) if z != 0 else complex(-np.inf),
                "distance_z": float(abs(np.exp(p * Ts) - z)),
            }
        )
    return out


@dataclass(frozen=True)
class OperatingResult:
    """One operating point: its loop, margins and poles (or why it was skipped)."""

    z_m: float
    zdot_m_per_s: float
    loop: LinearLoop | None
    margins: Margins | None
    poles: np.ndarray | None
    matched: list[dict] | None
    skipped: str | None = None
    #: L on :func:`omega_grid` (the margin search's grid), complex
    response: np.ndarray | None = None
    #: the point is in the linear region but its margins could not be computed (``skipped``
    #: says why): a point the bounds cannot be verified at
    failed: bool = False


def operating_grid(params: RigParams) -> list[tuple[float, float]]:
    """Operating points (z, v) of the grid.

    :data:`GRID_POSITIONS` positions over [z_min, z_max] times
    :data:`GRID_VELOCITY_FRACTIONS` of the fig5 move's velocity limit.
    """
    c = params.controller
    v_max = planner_defaults()[0]
    zs = np.linspace(c.z_min_m, c.z_max_m, GRID_POSITIONS)
    return [(float(z), float(f * v_max)) for z in zs for f in GRID_VELOCITY_FRACTIONS]


def in_envelope(params: RigParams, z: float, v: float) -> bool:
    """Steady motion (z, v) inside the rig's envelope (model.envelope.move_margin <= 0)."""
    return float(move_margin([z, v, 0.0, 0.0], 1.0, numeric_view(params))) <= 0.0


def analyze_params(
    params: RigParams,
    settings: LoopSettings | None = None,
    points: list[tuple[float, float]] | None = None,
    linearizer: Linearizer | None = None,
) -> list[OperatingResult]:
    """Linearise and characterise the loop at every operating point.

    Parameters
    ----------
    params : RigParams
        The rig (controller and plant).
    settings : LoopSettings, optional
        Spool lag, computation delay, plant substeps.
    points : list of (float, float), optional
        (z, v) pairs; default :func:`operating_grid`.
    linearizer : Linearizer, optional
        A prebuilt linearizer of ``params`` and ``settings`` (its kernels and Jacobians).

    Returns
    -------
    list of OperatingResult
        One per point; points outside the rig's envelope or the controller's linear region
        are returned with ``skipped`` set, and so are points whose margins could not be
        computed (``failed``: the bounds are not verified there).
    """
    lin = linearizer or Linearizer(params, settings)
    designed = designed_poles(params)
    out = []
    for z, v in points if points is not None else operating_grid(params):
        if not in_envelope(params, z, v):
            out.append(OperatingResult(z, v, None, None, None, None, "outside the rig's envelope"))
            continue
        try:
            loop = lin.linearize(z, v)
        except AnalysisError as exc:
            out.append(OperatingResult(z, v, None, None, None, None, str(exc)))
            continue
        try:
            poles = np.linalg.eigvals(loop.closed_loop_matrix()).astype(complex)
            margins, resp = margins_and_response(loop)
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            why = f"the margins could not be computed: {exc}"
            out.append(OperatingResult(z, v, None, None, None, None, why, failed=True))
            continue
        out.append(
            OperatingResult(
                z,
                v,
                loop,
                margins,
                poles,
                match_poles(poles, designed, loop.sample_period_s),
                response=resp,
            )
        )
    return out
