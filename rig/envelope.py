"""Is a planned move inside a (drawn) plant's envelope?  The check of ``pamgen robustness``.

TODO(issue 9): use ``pamgen.model.envelope`` (the rig's envelope, defined once for
``pamgen simulate``, ``pam_traj_check`` and this command) as soon as it is on main; this
function is the stand-in, written on the independent plant's physics so that it judges the
*drawn truth* parameters, not the controller's model.

A move is inside the envelope when, at every sample of the plan (the holds before and after
included), the pressure that holds and accelerates the load is within ``pressure_max`` and the
mass flow that pressure trajectory needs is within what the fully opened valve delivers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pamgen.rig.physics import RigPhysics


def dahl_state(t: np.ndarray, zdot: np.ndarray, delta: float, h0: float = 0.0) -> np.ndarray:
    """Hysteresis state along a velocity profile: exact Dahl steps for piecewise-constant zdot.

    ``dh/dt = (zdot - |zdot| h)/delta`` with ``zdot`` held over each interval gives
    ``h -> s + (h - s) exp(-|zdot| dt / delta)``, ``s = sign(zdot)``.
    """
    out = [h0]
    h = h0
    for k in range(1, t.size):
        v = float(zdot[k - 1])
        if v != 0.0:
            s = 1.0 if v > 0.0 else -1.0
            h = s + (h - s) * math.exp(-abs(v) * float(t[k] - t[k - 1]) / delta)
        out.append(h)
    return np.array(out)


@dataclass(frozen=True)
class EnvelopeResult:
    """Outcome of :func:`envelope_check`.

    Attributes
    ----------
    feasible : bool
        Both conditions hold at every sample.
    p_required_max_Pa : float
        Highest pressure the plan needs, absolute, Pa.
    flow_use : float
        Largest share of the valve's capacity the plan needs (> 1: beyond it), 1.
    """

    feasible: bool
    p_required_max_Pa: float
    flow_use: float


def envelope_check(
    physics: RigPhysics,
    t: np.ndarray,
    ref: np.ndarray,
    pressure_max_Pa: float,
    mass_kg: np.ndarray | float | None = None,
) -> EnvelopeResult:
    """Check a plan against one plant.

    Force: ``F_m (1 - alpha h) = m (zddot + g) + F_f(zdot)`` with the hysteresis state ``h``
    driven along the plan by its Dahl law from ``h = 0`` (the simulation's rest state);
    pressure ``p = p0 + F_m / A(z)``; flow
    ``mdot = V/(chi R T) dp/dt + p V'(z) zdot/(R T)`` (eq. 3 solved for mdot) against the
    valve fully open to supply (filling) or exhaust (venting) at that pressure.

    Parameters
    ----------
    physics : RigPhysics
        The plant.
    t : numpy.ndarray
        Sample times, s.
    ref : numpy.ndarray
        (len(t), >= 3): position (m), velocity (m/s), acceleration (m/s^2) of the plan.
    pressure_max_Pa : float
        Highest pressure the controller may demand, absolute, Pa.
    mass_kg : float or numpy.ndarray, optional
        Moving mass per sample (default: the plant's).

    Returns
    -------
    EnvelopeResult
        The verdict and its margins.
    """
    r = physics.rig
    m = np.broadcast_to(r.mass if mass_kg is None else np.asarray(mass_kg, float), t.shape)
    z, zd, zdd = ref[:, 0], ref[:, 1], ref[:, 2]
    fric = np.array([physics.friction(v) if v != 0.0 else 0.0 for v in zd])
    area = np.array([physics.area(zz) for zz in z])
    hys = dahl_state(t, zd, r.hys_delta) if r.hys_alpha > 0.0 else 0.0
    force = (m * (zdd + r.g) + fric) / (1.0 - r.hys_alpha * hys)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(area > 0.0, r.p0 + force / area, np.inf)
    p_max = float(np.max(p))
    if not np.isfinite(p_max) or p_max > r.ps:
        return EnvelopeResult(False, p_max, float("inf"))
    vol = np.array([physics.volume(zz) for zz in z])
    mdot = vol[:, 0] / (r.chi * r.R * r.T) * np.gradient(p, t) + p * vol[:, 1] * zd / (r.R * r.T)
    # capacity of the fully opened valve in the direction needed (only where air must flow)
    cap = np.array(
        [
            0.0 if md == 0.0 else physics.valve_flow(pp, r.u_max if md > 0.0 else r.u_min)
            for md, pp in zip(mdot, p, strict=True)
        ]
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        use = np.where(mdot == 0.0, 0.0, np.where(cap != 0.0, mdot / cap, np.inf))
    flow_use = float(np.max(use))
    return EnvelopeResult(bool(p_max <= pressure_max_Pa and flow_use <= 1.0), p_max, flow_use)
