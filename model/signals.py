"""Signal layouts of the controller step: one definition for the math, the C structs and tests.

Each layout is a tuple of ``(name, unit, doc)``; the generated C structs use the names as field
names, so ``state.rho_dis_N`` in Python is ``st->rho_dis_N`` in C.  The status bits are defined
once here and used by the math (:mod:`pamgen.model.controller_step`), the C header and the tests.
"""

from __future__ import annotations

from typing import NamedTuple


class Signal(NamedTuple):
    """One scalar signal: name (a C identifier with its unit), unit, meaning."""

    name: str
    unit: str
    doc: str


#: controller state carried from sample to sample (caller-owned in C)
STATE: tuple[Signal, ...] = (
    Signal("rho_dis_N", "N", "observer state rho_1 (eq. 31); F_dis_hat = rho_1 + H2 zdot_hat"),
    Signal("rho_force_N", "N", "observer state rho_2 (eq. 31); F_m_hat = rho_2 + H4 zdot_hat"),
    Signal(
        "z_err_hat_m",
        "m",
        "estimated position minus the reference position of the same sample",
    ),
    Signal("zdot_hat_m_per_s", "m/s", "estimated velocity"),
    Signal("zddot_hat_m_per_s2", "m/s^2", "estimated acceleration"),
    Signal("z_ref_prev_m", "m", "reference position of the previous sample"),
    Signal("p_pred_Pa", "Pa", "predicted pressure of the next sample, absolute"),
    Signal(
        "z_age",
        "1",
        "samples since the last plausible position (-1: not initialised, re-initialise)",
    ),
    Signal("p_age", "1", "samples since the last plausible pressure"),
    Signal(
        "hys_dir",
        "1",
        "direction state h of the muscle-force hysteresis in [-1, 1] (Dahl, driven by the "
        "reference velocity; +1 contracting)",
    ),
    # --- sensor supervision (model.supervision)
    Signal("z_meas_prev_m", "m", "encoder reading of the previous sample (frozen-encoder check)"),
    Signal(
        "z_frozen_n",
        "1",
        "consecutive samples in which the encoder repeated its reading while the estimate moved",
    ),
    Signal(
        "p_allow_Pa",
        "Pa",
        "model-uncertainty allowance of p_pred_Pa: summed over the samples predicted since the "
        "last accepted pressure reading",
    ),
    Signal(
        "p_rate_env_Pa_per_s",
        "Pa/s",
        "peak envelope of the predicted pressure rate (the unmodelled-lag part of the threshold)",
    ),
    Signal("p_cusum_hi_Pa", "Pa", "CUSUM of the pressure residual, upward"),
    Signal("p_cusum_lo_Pa", "Pa", "CUSUM of the pressure residual, downward"),
    Signal("p_fault", "1", "1: pressure-sensor fault (latched, or persisting with latch 0)"),
    Signal("z_fault", "1", "1: encoder fault (latched, or persisting with latch 0)"),
    Signal(
        "sup_mode",
        "1",
        "0 tracking; 1 controlled stop, then hold; 2 hold at the safe voltage; 3 not started "
        "(the start was refused): safe voltage until an init or ack succeeds",
    ),
    Signal("stop_v_m_per_s", "m/s", "velocity of the stop reference (sup_mode 1)"),
    Signal(
        "u_cmd_V",
        "V",
        "set-point voltage of the previous sample (the step stores it after the output)",
    ),
    Signal("u_spool_V", "V", "the modelled spool position at the previous sample"),
    Signal(
        "p_step_flow_Pa",
        "Pa",
        "the part of p_pred_Pa's change that the commanded flow makes (replaced by the flow of "
        "the spool's position)",
    ),
    Signal("p_step_in_Pa", "Pa", "pressure change over one sample at the valve's full inflow"),
    Signal(
        "p_step_out_Pa", "Pa", "pressure change over one sample at the valve's full outflow (<= 0)"
    ),
)

#: the sensor supervision's part of STATE: it decides modes (thresholds, counters, latches) and
#: feeds nothing back into the loop while no threshold is crossed
SUPERVISION_STATE: tuple[str, ...] = tuple(
    s.name for s in STATE[[x.name for x in STATE].index("z_meas_prev_m") :]
)

