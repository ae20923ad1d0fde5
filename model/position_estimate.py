"""The position estimate of one sample and the encoder's supervision (part of ``ctrl_update``).

:func:`position_estimate` is the section of :func:`pamgen.model.controller_step.sample_step`
from the reference in force to the position and velocity the law uses: the triple integrator
on the reference jerk (gains of :mod:`pamgen.model.velocity_estimator`), held relative to the
reference position; the innovation gate and the frozen-reading test
(:mod:`pamgen.model.supervision`); the re-acquisition of a position once the physics bound
spans the range; and the dead reckoning of an encoder fault.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model.controller_state import AGE_MAX, STATE_MARGIN
from pamgen.model.logic import all_of as _all
from pamgen.model.supervision import encoder_frozen, encoder_gate
from pamgen.model.trace import Trace

#: a position sample may miss its prediction by this many encoder counts beyond the physics
ENCODER_COUNTS_MARGIN = 2.0


@dataclass(frozen=True)
class PositionEstimate:
    """The position estimate of one sample and the encoder supervision's verdicts (symbolic).

    Attributes
    ----------
    zd_u : Any
        The reference position used (the last valid one on a bad reference), m.
    zd1_u : Any
        The reference velocity used (0 on a bad reference), m/s.
    z_possible : Any
        The reading is within STATE_MARGIN strokes of the range.
    frozen : Any
        The reading is frozen while the estimate moves.
    frozen_n : Any
        Samples the reading has been frozen.
    z_fault : Any
        Encoder fault (frozen beyond the bridge time, or latched).
    usable : Any
        Finite, possible, not frozen, no encoder fault.
    z_ok : Any
        Usable and inside the innovation gate: accepted.
    z_reacq : Any
        Usable, rejected, and the physics bound spans the range: re-acquired.
    zh_n : Any
        The next estimate [z - z_ref, z', z''] (m, m/s, m/s^2).
    z_used : Any
        The position the law uses (the reading, or the prediction), m.
    zdot_obs : Any
        The velocity estimate the observer takes, m/s.
    zdot_hat : Any
        The velocity the law takes (the reference's while dead-reckoning), m/s.
    """

    zd_u: Any
    zd1_u: Any
    z_possible: Any
    frozen: Any
    frozen_n: Any
    z_fault: Any
    usable: Any
    z_ok: Any
    z_reacq: Any
    zh_n: Any
    z_used: Any
    zdot_obs: Any
    zdot_hat: Any


def position_estimate(
    prm: Any,
    g: dict[str, Any],
    th: Any,
    x: dict[str, Any],
    z: Any,
    zd_ref: tuple[Any, Any, Any, Any],
    ref_ok: Any,
    z_finite: Any,
    latch: Any,
    tr: Trace,
) -> PositionEstimate:
    """The estimate of position, velocity and acceleration, and the encoder supervision.

    The triple integrator on the reference jerk (:mod:`pamgen.model.velocity_estimator`)
    with its innovation gate, the frozen-reading and fault tests
    (:mod:`pamgen.model.supervision`), the re-acquisition of a lost position and the dead
    reckoning of an encoder fault.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        The gains by block (:func:`pamgen.model.gains.split_gains`).
    th : Any
        The supervision's thresholds (:func:`pamgen.model.supervision.thresholds`).
    x : dict
        The state by field name, after a re-initialisation.
    z : casadi.SX
        The position reading, m.
    zd_ref : tuple of casadi.SX
        The reference in force: position (m), velocity (m/s), acceleration (m/s^2), jerk
        (m/s^3).
    ref_ok : casadi.SX
        The reference in force is valid.
    z_finite : casadi.SX
        The position reading is finite.
    latch : casadi.SX
        ``supervision.latch`` is set (a fault stays until acknowledged).
    tr : Trace
        The trace of :func:`pamgen.model.controller_step.sample_step` (its named
        intermediates and sections).

    Returns
    -------
    PositionEstimate
        The estimate and the encoder supervision's verdicts.
    """
    nm = tr.name
    c, sen = prm.controller, prm.sensors
    T = c.sample_period_s
    a_pl, v_pl = g["plaus"][0], g["plaus"][1]
    zd, zd1, zd2, zd3 = zd_ref
    eh, zh1, zh2 = x["z_err_hat_m"], x["zdot_hat_m_per_s"], x["zddot_hat_m_per_s2"]
    zd_prev, z_age = x["z_ref_prev_m"], x["z_age"]
    tr.section("Velocity estimate: triple integrator on the reference jerk; z plausibility")

    # --- position estimate (model.velocity_estimator): the triple integrator with the
    # reference jerk as input (z''' = zd'''), held relative to the reference position so that
    # float keeps micrometres (z - zd and zd_prev - zd are exact: Sterbenz); the reference's
    # velocity never enters it, so a reference that jumps does not kick the estimate
    zd_u = ca.if_else(ref_ok, zd, zd_prev)
    jerk = ca.if_else(ref_ok, zd3, 0.0)
    motion = T * zh1 + (T * T / 2.0) * zh2 + (T * T * T / 6.0) * jerk
    eb = eh + (zd_prev - zd_u) + motion
    zb1 = zh1 + T * zh2 + (T * T / 2.0) * jerk
    zb2 = zh2 + T * jerk
    innov = nm("innov_m", (z - zd_u) - eb)
    # plausibility: nothing accelerates faster than the rig can (model.envelope)
    # plus the estimator's own worst-case prediction error for any motion within the jerk
    # bound (model.velocity_estimator.prediction_error_gain); once this bound spans the range
    # the sample is re-acquired
    span_z = T * (z_age + 1.0)
    z_base = g["vel_pred_err"][0] + ENCODER_COUNTS_MARGIN * sen.encoder_resolution_m
    z_bound = a_pl * span_z * span_z + z_base
    # a position more than STATE_MARGIN strokes from the range is no position of the rig (an
    # encoder fault, a finite 1e29): never accepted nor re-acquired, a FAULT_MEAS_RANGE
    z_possible = ca.fabs(z - 0.5 * (c.z_min_m + c.z_max_m)) <= STATE_MARGIN * (
        c.z_max_m - c.z_min_m
    )
    tr.section("Encoder supervision: frozen reading, innovation gate (model.supervision)")
    # --- a reading repeated while the estimate moved is frozen; frozen longer than
    # encoder_bridge_s it is an encoder fault (latched with supervision.latch)
    frozen = nm(
        "z_frozen",
        encoder_frozen(th, z, x["z_meas_prev_m"], motion, zh2, innov, x["z_frozen_n"], z_finite),
    )
    frozen_n = ca.if_else(frozen, ca.fmin(x["z_frozen_n"] + 1.0, AGE_MAX), 0.0)
    z_fault = nm(
        "z_fault",
        ca.logic_or(ca.logic_and(latch, x["z_fault"] != 0.0), frozen_n >= th.z_bridge_n),
    )
    # the innovation gate: what the encoder count and an unmodelled jerk explain, widening with
    # every rejected sample (spikes below the physics bound never reach the gains)
    z_gate = encoder_gate(th, z_age)
    usable = _all([z_finite, z_possible, ca.logic_not(frozen), ca.logic_not(z_fault)])
    z_ok = nm("z_ok", ca.logic_and(usable, ca.fabs(innov) <= z_gate))
    # once the physics bound spans the whole operating range, the rig could be anywhere in it:
    # the prediction no longer constrains the sample, so the estimate re-acquires it (a lasting
    # glitch that was accepted is left behind, not predicted forever); never a frozen one
    # (the physics bound only where it decides: a sample the gate rejected; a select on that
    # known-early condition lets the printer guard the bound's work, the same flag)
    z_reacq = ca.if_else(
        ca.logic_and(usable, ca.logic_not(z_ok)), z_bound >= c.z_max_m - c.z_min_m, 0.0
    )
    # a sample accepted after n = age + 1 predicted ones moves the position estimate to it.
    # Its innovation is what the prediction missed over n samples (at most the physics bound
    # of one sample is taken): a velocity error explains it as innov / (n Ts), which the
    # velocity takes (never more than the one-sample gain L2); the acceleration keeps its
    # prediction.  The gains are for a one-sample innovation: on an n-sample one they kick
    # the velocity by L2 Ts n times too much and the acceleration by L3 ~ (1 - zeta)^3 / Ts^2,
    # so a fast estimator's prediction would run away faster than the gate widens and every
    # later sample be rejected (a genuine motion the gate rejected, e.g. a hand-over while
    # moving, is still caught within a few samples)
    zd1_u = ca.if_else(ref_ok, zd1, 0.0)
    zd2_u = ca.if_else(ref_ok, zd2, 0.0)
    z_jump = ca.logic_and(z_ok, z_age > 0.0)
    L = g["vel_gain"]
    b1 = a_pl * T * T + z_base
    inn_c = ca.if_else(z_jump, ca.fmin(ca.fmax(innov, -b1), b1), innov)
    gain_on = ca.if_else(z_ok, 1.0, 0.0)
    l_vel = ca.if_else(z_jump, ca.fmin(L[1], th.inv_T / (z_age + 1.0)), L[1])
    l_acc = ca.if_else(z_jump, 0.0, L[2])
    zh_c = [
        eb + gain_on * L[0] * inn_c,
        zb1 + gain_on * l_vel * inn_c,
        zb2 + gain_on * l_acc * inn_c,
    ]
    zh_c[0] = ca.if_else(z_jump, z - zd_u, zh_c[0])
    # a frozen reading is bridged by dead reckoning: the motion the estimate had, on the
    # reference's acceleration.  Extrapolating the acceleration estimate instead would carry
    # its quantisation noise (l1 gain ~ L3, growing with the cube of the estimator's bandwidth:
    # 0.4 m/s^2 per count at -740 1/s) into the bridged position, quadratically in time
    zh_c[2] = ca.if_else(frozen, zd2_u, zh_c[2])
    # the estimate stays within what the rig can do (projection onto the velocity and
    # acceleration bounds; inactive in any motion the rig performs)
    zh_c[1] = ca.fmin(ca.fmax(zh_c[1], -v_pl), v_pl)
    zh_c[2] = ca.fmin(ca.fmax(zh_c[2], -a_pl), a_pl)
    # re-acquired: the motion starts at the reference's, as in a state reset
    zh_r = [z - zd_u, zd1_u, zd2_u]
    zh_n = [ca.if_else(z_reacq, a, b) for a, b in zip(zh_r, zh_c, strict=True)]
    # an encoder fault: dead reckoning, the trolley follows the reference with the error it had
    # (the acceleration estimate would otherwise be extrapolated into a drift).  The stored
    # velocity estimate is held, so the observer's outputs (rho + H zdot, held with rho) keep
    # the disturbance force they had: the law takes the reference's velocity instead
    zh_n = [ca.if_else(z_fault, a, b) for a, b in zip([eh, zh1, zd2_u], zh_n, strict=True)]
    z_pred = ca.if_else(z_fault, zd_u + eh, zd_u + eb)
    z_used = nm("z_used_m", ca.if_else(ca.logic_or(z_ok, z_reacq), z, z_pred))
    zdot_obs = zh_n[1]
    zdot_hat = nm("zdot_hat_m_per_s", ca.if_else(z_fault, zd1_u, zdot_obs))
    return PositionEstimate(
        zd_u=zd_u,
        zd1_u=zd1_u,
        z_possible=z_possible,
        frozen=frozen,
        frozen_n=frozen_n,
        z_fault=z_fault,
        usable=usable,
        z_ok=z_ok,
        z_reacq=z_reacq,
        zh_n=zh_n,
        z_used=z_used,
        zdot_obs=zdot_obs,
        zdot_hat=zdot_hat,
    )
