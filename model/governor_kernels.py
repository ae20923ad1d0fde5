"""The reference governor's CasADi functions for one parameter set (:func:`build_governor`).

The symbolic body is :mod:`pamgen.model.governor` (``governor_step``, called through that
module, so that a benchmark's stand-in for it is the one built); here it becomes the functions
the printer and the reference evaluate: the step (with the valve's flow as an input or
computed from the measurement), the init, the test at rest with its outputs (``pam_ctrl_step``
runs those at a sample at rest instead of the step) and the test of the governor idle (where it
runs neither).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model import governor as gv
from pamgen.model import signals as sg
from pamgen.model.casadi_graph import divisions_as_products
from pamgen.model.gains import gain_size, split_gains
from pamgen.model.parameters import RigParams
from pamgen.model.symbols import casadi_param_vector, specialise, with_constants


@dataclass(frozen=True)
class GovernorKernels:
    """The governor's CasADi functions for one parameter set.

    Attributes
    ----------
    step : casadi.Function
        ``ref_governor(prm, gains, gov_state, meas, ref) -> (ref_gov, gov_state_next,
        status)``; ``status`` is the REF_LIMITED bit's value while the governor acts, else 0.
    init : casadi.Function
        ``ref_governor_init(prm, gains, meas, ref) -> gov_state``.
    step_with_flow : casadi.Function
        ``step`` with the valve's flow at the measured pressure as a sixth input,
        ``valve_flow`` (in, out; kg/s), which ``step`` computes from ``meas``
        (:func:`pamgen.model.measured_flow.measured_flow_capacity`): the printed kernel, the
        same values when that input is the flow of the same measurement.
    rest : casadi.Function
        ``ref_governor_rest(prm, gains, gov_state, ref) -> rest``: 1 when the caller's sample
        and the governed sample rest at the same position and the state is plausible
        (``governor_step``'s ``still``, from the raw state), else 0.
    at_rest : casadi.Function
        ``ref_governor_at_rest(prm, gov_state, ref) -> (ref_gov, gov_state_next, status)``:
        ``step``'s outputs where ``rest`` is 1 (``pam_ctrl_step`` runs it instead of
        ``step`` there).
    idle : casadi.Function
        ``ref_governor_idle(prm, gains, gov_state, ref) -> idle``: 1 where ``rest`` is 1 with
        the low-pass resting at the governed sample, the blend 1 and the fit time at its hold
        (``governor_step``'s ``idle``), else 0.  There ``step``'s outputs are the caller's
        sample, the state itself and no status: ``pam_ctrl_step`` runs neither ``at_rest``
        nor ``step``.
    """

    step: ca.Function
    init: ca.Function
    step_with_flow: ca.Function
    rest: ca.Function
    at_rest: ca.Function
    idle: ca.Function


def build_governor(params: RigParams, merge_repeated: bool = True) -> GovernorKernels:
    """The governor kernels of a parameter set (kept for the last few, as the law's kernels).

    Parameters
    ----------
    params : RigParams
        Parameters; only the valve's flow law is a generation-time constant, everything else
        stays a symbolic input.
    merge_repeated : bool
        Merge repeated subexpressions (``casadi.cse``), as the printed kernels are; ``False``
        keeps the graphs as the equations build them (a benchmark baseline).

    Returns
    -------
    GovernorKernels
        The step and the init.
    """
    return _kept_governor(params, merge_repeated)


@functools.lru_cache(maxsize=4)
def _kept_governor(params: RigParams, merge_repeated: bool = True) -> GovernorKernels:
    merge = ca.cse if merge_repeated else (lambda x: x)
    prm_vec, prm = casadi_param_vector()
    with_constants(prm, params)  # the valve's flow law (generation-time)
    specialise(prm, params)  # as the law's kernels: pam_ctrl_init refuses what contradicts it
    gains = ca.SX.sym("gains", gain_size())
    gst = ca.SX.sym("gov_state", len(sg.GOVERNOR_STATE))
    y = ca.SX.sym("meas", len(sg.MEAS))
    r = ca.SX.sym("ref", len(sg.REF))
    plaus = split_gains(gains)["plaus"]
    vf = ca.SX.sym("valve_flow", 2)
    opts = {"live_variables": False}

    def function(flow: Any) -> tuple[ca.Function, dict[str, Any]]:
        out = gv.governor_step(prm, plaus, gst, y, r, None if flow is None else (vf[0], vf[1]))
        status = (
            float(sg.status_bit("REF_LIMITED")) * out["limited"]
            + float(sg.status_bit("STATE_RESET")) * out["lost"]
        )
        args = [prm_vec, gains, gst, y, r] + ([] if flow is None else [flow])
        step = ca.Function(
            "ref_governor",
            args,
            # a division by a parameter-only value multiplies by its reciprocal (a derived
            # constant)
            merge(divisions_as_products(args, [out["ref"], out["state"], status], (0, 1))),
            ["prm", "gains", "gov_state", "meas", "ref"] + ([] if flow is None else ["valve_flow"]),
            ["ref_gov", "gov_state_next", "status"],
            opts,
        )
        return step, out

    step, _ = function(None)
    # the test at rest and its outputs read neither the measurement nor the valve's flow: the
    # printed step's graph serves them
    step_with_flow, body = function(vf)
    rest = ca.Function(
        "ref_governor_rest",
        [prm_vec, gains, gst, r],
        [merge(body["rest"])],
        ["prm", "gains", "gov_state", "ref"],
        ["rest"],
        opts,
    )
    at_rest = ca.Function(
        "ref_governor_at_rest",
        [prm_vec, gst, r],
        [merge(body["at_rest_ref"]), merge(body["at_rest_state"]), ca.SX(0.0)],
        ["prm", "gov_state", "ref"],
        ["ref_gov", "gov_state_next", "status"],
        opts,
    )
    idle = ca.Function(
        "ref_governor_idle",
        [prm_vec, gains, gst, r],
        [merge(body["idle"])],
        ["prm", "gains", "gov_state", "ref"],
        ["idle"],
        opts,
    )
    init = ca.Function(
        "ref_governor_init",
        [prm_vec, gains, y, r],
        [merge(ca.vertcat(*gv.governor_initial_state(prm, plaus, y, r)))],
        ["prm", "gains", "meas", "ref"],
        ["gov_state"],
        opts,
    )
    return GovernorKernels(step, init, step_with_flow, rest, at_rest, idle)