#: the reference governor's state (:mod:`pamgen.model.governor`): the reference the tracking
#: law was given in the previous sample, the low-pass of the caller's reference and how long it
#: has fitted (caller-owned in C, after STATE in the same struct)
GOVERNOR_STATE: tuple[Signal, ...] = (
    Signal("z_gov_m", "m", "governed reference position of the previous sample"),
    Signal("zdot_gov_m_per_s", "m/s", "governed reference velocity of the previous sample"),
    Signal("zddot_gov_m_per_s2", "m/s^2", "governed reference acceleration of the previous sample"),
    Signal("z_lowpass_m", "m", "the governor's low-pass of the reference position"),
    Signal("zdot_lowpass_m_per_s", "m/s", "the governor's low-pass of the reference velocity"),
    Signal(
        "gov_blend",
        "1",
        "the governor's target: 1 the caller's reference, 0 its low-pass, between a blend",
    ),
    Signal(
        "fit_time_s",
        "s",
        "how long the caller's reference has fitted the envelope without a break (at most 0.5)",
    ),
)

#: the whole controller state (the C struct pam_state_t): the tracking law's, the governor's
CONTROLLER_STATE: tuple[Signal, ...] = STATE + GOVERNOR_STATE

#: measurements of one sample
MEAS: tuple[Signal, ...] = (
    Signal("z_m", "m", "encoder position"),
    Signal("p_Pa", "Pa", "muscle pressure, absolute"),
)

#: reference of one sample (from the trajectory planner)
REF: tuple[Signal, ...] = (
    Signal("z_m", "m", "reference position z_d"),
    Signal("zdot_m_per_s", "m/s", "reference velocity"),
    Signal("zddot_m_per_s2", "m/s^2", "reference acceleration"),
    Signal("zdddot_m_per_s3", "m/s^3", "reference jerk"),
)

#: diagnostics of one sample (all zero on a fault)
DIAG: tuple[Signal, ...] = (
    Signal("force_cmd_N", "N", "outer-loop force command F_md = F_ff - K x_hat - F_dis_hat"),
    Signal("force_des_N", "N", "desired muscle force F_d = F_md + F_com"),
    Signal("pressure_des_Pa", "Pa", "desired pressure p_d after limiting, absolute"),
    Signal("pressure_rate_cmd_Pa_per_s", "Pa/s", "pressure-rate command nu (eq. 19)"),
    Signal("mass_flow_des_kg_per_s", "kg/s", "desired mass flow (eq. 20, or the range return)"),
    Signal("force_est_N", "N", "estimated muscle force F_m_hat (reduced, eq. 32)"),
    Signal("dist_est_N", "N", "estimated disturbance force F_dis_hat (eq. 32)"),
    Signal("vel_est_m_per_s", "m/s", "estimated velocity zdot_hat"),
)

