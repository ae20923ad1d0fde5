"""The reference governor's kernel specifications (:func:`governor_specs`).

The governor's step, its tests of being idle and at rest, its outputs at rest and its state at
a hand-over; their C API follows :mod:`pamgen.codegen.specs`'s argument order, their derived
constants are the hoisted kernels' (:class:`GovernorHoisted`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from pamgen.codegen.hoist import Hoisted
from pamgen.codegen.kernels import CArg, KernelSpec, Naming, params_arg, scalar_out
from pamgen.codegen.spec_args import gov_state_arg, meas_arg, ref_arg, source_name
from pamgen.model.governor import governor_initial_state, governor_step

#: the keys of the specs pam_ctrl_step's governor runs every sample (before the valve's flow in
#: the templates' order); ``governor_init`` is the hand-over's
GOVERNOR_STEP_SPECS = ("governor", "governor_rest", "governor_idle", "governor_at_rest")


class GovernorHoisted(NamedTuple):
    """The governor's hoisted kernels and their slices of ``gains->derived``.

    Attributes
    ----------
    step, rest, idle : Hoisted
        The printed step (with the valve's flow), the test at rest, the idle test.
    step_derived, rest_derived, idle_derived : CArg
        Their derived constants (the C arguments naming ``gains->derived[i]``).
    """

    step: Hoisted
    rest: Hoisted
    idle: Hoisted
    step_derived: CArg
    rest_derived: CArg
    idle_derived: CArg


def governor_specs(
    nm: Naming, gov: Any, h: GovernorHoisted, gains_in: CArg, flow_in: CArg
) -> dict[str, KernelSpec]:
    """The governor's kernels (keys :data:`GOVERNOR_STEP_SPECS` and ``governor_init``).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.
    gov : GovernorKernels
        The governor's CasADi functions (:func:`pamgen.model.governor_kernels.build_governor`).
    h : GovernorHoisted
        Its hoisted kernels and their derived constants.
    gains_in : CArg
        The gains argument.
    flow_in : CArg
        The valve's flow at the measured pressure, an input.

    Returns
    -------
    dict of str to KernelSpec
        Key to spec.
    """
    # the governor's kernels read its state and the caller's sample alike
    gov_state_in = gov_state_arg(nm, "state", True, "the governor's state of the previous sample")
    caller_ref = ref_arg(nm, doc="the caller's reference of this sample [m, m/s, m/s^2, m/s^3]")
    gh, rh, ih = h.step, h.rest, h.idle
    gov_derived, rest_derived, idle_derived = h.step_derived, h.rest_derived, h.idle_derived
    return {
        "governor": KernelSpec(
            "kernel_ref_governor",
            "The reference governor (model/governor.py): the caller's reference as it is while "
            "it fits the rig's envelope (the pressure limits, the valve's usable flow at the "
            "measured pressure) and continues the last sample; else a governed reference "
            "inside the envelope that rejoins it once it fits (REF_LIMITED).",
            gh.step,
            [
                params_arg(nm),
                gains_in,
                gov_derived,
                gov_state_in,
                meas_arg(nm),
                caller_ref,
                flow_in,
            ],
            [
                ref_arg(nm, "ref_gov", False, "the reference the tracking law follows"),
                gov_state_arg(nm, "state_next", False, "the governor's state (may be state)"),
                scalar_out(
                    nm,
                    "status",
                    f"{nm.P}_STATUS_REF_LIMITED while the governor acts, {nm.P}_STATUS_STATE_RESET "
                    "when its state was lost and re-initialised (a real)",
                ),
            ],
            inplace={1: 3},
            source=source_name(governor_step),
        ),
        "governor_rest": KernelSpec(
            "kernel_ref_governor_rest",
            f"Whether the caller's sample and the governed sample rest at the same position with "
            f"a plausible governor state (model/governor.py: the sample at rest): then "
            f"{nm.p}_kernel_ref_governor's outputs are {nm.p}_kernel_ref_governor_at_rest's, "
            f"which {nm.p}_ctrl_step runs instead.",
            rh.step,
            [
                params_arg(nm),
                gains_in,
                rest_derived,
                gov_state_in,
                caller_ref,
            ],
            [scalar_out(nm, "rest", "1 at such a sample, else 0")],
            source=source_name(governor_step),
        ),
        "governor_idle": KernelSpec(
            "kernel_ref_governor_idle",
            f"Whether the governor is idle (model/governor.py): the caller's sample and the "
            f"governed sample rest at the same position, the low-pass rests there, the blend is "
            f"1 and the fit time at its hold. Then {nm.p}_kernel_ref_governor passes the sample "
            f"and keeps its state (its outputs equal them as numbers), and {nm.p}_ctrl_step "
            f"runs neither it nor {nm.p}_kernel_ref_governor_at_rest.",
            ih.step,
            [
                params_arg(nm),
                gains_in,
                idle_derived,
                gov_state_in,
                caller_ref,
            ],
            [scalar_out(nm, "idle", "1 where the governor is idle, else 0")],
            source=source_name(governor_step),
        ),
        "governor_at_rest": KernelSpec(
            "kernel_ref_governor_at_rest",
            f"{nm.p}_kernel_ref_governor's outputs where {nm.p}_kernel_ref_governor_rest is 1: "
            "the caller's sample passes, the low-pass restarts from it, the blend is 1 and the "
            "fit time runs on.",
            gov.at_rest,
            [
                params_arg(nm),
                gov_state_in,
                caller_ref,
            ],
            [
                ref_arg(nm, "ref_gov", False, "the reference the tracking law follows"),
                gov_state_arg(nm, "state_next", False, "the governor's state (may be state)"),
                scalar_out(nm, "status", "no status bit (0, a real)"),
            ],
            inplace={1: 1},
            source=source_name(governor_step),
        ),
        "governor_init": KernelSpec(
            "kernel_ref_governor_init",
            "The reference governor's state at a hand-over (model/governor.py): transparent at "
            "the reference when it is valid, else at rest at the measured position clamped into "
            "the range. pam_ctrl_init and pam_ctrl_ack include it; pam_ctrl_step calls it while "
            "a safe stop or hold runs, at rest at the stop's reference.",
            gov.init,
            [params_arg(nm), gains_in, meas_arg(nm), ref_arg(nm)],
            [gov_state_arg(nm, "state", False, "the governor's initial state")],
            source=source_name(governor_initial_state),
        ),
    }
