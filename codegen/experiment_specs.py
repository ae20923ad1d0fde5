"""Which functions the generated experiment sequencer has: the printed kernel and the runtime.

``<prefix>_exp_kernel_limits`` is printed from :func:`pamgen.model.experiments.build_exp_limits`
(the creep's start and give-up voltage, the lift-off pressure limit: the parameter file's dead
zone and hold pressure); the rest is the hand-written interpreter
``codegen/runtime/experiments_runtime.c``, whose signatures are declared here once.
"""

from __future__ import annotations

from pamgen.codegen.kernels import (
    CArg,
    KernelSpec,
    Naming,
    RuntimeFn,
    array_arg,
    params_arg,
    scalar_in,
)
from pamgen.model.experiments import build_exp_limits

#: outputs of the limits kernel
LIMITS = ("creep start voltage [V]", "creep give-up voltage [V]", "lift-off pressure limit [Pa]")


def _ptr(nm: Naming, type_name: str, name: str, const: bool, doc: str) -> CArg:
    q = "const " if const else ""
    return CArg(f"{q}{nm.p}_{type_name}_t *{name}", name, [], doc, f"{nm.p}_{type_name}_t")


def _u32(name: str, doc: str) -> CArg:
    return CArg(f"uint32_t {name}", name, [name], doc)


def limits_spec(nm: Naming) -> KernelSpec:
    """The printed kernel ``<prefix>_exp_kernel_limits``."""
    return KernelSpec(
        "exp_kernel_limits",
        "Where the creep out of the dead zone starts and gives up, and the pressure by which a "
        "load must have lifted off its bottom stop: u_0; u_0 + direction (h (1 + doubt) + "
        "opening), within the voltage range; p0 + 1.5 (m g / A(0)) + 20 kPa.",
        build_exp_limits(),
        [
            params_arg(nm),
            scalar_in(nm, "direction", "+1 filling (up), -1 venting (down) [1]"),
            scalar_in(nm, "doubt", "relative doubt on the dead zone's half-width [1]"),
            scalar_in(nm, "opening", "the ramp's opening beyond the edge [V]"),
            scalar_in(nm, "mass_kg", "load [kg]"),
        ],
        [array_arg(nm, "limits", "EXP_N_LIMITS", 3, False, "; ".join(LIMITS))],
        source="model.experiments.build_exp_limits",
    )


def runtime_specs(nm: Naming) -> dict[str, RuntimeFn]:
    """The hand-written functions of ``<prefix>_experiments.c`` (codegen/runtime/)."""
    prm = params_arg(nm)
    st_out = _ptr(nm, "exp_state", "st", False, "the sequencer's state")
    return {
        "init": RuntimeFn(
            "exp_init",
            "uint32_t",
            [
                ("in", prm),
                (
                    "in",
                    _u32(
                        "first_step",
                        "program step to start at (0, or "
                        f"{nm.p}_exp_first_step(experiment) to resume)",
                    ),
                ),
                ("out", st_out),
            ],
            "Start the program at first_step. The parameters must be those the experiments "
            "were generated from (their dead zone, pressures and sample period are checked).",
            f"{nm.P}_EXP_ABORT_NONE, or {nm.P}_EXP_ABORT_PARAMS (the state then stays aborted)",
        ),
        "step": RuntimeFn(
            "exp_step",
            "uint32_t",
            [
                ("in", prm),
                ("in,out", st_out),
                (
                    "in",
                    _ptr(
                        nm,
                        "exp_input",
                        "in",
                        True,
                        "this sample's sensors and the operator's answer",
                    ),
                ),
                (
                    "out",
                    _ptr(
                        nm,
                        "exp_output",
                        "out",
                        False,
                        "valve voltage, log bytes, operator request, result",
                    ),
                ),
            ],
            f"One sample of the program: call once per sample period ({nm.P}_SAMPLE_PERIOD_US "
            "us), write out->valve_V to the valve and send out->log[0 .. n_log) to the log sink.",
            f"the result ({nm.P}_EXP_RUNNING, _WAITING, _DONE or _ABORTED)",
        ),
        "first_step": RuntimeFn(
            "exp_first_step",
            "uint32_t",
            [("in", _u32("experiment", f"{nm.P}_EXP_VALVE .. {nm.P}_EXP_FRICTION"))],
            "The first program step of an experiment (to resume after an abort).",
            "the step index (the END step when the experiment is not in the program)",
        ),
        "crc16": RuntimeFn(
            "exp_crc16",
            "uint16_t",
            [
                ("in", CArg("const uint8_t *data", "data", [], "bytes", "bytes")),
                ("in", _u32("n", "number of bytes")),
            ],
            "CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF) of a log record.",
            "the CRC",
        ),
        "ask_text": RuntimeFn(
            "exp_ask_text",
            "const char *",
            [("in", _u32("ask", f"{nm.P}_EXP_ASK_*"))],
            "What the operator is asked to do.",
            "a constant string",
        ),
        "abort_text": RuntimeFn(
            "exp_abort_text",
            "const char *",
            [("in", _u32("reason", f"{nm.P}_EXP_ABORT_*"))],
            "Why the program aborted.",
            "a constant string",
        ),
    }
