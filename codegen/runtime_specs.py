"""The hand-written runtime functions' prototypes and documentation (codegen/runtime/).

``<prefix>_controller.c``'s ``ctrl_init``, ``ctrl_step`` and the rest, the
envelope's and the gains' runtime: one source for their C prototypes, which the headers print
and the runtime C files are checked against at generation (the kernels' are in
:mod:`pamgen.codegen.specs`).
"""

from __future__ import annotations

from pamgen.codegen.kernels import (
    CArg,
    Naming,
    RuntimeFn,
    gains_arg,
    params_arg,
    scalar_in,
    signal_arg,
)
from pamgen.codegen.spec_args import meas_arg, plan_arg, ref_arg, state_arg
from pamgen.model import signals as sg


def runtime_specs(nm: Naming) -> dict[str, RuntimeFn]:
    """The hand-written runtime functions of ``<prefix>_controller.c`` (codegen/runtime/).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to RuntimeFn
        C name (without prefix) to its prototype and documentation.
    """
    real = nm.real
    prm = params_arg(nm)
    gains = gains_arg(nm, True, f"gains and derived constants ({nm.p}_gains_compute)")
    braked = CArg(
        "unsigned int braked",
        "braked",
        ["braked"],
        "non-zero: a brake holds the load, so a pressure that does not hold it is no fault",
    )
    return {
        "ctrl_init": RuntimeFn(
            "ctrl_init",
            "unsigned int",
            [
                ("in", prm),
                ("in", gains),
                ("in", meas_arg(nm)),
                ("in", ref_arg(nm)),
                ("in", braked),
                ("out", state_arg(nm, "state", False, "the initial state")),
            ],
            "Initialise the state at a hand-over, from the first measurement and reference, "
            "with the model trusted (disturbance estimate 0, force estimate the measured "
            "force). Refuses to start, returning the reasons, when a reading is outside "
            "validity (non-finite, a pressure outside (0, pressure_valid_max], a position no "
            "rig can have), or when the trolley is at rest (reference velocity and "
            "acceleration 0) and unbraked and the measured force (p - p0) A(z) is further than "
            "supervision.hold_band m g from the weight. A refused start writes the not-started "
            f"state: {nm.p}_ctrl_step then commands the safe voltage and requests the brake "
            f"until {nm.p}_ctrl_init or {nm.p}_ctrl_ack succeeds. A reference outside the range "
            "or beyond the rig's kinematic bounds counts as rest at the measured position. "
            f"{nm.p}_kernel_ctrl_init.",
            f"0 when started, else the {nm.P}_START_* bits that refused",
        ),
        "ctrl_ack": RuntimeFn(
            "ctrl_ack",
            "unsigned int",
            [
                ("in", prm),
                ("in", gains),
                (
                    "in,out",
                    state_arg(nm, "state", False, "controller state, re-started when acknowledged"),
                ),
                ("in", meas_arg(nm)),
                ("in", ref_arg(nm)),
                ("in", braked),
            ],
            "Acknowledge a latched sensor fault (P_FAULT, Z_FAULT; supervision.latch 1) or a "
            "refused start. Refused while the fault is still present: the checks of "
            f"{nm.p}_ctrl_init, and for an encoder fault an encoder that still repeats the "
            "reading it froze at; the state is then kept (the safe reaction goes on). "
            f"Acknowledged, the state starts afresh from this sample as in {nm.p}_ctrl_init: "
            "plan the next move from the measured position. Without anything to acknowledge "
            f"the state is kept and 0 returned. {nm.p}_kernel_ctrl_ack.",
            f"0 when acknowledged (or nothing was latched), else the {nm.P}_START_* bits that "
            "refused",
        ),
        "ctrl_step": RuntimeFn(
            "ctrl_step",
            "unsigned int",
            [
                ("in", prm),
                ("in", gains),
                ("in,out", state_arg(nm, "state", False, "controller state, updated in place")),
                ("in", meas_arg(nm)),
                ("in", ref_arg(nm)),
                ("out", signal_arg(nm, "output", sg.DIAG, "out", False, "valve_V and diagnostics")),
            ],
            f"One controller sample: call once per sample period ({nm.P}_SAMPLE_PERIOD_US us). "
            "Updates *state in place, writes *out. No input, however bad, produces a "
            "non-finite or out-of-limit command or a non-finite state. "
            f"{nm.p}_kernel_valve_flow, {nm.p}_kernel_ref_governor, {nm.p}_kernel_ctrl_update "
            "on the governed reference, "
            f"{nm.p}_kernel_ctrl_output.",
            f"the status bits ({nm.P}_STATUS_*, see the states above)",
        ),
        "equilibrium_pressure": RuntimeFn(
            "equilibrium_pressure",
            real,
            [
                ("in", prm),
                ("in", scalar_in(nm, "z_m", "position [m]")),
                ("in", scalar_in(nm, "mass_kg", "load [kg]")),
            ],
            "Absolute pressure that holds mass_kg at rest at z_m: p0 + m g / A(z). The target "
            f"of a start-up ramp before {nm.p}_ctrl_init (see examples/main.c). Meaningful on "
            "the operating range, where A(z) > 0.",
            "the pressure [Pa], absolute",
        ),
    }


