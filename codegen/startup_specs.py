"""The start-up's C functions: which symbolic function becomes which, with what arguments.

The counterpart of :mod:`pamgen.codegen.specs` for ``<prefix>_startup.c``/``.h``: the kernels
printed from :mod:`pamgen.model.startup_kernels` and the hand-written ``<prefix>_startup_step``
(codegen/runtime/startup_runtime.c).  The argument order is the API's (docs/codegen.md):
constants (``prm``, ``gains``, ``cfg``), then the state, the measurement, then the outputs.
"""

from __future__ import annotations

from pamgen.codegen.kernels import (
    CArg,
    KernelSpec,
    Naming,
    RuntimeFn,
    gains_arg,
    params_arg,
    scalar_in,
    scalar_out,
    signal_arg,
)
from pamgen.codegen.spec_args import meas_arg, source_name
from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.parameters import RigParams
from pamgen.model.startup import start_condition
from pamgen.model.startup_kernels import build_startup_kernels, start_condition_function
from pamgen.model.startup_step import startup_sample


def _cfg(nm: Naming, const: bool = True, doc: str = "") -> CArg:
    text = doc or f"settings ({nm.p}_startup_default_config)"
    return signal_arg(nm, "startup_config", ss.CONFIG, "cfg", const, text)


def _state(nm: Naming, name: str, const: bool, doc: str) -> CArg:
    return signal_arg(nm, "startup_state", ss.STATE, name, const, doc)


def startup_kernel_specs(params: RigParams, nm: Naming) -> dict[str, KernelSpec]:
    """Every generated kernel of ``<prefix>_startup.c``.

    Parameters
    ----------
    params : RigParams
        Validated parameter set (its valve law is baked in).
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to KernelSpec
        Key (the templates' ``kernels.<key>``) to spec.
    """
    k = build_startup_kernels(params)
    p = nm.p
    gains = gains_arg(nm, True, f"gains ({p}_gains_compute): the velocity estimator's and bounds")
    return {
        "startup_update": KernelSpec(
            "kernel_startup_update",
            "One sample of the start-up sequence: the velocity estimate, the phase's decision "
            "and its loop (pressure loop, brake probe, lift-off ramp, PID position loop), the "
            "controller's bumpless initial state for the hand-over.",
            k.update,
            [
                params_arg(nm),
                gains,
                _cfg(nm),
                _state(nm, "state", True, "start-up state of the previous sample"),
                meas_arg(nm),
            ],
            [
                _state(nm, "state_next", False, "state of the next sample (may be state)"),
                signal_arg(nm, "startup_output", ss.OUTPUT, "out", False, "the commands"),
                scalar_out(nm, "status", f"status bits ({nm.P}_STARTUP_*), as a real"),
                scalar_out(nm, "handover", "1 in the sample of the hand-over, else 0"),
                signal_arg(
                    nm,
                    "state",
                    sg.STATE,
                    "ctrl_state",
                    False,
                    "the controller's state for the hand-over (prior: the load at rest under "
                    "closed loop)",
                ),
            ],
            inplace={0: 3},
            source=source_name(startup_sample),
        ),
        "startup_init": KernelSpec(
            "startup_init",
            f"The power-on state of the start-up sequence (phase {nm.P}_STARTUP_PHASE_START). "
            "Call once before the first sample; again to start the sequence anew after a fault.",
            k.init,
            [params_arg(nm)],
            [_state(nm, "state", False, "the power-on state")],
            source="model.startup_kernels.build_startup_kernels",
        ),
        "startup_config": KernelSpec(
            "startup_default_config",
            "The default settings of the start-up for a parameter set: no brake, hand-over "
            "positions 2 % of the stroke inside the range and no higher than pressure_max holds "
            "the load with the hold band's margin, moves at half the range-return speed, a 10 s "
            "time-out. Set brake_fitted to 1 on a rig with a holding brake.",
            k.config,
            [params_arg(nm)],
            [_cfg(nm, False, "the default settings")],
            source="model.startup.default_config",
        ),
        "startup_start_ok": KernelSpec(
            "startup_start_ok",
            "The start condition: the readings are valid (finite, the pressure in (0, "
            "pressure_valid_max], a position a rig can have) and, unless braked, the measured "
            "force (p - p0) A(z) lies within supervision.hold_band m g of the weight. It is "
            f"{p}_ctrl_init's refusal for a reference at rest (the same expression): ok is 1 "
            f"exactly when {p}_ctrl_init would start. The start-up hands over only when it "
            "holds, unbraked.",
            start_condition_function(),
            [
                params_arg(nm),
                meas_arg(nm),
                scalar_in(nm, "braked", "1 when the brake holds the trolley, else 0 [1]"),
            ],
            [scalar_out(nm, "ok", "1 when a start may happen, else 0 [1]")],
            source=source_name(start_condition),
        ),
    }


def startup_runtime_specs(nm: Naming) -> dict[str, RuntimeFn]:
    """The hand-written runtime function of ``<prefix>_startup.c`` (codegen/runtime/).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to RuntimeFn
        C name (without prefix) to its prototype and documentation.
    """
    p, P = nm.p, nm.P
    return {
        "startup_step": RuntimeFn(
            "startup_step",
            "unsigned int",
            [
                ("in", params_arg(nm)),
                ("in", gains_arg(nm, True, f"gains and derived constants ({p}_gains_compute)")),
                ("in", _cfg(nm)),
                ("in,out", _state(nm, "state", False, "start-up state, updated in place")),
                ("in", meas_arg(nm)),
                (
                    "out",
                    signal_arg(
                        nm,
                        "state",
                        sg.STATE,
                        "ctrl",
                        False,
                        f"the controller's state, written in the sample of the hand-over only ("
                        f"{p}_ctrl_init, then the bumpless prior)",
                    ),
                ),
                ("out", signal_arg(nm, "startup_output", ss.OUTPUT, "out", False, "the commands")),
            ],
            "One sample of the start-up sequence, from power-on until the hand-over: call once "
            f"per sample period before the controller runs, write out->valve_V to the valve and "
            f"out->brake to the brake. In the sample that returns {P}_STARTUP_DONE first it "
            f"calls {p}_ctrl_init (unbraked) with a reference at rest at out->z_hold_m and sets "
            "*ctrl to the controller's bumpless initial state; from that sample on run "
            f"{p}_ctrl_step (its valve command replaces out->valve_V, its "
            f"{P}_STATUS_BRAKE_REQUEST bit out->brake) with a reference that starts at rest at "
            f"out->z_hold_m. Should {p}_ctrl_init refuse, the sequence stops with "
            f"{P}_STARTUP_FAULT_REFUSED and *ctrl is its not-started state.",
            f"the status bits ({P}_STARTUP_*)",
        ),
    }