#: status bits: (name, value, meaning).  A FAULT bit commands the safe voltage for that sample;
#: P_FAULT and Z_FAULT latch when persistent (see the state machine in the generated header)
STATUS_BITS: tuple[tuple[str, int, str], ...] = (
    ("VALVE_SATURATED", 1, "the valve command is at a voltage limit"),
    ("PRESSURE_LIMITED", 2, "the desired pressure was clipped to [pressure_min, pressure_max]"),
    ("FAULT_MEAS_NONFINITE", 4, "the position reading is NaN or infinite"),
    (
        "FAULT_MEAS_RANGE",
        8,
        "the position is more than 100 strokes from the range, or outside [z_min, z_max] with "
        "the return disabled (range_return_speed 0: hold)",
    ),
    (
        "FAULT_REF",
        16,
        "the reference is non-finite, outside [z_min, z_max] or beyond the rig's kinematic bounds",
    ),
    (
        "STATE_RESET",
        32,
        "the state (non-finite or beyond 100 x the rig's bounds), or an estimate that lost its "
        "sensor, was re-initialised",
    ),
    (
        "Z_IMPLAUSIBLE",
        64,
        "the position sample missed its prediction by more than the innovation gate (or the "
        "physics bound): its prediction was used",
    ),
    (
        "P_IMPLAUSIBLE",
        128,
        "the pressure sample missed its prediction by more than the residual's threshold: its "
        "prediction was used",
    ),
    (
        "RANGE_RETURN",
        256,
        "the position is outside [z_min, z_max]: a bounded flow returns it into the range",
    ),
    # --- sensor supervision (model.supervision)
    (
        "P_FAULT",
        512,
        "pressure-sensor fault: the reading is non-finite or outside (0, pressure_valid_max] "
        "(in that sample), or it does not follow the commanded flow (stuck, frozen, gain): the "
        "predicted pressure replaces it. Persistent: latched (supervision.latch) and SAFE_STOP",
    ),
    (
        "Z_FAULT",
        1024,
        "encoder fault: frozen longer than supervision.encoder_bridge_s while the estimate "
        "moves. Latched (supervision.latch) and SAFE_STOP",
    ),
    (
        "Z_FROZEN",
        2048,
        "the encoder repeated its reading while the estimate moved by more than "
        "FROZEN_COUNTS counts: its prediction was used",
    ),
    (
        "SAFE_STOP",
        4096,
        "the safe reaction to a sensor fault runs (supervision.reaction): a controlled stop, "
        "then a hold; or the hold at the safe voltage. The caller's reference is ignored",
    ),
    (
        "BRAKE_REQUEST",
        8192,
        "engage the holding brake: the hold at the safe voltage, or a controlled stop at rest",
    ),
    # --- the reference governor (model.governor)
    (
        "REF_LIMITED",
        32768,
        "the reference is outside the rig's envelope or jumps: the law follows a governed one",
    ),
)


#: the controller's state machine, for the generated header and the docs (one text)
STATE_MACHINE_DOC = """\
Every sample is one of these. Only a persistent sensor fault latches (supervision.latch 1:
until pam_ctrl_ack or pam_ctrl_init); everything else is left by the next sane sample:

TRACKING        the closed loop (eq. 19-34). PRESSURE_LIMITED and VALVE_SATURATED may be set:
                the observer is then driven by the force the valve and the pressure limits
                let the actuator deliver (back-calculation), so nothing winds up. Errors
                beyond the recovery zone are closed at the recovery speed the valve can stop.
  + Z_IMPLAUSIBLE / P_IMPLAUSIBLE / Z_FROZEN / P_FAULT (a transient)
                a sample its prediction cannot explain: an encoder sample beyond the
                innovation gate (the count and an unmodelled jerk; widening with every
                replaced sample) or repeated while the estimate moved; a pressure reading
                beyond the residual's threshold (noise, ADC step, model allowance), or
                non-finite or outside (0, pressure_valid_max] (P_FAULT in that sample). The
                prediction replaces it and tracking goes on: the estimate never leaves the
                rig's velocity and acceleration bounds. A lasting position jump is
                re-acquired once the physics bound spans the range; a pressure reading
                rejected longer than supervision.pressure_bridge_s is persistent.
  + REF_LIMITED the caller's reference does not fit the rig's envelope (a pressure beyond
                the limits, more flow than the valve gives at the measured pressure, a jump,
                a position outside the range): the law follows the governor's reference,
                which stays inside the envelope and rejoins the caller's once it fits.
                Never with SAFE_STOP (the reference is then ignored; the governor restarts
                at rest at the stop's reference and joins the caller's once tracking
                resumes).
  + STATE_RESET the state was non-finite, beyond 100 times what the rig can do, or never
                initialised: it was re-initialised from this sample, bumplessly (the force
                estimate starts at the force the reference needs, the disturbance at its
                difference to the measured force). Also set when the position bound has
                widened to the whole range without a plausible sample: the estimate
                re-acquires the measurement.
RETURNING       RANGE_RETURN: the position is outside [z_min, z_max], where the model does not
                hold. The commanded flow moves the trolley back at range_return_speed (vent
                above, fill below, never beyond the pressure limits); the observer holds. Back
                in the range, tracking resumes.
FAULT           a FAULT bit: a non-finite position (FAULT_MEAS_NONFINITE); a position no rig
                can have (more than 100 strokes from the range) or, with range_return_speed 0
                ("hold"), a position outside the range (FAULT_MEAS_RANGE); a reference that is
                non-finite, outside the range or beyond the rig's kinematic bounds
                (FAULT_REF). The safe voltage is commanded and the observer holds; the
                estimators keep predicting, so the first sane sample resumes tracking.
SAFE STOP       SAFE_STOP: a persistent sensor fault, P_FAULT (the reading does not follow the
                commanded flow: stuck, frozen, a gain change; or bridged longer than allowed)
                or Z_FAULT (frozen longer than supervision.encoder_bridge_s while the estimate
                moves). The caller's reference is ignored. supervision.reaction 0: a
                controlled stop at stop_deceleration from the estimate at detection, then a
                hold, on the sensor that still works (a pressure fault: position feedback with
                the modelled pressure; an encoder fault: the pressure loop with dead
                reckoning); BRAKE_REQUEST once at rest. reaction 1, or both sensors faulty: the
                safe voltage with BRAKE_REQUEST. Never a vent. pam_ctrl_ack leaves it (refused
                while the fault is present); with latch 0 it ends with its condition.
NOT STARTED     pam_ctrl_init refused (a reading outside validity; at rest and unbraked a
                pressure that does not hold the load): SAFE_STOP | BRAKE_REQUEST and the safe
                voltage until pam_ctrl_init or pam_ctrl_ack succeeds.\
"""