def envelope_runtime_specs(nm: Naming) -> dict[str, RuntimeFn]:
    """The hand-written runtime function of ``<prefix>_envelope.c`` (codegen/runtime/).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to RuntimeFn
        C name (without prefix) to its prototype and documentation.
    """
    result = CArg(
        f"{nm.t('traj_check')} *result",
        "result",
        [],
        "the verdict: slowdown [1], margin [1], t_worst_s [s]",
        nm.t("traj_check"),
    )
    return {
        "traj_check": RuntimeFn(
            "traj_check",
            "int",
            [
                ("in", params_arg(nm)),
                ("in", plan_arg(nm, True, f"the plan ({nm.p}_traj_plan or {nm.p}_traj_replan)")),
                ("out", result),
            ],
            "Check a plan against the rig's envelope (docs/derivations.md, \"The rig's "
            f'envelope"): at {nm.P}_TRAJ_CHECK_POINTS uniform times and the segment starts, '
            "the pressure that holds and accelerates the load must lie in [pressure_min, "
            "pressure_max] and the mass flow that pressure history needs within the valve's "
            "full flow (a fraction of it: the rest is control authority). If it does not, the "
            f"time-scale factor is bisected {nm.P}_TRAJ_CHECK_STEPS times. Runs once per plan, "
            f"not per sample: about (1 + {nm.P}_TRAJ_CHECK_STEPS) x ({nm.P}_TRAJ_CHECK_POINTS "
            f"+ {nm.P}_TRAJ_CHECK_SEGMENTS) evaluations of the plan and the margin "
            f"({nm.p}_traj_eval, {nm.p}_kernel_move_margin).",
            f"{nm.P}_TRAJ_FITS, _SLOWER, _NEVER or _INVALID",
        ),
    }


def gains_runtime_specs(nm: Naming) -> dict[str, RuntimeFn]:
    """The hand-written runtime function of ``<prefix>_gains.c`` (codegen/runtime/).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to RuntimeFn
        C name (without prefix) to its prototype and documentation.
    """
    return {
        "gains_compute": RuntimeFn(
            "gains_compute",
            "unsigned int",
            [
                ("in", params_arg(nm)),
                ("out", gains_arg(nm, False, "gains written: every field, derived[] included")),
            ],
            "Compute the gains from a parameter set (retune for a new mass or new poles without "
            f"regenerating): {nm.p}_kernel_gains, then {nm.p}_gains_derive. Never use gains "
            f"with a non-zero status: keep the previous ones (or {nm.p}_default_gains). The "
            "rules of the parameter file (docs/parameter-file.md) are not all checked here: "
            "validate a parameter set with `pamgen gains --params FILE` before you rely on it.",
            f"0 when every gain is usable, else the {nm.P}_GAINS_* bits of what is not: a design "
            "parameter breaking its sign rule (or NaN), or a block with a gain that is not "
            "finite or not a normal number in this precision (in the float build a gain beyond "
            "FLT_MAX or below FLT_MIN counts)",
        ),
    }
