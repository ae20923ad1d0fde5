"""The kernel specifications: which symbolic function becomes which C function, with what arguments.

One source for every C prototype of the generated API: the kernels' signatures and their
per-argument documentation come from the :class:`pamgen.codegen.kernels.KernelSpec` built here, and
the hand-written runtime functions' (``codegen/runtime/``) from
:func:`pamgen.codegen.runtime_specs.runtime_specs`; the
headers print them, the runtime C files are checked against them at generation.

**Argument order** (the one convention of the C API; docs/codegen.md, "One source for every
fact"): constants first (``prm``, then ``gains`` or ``derived``), then the inputs of the
sample (the state carried from sample to sample, the measurement, the reference, arrays,
scalars by value: the order in which the equations consume them), then the outputs, each
written through a pointer.  An argument updated in place (``state`` of ``pam_ctrl_step``)
stands at its input position.  Functions without parameters (the planner) start with their
inputs.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import casadi as ca

from pamgen.codegen.hoist import Hoisted, hoist
from pamgen.codegen.kernels import (
    CArg,
    KernelSpec,
    Naming,
    array_arg,
    gains_arg,
    params_arg,
    scalar_in,
    scalar_out,
    signal_arg,
)
from pamgen.codegen.spec_args import (
    controller_state_arg,
    meas_arg,
    ref_arg,
    source_name,
    state_arg,
)
from pamgen.codegen.specs_governor import GOVERNOR_STEP_SPECS, GovernorHoisted, governor_specs
from pamgen.codegen.specs_plant import plant_specs
from pamgen.core.progress import StepFn, noop
from pamgen.model import controller_step as cs
from pamgen.model import signals as sg
from pamgen.model.casadi_graph import input_symbols
from pamgen.model.controller_kernels import build_kernels, output_voltage
from pamgen.model.controller_state import ack_state, start_state
from pamgen.model.gains import gain_size, gains_status_function
from pamgen.model.governor import governor_initial_state, governor_step
from pamgen.model.governor_kernels import build_governor
from pamgen.model.measured_flow import VALVE_FLOW, measured_flow_capacity
from pamgen.model.parameters import RigParams


class StepConstants(NamedTuple):
    """The step's kernels with their parameter-only work hoisted (:func:`derived_constants`).

    Attributes
    ----------
    update : Hoisted
        ``ctrl_update`` with the work on ``prm`` and ``gains`` alone moved into
        ``update.init(prm, gains) -> derived`` (:func:`pamgen.codegen.hoist.hoist`: the same
        operations, so the same values as ``ctrl_update``).
    derive : casadi.Function
        ``gains_derive(prm, gains) -> derived``: the derived constants of every hoisted
        kernel, in the order of these attributes.
    gains_all : casadi.Function
        ``gains_compute(prm) -> (gains, derived)``.
    governor, valve_flow, output, governor_rest, governor_idle : Hoisted or None
        The governor's printed kernel (``step_with_flow``), ``valve_flow``, ``ctrl_output``
        and the governor's tests at rest and idle likewise, each's derived constants after
        the one before (None without the governor).
    """

    update: Hoisted
    derive: ca.Function
    gains_all: ca.Function
    governor: Hoisted | None
    valve_flow: Hoisted | None
    output: Hoisted | None
    governor_rest: Hoisted | None
    governor_idle: Hoisted | None


def with_gains(fn: ca.Function) -> ca.Function:
    """``fn(prm, ...)`` as ``fn(prm, gains, ...)``, the gains unread.

    A kernel of the parameters alone whose parameter-only work is hoisted into
    ``gains->derived`` like the others'.
    """
    gains = ca.SX.sym("gains", gain_size())
    syms = input_symbols(fn)
    return ca.Function(
        fn.name(),
        [syms[0], gains, *syms[1:]],
        fn.call(syms),
        [fn.name_in(0), "gains", *fn.name_in()[1:]],
        fn.name_out(),
        {"live_variables": False},
    )


def derived_constants(k: Any, gov: Any = None) -> StepConstants:
    """The controller step split into derived constants and the per-sample rest.

    Parameters
    ----------
    k : ControllerKernels
        The symbolic kernels (:func:`pamgen.model.controller_kernels.build_kernels`).
    gov : GovernorKernels, optional
        The reference governor (:func:`pamgen.model.governor_kernels.build_governor`): with it the
        governor's printed kernel, ``valve_flow`` and ``ctrl_output`` are hoisted too, their
        derived constants after the update's.

    Returns
    -------
    StepConstants
        The hoisted kernels and the functions of their derived constants.
    """
    upd = hoist(k.update_traced, (0, 1), 2, "gains_derive")
    prm = ca.SX.sym("prm", k.gains.sparsity_in(0))
    gains = ca.SX.sym("gains", k.gains.sparsity_out(0))
    rest: list[Hoisted | None] = [None, None, None, None, None]
    if gov is not None:
        rest = [
            hoist(gov.step_with_flow, (0, 1), 2, "governor_derive"),
            hoist(k.valve_flow, (0, 1), 2, "valve_flow_derive"),
            hoist(with_gains(k.output), (0, 1), 2, "output_derive"),
            hoist(gov.rest, (0, 1), 2, "governor_rest_derive"),
            hoist(gov.idle, (0, 1), 2, "governor_idle_derive"),
        ]
    parts = [upd.init(prm, gains)] + [h.init(prm, gains) for h in rest if h is not None]
    derive = ca.Function(
        "gains_derive", [prm, gains], [ca.vertcat(*parts)], ["prm", "gains"], ["derived"],
        {"live_variables": False},
    )  # fmt: skip
    g = k.gains(prm)
    gains_all = ca.Function(
        "gains_compute", [prm], [g, derive(prm, g)], ["prm"], ["gains", "derived"],
        {"live_variables": False},
    )  # fmt: skip
    return StepConstants(upd, derive, gains_all, *rest)


def with_governor_init(law: ca.Function, gov: Any, name: str) -> ca.Function:
    """``law`` (``ctrl_init`` or ``ctrl_ack``) with the governor's init appended to its state.

    The governor starts from the call's measurement and reference (``ref_governor_init``)
    whatever the law decides: a refused start leaves the state not started, in which
    ``pam_ctrl_step`` runs neither, and the next successful init or ack starts both again.
    """
    syms = input_symbols(law)
    outs = law.call(syms)
    by = dict(zip(law.name_in(), syms, strict=True))
    gov_state = gov.init(*(by[n] for n in gov.init.name_in()))
    return ca.Function(
        name,
        syms,
        [ca.vertcat(outs[0], gov_state), *outs[1:]],
        law.name_in(),
        law.name_out(),
        {"live_variables": False},
    )


def kernel_specs(
    params: RigParams, nm: Naming, step: StepFn = noop
) -> tuple[dict[str, KernelSpec], object]:
    """Every generated kernel: its symbolic function, C name, arguments and their documentation.

    Parameters
    ----------
    params : RigParams
        Validated parameter set (what it fixes at generation time is baked into the kernels).
    nm : Naming
        Prefix-derived names.
    step : callable, optional
        Progress callback, called twice.

    Returns
    -------
    specs : dict of str to KernelSpec
        Key (the templates' ``kernels.<key>``) to spec.
    kernels : ControllerKernels
        The controller's symbolic kernels (:func:`pamgen.model.controller_kernels.build_kernels`).
    """
    step("derive the controller (SymPy, CasADi)")
    k = build_kernels(params)
    step("plant and planner kernels")
    gains_in = gains_arg(
        nm, True, f"gains and derived constants ({nm.p}_gains_compute or {nm.p}_gains_derive)"
    )
    gains_io = gains_arg(nm, False, "gains read; derived[] written")
    gov = build_governor(params)
    upd, derive, _, gh, fh, oh, rh, ih = derived_constants(k, gov)
    assert gh is not None and fh is not None and oh is not None and rh is not None
    assert ih is not None
    # each kernel's derived constants, in StepConstants' order
    slices, n_before = [], 0
    for h in (upd, gh, fh, oh, rh, ih):
        slices.append(
            CArg("", "gains", [f"gains->derived[{n_before + i}]" for i in range(h.n_derived)])
        )
        n_before += h.n_derived
    derived, gov_derived, flow_derived, out_derived, rest_derived, idle_derived = slices

    def valve_flow(const: bool, doc: str) -> CArg:
        return array_arg(nm, "valve_flow", "N_VALVE_FLOW", len(VALVE_FLOW), const, doc)

    flow_doc = (
        f"the valve's full inflow (>= 0) and outflow (<= 0) at the measured pressure "
        f"({nm.p}_kernel_valve_flow of this sample's measurement): " + ", ".join(VALVE_FLOW)
    )
    gov_specs = governor_specs(
        nm,
        gov,
        GovernorHoisted(gh, rh, ih, gov_derived, rest_derived, idle_derived),
        gains_in,
        valve_flow(True, flow_doc),
    )
    specs = {
        "gains": KernelSpec(
            "kernel_gains",
            "Gains of eq. (27), (33), (37), the exactly discretised observer and the "
            "plausibility bounds from the parameters, and whether the design parameters obey "
            "their sign rules (the kernel pam_gains_compute is made of).",
            gains_status_function(),
            [params_arg(nm)],
            [
                gains_arg(nm, False, "gains written (derived[] not: pam_gains_derive)"),
                scalar_out(nm, "design_ok", "1 when the design parameters obey their rules [1]"),
            ],
            source=source_name(gains_status_function),
            guard_regions=False,  # run once, at init
        ),
        "derive": KernelSpec(
            "gains_derive",
            "The derived constants of pam_kernel_ctrl_update, pam_kernel_ref_governor, "
            "pam_kernel_valve_flow and pam_kernel_ctrl_output (gains->derived, in that order): "
            "everything the step computes from the parameters and the gains alone. Call after "
            "changing a gain or a parameter by hand; pam_gains_compute calls it.",
            derive,
            [params_arg(nm), gains_io],
            [CArg("", "gains", [b for arg in slices for b in arg.bindings])],
            source=f"hoist.hoist of {source_name(cs.sample_step)}, {source_name(governor_step)}, "
            f"{source_name(measured_flow_capacity)} and {source_name(output_voltage)}",
            guard_regions=False,  # run once, at init
        ),
        "update": KernelSpec(
            "kernel_ctrl_update",
            "Controller sample up to the effective valve voltage (the parameter-only work read "
            "from gains->derived): one headed section per equation, named results as in the "
            "model.",
            upd.step,
            [
                params_arg(nm),
                gains_in,
                derived,
                state_arg(nm, "state", True, "controller state of the previous sample"),
                meas_arg(nm),
                ref_arg(nm),
                valve_flow(
                    True, flow_doc + ": the flow limits while the pressure reading is accepted"
                ),
            ],
            [
                scalar_out(
                    nm,
                    "e_V",
                    "effective voltage beyond the dead zone that delivers the commanded flow [V] "
                    "(zero on a fault)",
                ),
                state_arg(nm, "state_next", False, "state of the next sample (may be state)"),
                signal_arg(nm, "output", sg.DIAG, "out", False, "diagnostics (zero on a fault)"),
                scalar_out(nm, "status", "status bits of the update (PAM_STATUS_*), as a real"),
                scalar_out(nm, "direct", "1: use u_direct, not e_V (fault, range return)"),
                scalar_out(nm, "u_direct", "the directly chosen voltage [V]"),
            ],
            inplace={1: 3},
            trace=k.update_trace,
            source=source_name(cs.sample_step),
        ),  # state_next may be the state itself
        **{k: gov_specs[k] for k in GOVERNOR_STEP_SPECS},
        "valve_flow": KernelSpec(
            "kernel_valve_flow",
            "The valve's full inflow and outflow at the measured pressure (the reading "
            "corrected by the sensor's offset; a non-finite one counts as pressure_max): "
            f"{nm.p}_ctrl_step computes it once per sample for {nm.p}_kernel_ref_governor and "
            f"{nm.p}_kernel_ctrl_update.",
            fh.step,
            [params_arg(nm), gains_in, flow_derived, meas_arg(nm)],
            [valve_flow(False, flow_doc)],
            source=source_name(measured_flow_capacity),
        ),
        "governor_init": gov_specs["governor_init"],
        "output": KernelSpec(
            "kernel_ctrl_output",
            "The update's effective voltage carried across the dead zone (or the direct voltage), "
            "voltage limits and final status.",
            oh.step,
            [
                params_arg(nm),
                gains_in,
                out_derived,
                scalar_in(nm, "e_V", "effective voltage of pam_kernel_ctrl_update [V]"),
                scalar_in(nm, "status_in", "status bits of pam_kernel_ctrl_update"),
                scalar_in(nm, "direct", "1: use u_direct (pam_kernel_ctrl_update)"),
                scalar_in(nm, "u_direct", "the directly chosen voltage [V]"),
            ],
            [
                scalar_out(nm, "valve_V", "valve set-point voltage within its limits [V]"),
                scalar_out(nm, "status_out", "final status bits, VALVE_SATURATED included"),
            ],
            source=source_name(output_voltage),
        ),
        "init": KernelSpec(
            "kernel_ctrl_init",
            "Initialise the state at a hand-over (the kernel of pam_ctrl_init): from the first "
            "measurement and reference, with the model trusted (disturbance estimate 0, force "
            "estimate the measured force), and the reference governor's (transparent: at the "
            "reference). Refuses (status non-zero, the not-started state written) a reading "
            "outside validity and, at rest and unbraked, a pressure that does not hold the load "
            "(PAM_START_*); a reference outside the range or beyond the rig's kinematic bounds "
            "counts as rest at the measured position.",
            with_governor_init(k.init, gov, "kernel_ctrl_init"),
            [
                params_arg(nm),
                gains_in,
                meas_arg(nm),
                ref_arg(nm),
                scalar_in(nm, "braked", "non-zero: a brake holds the load [1]"),
            ],
            [
                controller_state_arg(
                    nm, "state", False, "the initial state (not started when refused)"
                ),
                scalar_out(
                    nm, "status", "the PAM_START_* bits that refused, as a real (0: started)"
                ),
            ],
            source=f"{source_name(start_state)} and {source_name(governor_initial_state)}",
        ),
        "ack": KernelSpec(
            "kernel_ctrl_ack",
            "Acknowledge a latched sensor fault (the kernel of pam_ctrl_ack): with the checks "
            "of pam_ctrl_init, and an encoder fault refused while the encoder still repeats the "
            "reading it froze at; acknowledged, the state starts afresh from this sample (the "
            "governor's as at pam_ctrl_init).",
            with_governor_init(k.ack, gov, "kernel_ctrl_ack"),
            [
                params_arg(nm),
                gains_in,
                state_arg(nm, "state", True, "the current state"),
                meas_arg(nm),
                ref_arg(nm),
                scalar_in(nm, "braked", "non-zero: a brake holds the load [1]"),
            ],
            [
                controller_state_arg(
                    nm, "state_next", False, "the state after the call (may be state)"
                ),
                scalar_out(nm, "status", "0 or the PAM_START_* bits that refused, as a real"),
            ],
            inplace={0: 2},
            source=f"{source_name(ack_state)} and {source_name(governor_initial_state)}",
        ),
        **plant_specs(nm),
    }
    return specs, k