def status_bit(name: str) -> int:
    """Value of the status bit ``name`` (one of :data:`STATUS_BITS`)."""
    for n, bit, _ in STATUS_BITS:
        if n == name:
            return bit
    raise KeyError(name)


#: any of these bits: the safe voltage was commanded
FAULT_MASK = (
    status_bit("FAULT_MEAS_NONFINITE") | status_bit("FAULT_MEAS_RANGE") | status_bit("FAULT_REF")
)
#: any of these bits: the controller is not tracking the reference
NOT_TRACKING_MASK = FAULT_MASK | status_bit("RANGE_RETURN") | status_bit("SAFE_STOP")
#: the supervision's bits (model.supervision)
SUPERVISION_MASK = (
    status_bit("P_FAULT")
    | status_bit("Z_FAULT")
    | status_bit("Z_FROZEN")
    | status_bit("SAFE_STOP")
    | status_bit("BRAKE_REQUEST")
)

#: bits returned by pam_ctrl_init and pam_ctrl_ack: (name, value, meaning); 0 means started
START_BITS: tuple[tuple[str, int, str], ...] = (
    (
        "P_INVALID",
        1,
        "the pressure reading is non-finite or outside (0, pressure_valid_max]",
    ),
    (
        "Z_INVALID",
        2,
        "the encoder reading is non-finite or more than 100 strokes from the operating range",
    ),
    (
        "HOLD_BAND",
        4,
        "at rest (reference velocity and acceleration 0) and unbraked, the pressure does not "
        "hold the load: |(p - p0) A(z) - m g| > supervision.hold_band m g",
    ),
    (
        "Z_STILL_FROZEN",
        8,
        "pam_ctrl_ack only: the encoder still repeats the reading it froze at",
    ),
    (
        "PARAMS",
        16,
        "the parameters contradict what this build fixed at generation time: a non-zero "
        "muscle.hysteresis_fraction in a build without hysteresis, or another "
        "gas.heat_capacity_ratio than the one its valve flow function was fitted for",
    ),
)


def start_bit(name: str) -> int:
    """Value of the start-up bit ``name`` (one of :data:`START_BITS`)."""
    for n, bit, _ in START_BITS:
        if n == name:
            return bit
    raise KeyError(name)


def index(layout: tuple[Signal, ...], name: str) -> int:
    """Position of signal ``name`` in ``layout``.

    Parameters
    ----------
    layout : tuple of Signal
        One of STATE, MEAS, REF, DIAG.
    name : str
        Signal name.

    Returns
    -------
    int
        Index into the flat vector.
    """
    for i, sig in enumerate(layout):
        if sig.name == name:
            return i
    raise KeyError(name)
