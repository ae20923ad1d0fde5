"""Layouts, phases and status bits of the start-up sequence: one definition for the math and the C.

The start-up (:mod:`pamgen.model.startup`) is a state machine of its own, called at the loop rate
before the controller runs: its state, output and configuration structs
(``<prefix>_startup_state_t``, ``_output_t``, ``_config_t``) are printed from the layouts here,
its status word and phase numbers from :data:`STATUS_BITS` and :data:`PHASES`.  They are separate
from the controller step's (:mod:`pamgen.model.signals`): the start-up's status bits are not the
step's bits.
"""

from __future__ import annotations

from pamgen.model.signals import Signal

#: the start-up's state, carried from sample to sample (caller-owned in C)
STATE: tuple[Signal, ...] = (
    Signal("phase", "1", "phase of the sequence (PAM_STARTUP_PHASE_*)"),
    Signal("samples", "1", "samples since the sequence began (the time-out counts them)"),
    Signal("phase_samples", "1", "samples since the present phase began"),
    Signal("z_hat_m", "m", "estimated position"),
    Signal("zdot_hat_m_per_s", "m/s", "estimated velocity"),
    Signal("zddot_hat_m_per_s2", "m/s^2", "estimated acceleration"),
    Signal("z_ref_m", "m", "reference position of the start-up's position loop"),
    Signal("zdot_ref_m_per_s", "m/s", "reference velocity of the start-up's position loop"),
    Signal(
        "force_int_N",
        "N",
        "integral force of the position loop; while lifting off, the force the muscle is ramped to",
    ),
    Signal("p_target_Pa", "Pa", "pressure target while the brake or a support holds, absolute"),
    Signal(
        "p_ceiling_Pa",
        "Pa",
        "highest pressure the start-up asks for: pressure_max, or the pressure the muscle held "
        "at the start if higher (never raised beyond what it had), absolute",
    ),
    Signal("z_anchor_m", "m", "position when the present phase began (probe, lift-off)"),
    Signal("z_goal_m", "m", "position the sequence hands over at"),
    Signal("z_start_m", "m", "first valid position (the upper guard is above it)"),
    Signal("probes", "1", "brake probes done"),
    Signal(
        "settle_samples", "1", "consecutive samples that passed the present phase's settling test"
    ),
    Signal("faults", "1", "latched fault bits (PAM_STARTUP_FAULT_*)"),
)

#: what the start-up commands in one sample
OUTPUT: tuple[Signal, ...] = (
    Signal("valve_V", "V", "valve set-point voltage (the safe voltage unless a loop runs)"),
    Signal("brake", "1", "1: engage the holding brake, 0: release it"),
    Signal("phase", "1", "phase after this sample (PAM_STARTUP_PHASE_*)"),
    Signal(
        "z_hold_m",
        "m",
        "position handed over: the reference of the controller from the hand-over on",
    ),
    Signal("pressure_des_Pa", "Pa", "pressure the start-up's loops ask for, absolute"),
    Signal("force_des_N", "N", "muscle force the position loop asks for"),
    Signal("vel_est_m_per_s", "m/s", "estimated velocity"),
)

#: settings of the sequence: name, unit, meaning (defaults: pamgen.model.startup.default_config)
CONFIG: tuple[Signal, ...] = (
    Signal(
        "brake_fitted",
        "1",
        "1: a holding brake on the brake output, engaged at power-on; 0: none",
    ),
    Signal("z_goal_min_m", "m", "lowest hand-over position (a start below it is lifted to it)"),
    Signal(
        "z_goal_max_m",
        "m",
        "highest hand-over position (a start above it is lowered to it): inside the range, "
        "where pressure_max holds the load with the hold band's margin",
    ),
    Signal(
        "lift_speed_m_per_s",
        "m/s",
        "speed of the start-up's moves (at most controller.range_return_speed_m_per_s)",
    ),
    Signal("timeout_s", "s", "the hand-over must happen within this time, else a fault"),
)

#: phases: (name, number, meaning)
PHASES: tuple[tuple[str, int, str], ...] = (
    ("START", 0, "observing the sensors at the safe voltage, brake engaged"),
    ("WAIT_SENSORS", 1, "a reading is invalid: safe voltage, brake engaged, until it is valid"),
    ("PRESSURISE", 2, "braked: the pressure is brought to the target that holds the load"),
    ("PROBE", 3, "braked: the brake is released briefly, valve closed, to test the balance"),
    ("LIFTOFF", 4, "on a support: the muscle force is ramped until the trolley lifts off"),
    ("MOVE", 5, "the position loop moves the trolley to the hand-over position"),
    ("SETTLE", 6, "the position loop holds the hand-over position until the trolley rests"),
    ("DONE", 7, "handed over: the controller runs (pam_ctrl_step); the start-up commands nothing"),
    ("FAULT", 8, "stopped: safe voltage, brake engaged; pam_startup_init starts again"),
)

#: status bits of pam_startup_step: (name, value, meaning); FAULT_* bits latch in FAULT
STATUS_BITS: tuple[tuple[str, int, str], ...] = (
    ("DONE", 1, "handed over (this sample or before): run pam_ctrl_step from this sample on"),
    ("BRAKE_ENGAGED", 2, "the brake output is engaged"),
    (
        "WAIT_SENSORS",
        4,
        "a reading is invalid (non-finite, pressure outside (0, pressure_valid_max], a "
        "position no rig can have): safe voltage this sample",
    ),
    ("FAULT_TIMEOUT", 8, "no hand-over within timeout_s"),
    (
        "FAULT_HOLD",
        16,
        "the load cannot be balanced within [pressure_min, pressure_max]: the lift-off force "
        "or a probe's correction lies beyond it, or the probes did not converge",
    ),
    (
        "FAULT_PRESSURE_BAND",
        32,
        "unbraked at rest with a pressure above the rest band at the start, or outside the "
        "hold band after settling (pam_startup_start_ok): a sensor or the model's load is "
        "wrong, and pam_ctrl_init would refuse it",
    ),
    ("FAULT_RANGE", 64, "the trolley rose more than 1 mm above z_max and its start"),
    ("FAULT_BRAKE", 128, "the engaged brake let the trolley move"),
    (
        "FAULT_REFUSED",
        256,
        "pam_ctrl_init refused the hand-over, so the start condition and pam_ctrl_init "
        "disagree (they are built not to); the controller's state is its not-started state",
    ),
)


def phase(name: str) -> int:
    """Number of the phase ``name`` (one of :data:`PHASES`)."""
    for n, k, _ in PHASES:
        if n == name:
            return k
    raise KeyError(name)


def status_bit(name: str) -> int:
    """Value of the status bit ``name`` (one of :data:`STATUS_BITS`)."""
    for n, bit, _ in STATUS_BITS:
        if n == name:
            return bit
    raise KeyError(name)


#: every FAULT_* bit
FAULT_MASK = sum(bit for n, bit, _ in STATUS_BITS if n.startswith("FAULT_"))
