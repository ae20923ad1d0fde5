"""The kernel specifications of the simulated rig and the planner (:func:`plant_specs`).

The plant's right-hand side and holding pressure, the truth plant's integrator steps and the
trajectory planner: kernels of the parameters (or of none) that the controller's step does not
call.  Their C API follows :mod:`pamgen.codegen.specs`'s argument order.
"""

from __future__ import annotations

import casadi as ca

from pamgen.codegen.hoist import hoist
from pamgen.codegen.kernels import (
    KernelSpec,
    Naming,
    array_arg,
    params_arg,
    scalar_in,
    scalar_out,
)
from pamgen.codegen.spec_args import (
    plan_arg,
    ref_arg,
    scalar_args,
    source_name,
    truth_x_arg,
)
from pamgen.model.casadi_graph import input_symbols
from pamgen.model.move_check import build_move_margin
from pamgen.model.plant import PLANT_STATES, build_equilibrium_pressure, build_plant_rhs
from pamgen.model.trajectory import (
    build_traj_eval,
    build_traj_plan,
    build_traj_replan,
)
from pamgen.model.truth.plant import (
    build_truth_dp54_step,
    build_truth_rhs,
    build_truth_sample_start,
    build_truth_step,
)
from pamgen.model.truth.symbolic import DP54_FIXED_INPUTS

#: array sizes of the C API: macro suffix -> number of values (the headers define the macros
#: from the same numbers, the signatures declare the arrays with the macros)
N_SPOOL_EVENTS = 2


def _reordered(fn: ca.Function, order: tuple[int, ...]) -> ca.Function:
    """The SX function ``fn`` with its inputs in ``order`` (the C API puts ``prm`` first)."""
    syms = input_symbols(fn)
    return ca.Function(
        fn.name(),
        [syms[i] for i in order],
        fn.call(syms),
        [fn.name_in(i) for i in order],
        fn.name_out(),
        {"live_variables": False},
    )


def plant_specs(nm: Naming) -> dict[str, KernelSpec]:
    """The simulated rig's and the planner's kernels (key of the templates' ``kernels.<key>``).

    Parameters
    ----------
    nm : Naming
        Prefix-derived names.

    Returns
    -------
    dict of str to KernelSpec
        Key to spec.
    """
    P = nm.P
    sc = scalar_args(nm)
    x_in = truth_x_arg(nm, "x", True, "state of the simulated rig")
    # the truth's parameter-only work (prm, mass, tau) runs once, not at every step
    dp54 = hoist(build_truth_dp54_step(), DP54_FIXED_INPUTS, 1, "truth_dp54_derived")
    return {
        "equilibrium": KernelSpec(
            "kernel_equilibrium_pressure",
            "Absolute pressure p_Pa [Pa] that holds mass_kg [kg] at rest at z_m [m]: "
            "p0 + m g / A(z) (eq. 8 at rest, eq. 12).",
            build_equilibrium_pressure(),
            [
                params_arg(nm),
                scalar_in(nm, "z_m", "position [m]"),
                scalar_in(nm, "mass_kg", "load [kg]"),
            ],
            [scalar_out(nm, "p_Pa", "the holding pressure, absolute [Pa]")],
            source=source_name(build_equilibrium_pressure),
        ),
        "plant": KernelSpec(
            "plant_rhs",
            "Plant right-hand side, eq. (15) with valve (eq. 6), volume (eq. 7), "
            "friction (eq. 9) and force (eq. 14); dx must not alias x.",
            build_plant_rhs(),
            [
                params_arg(nm),
                array_arg(
                    nm,
                    "x",
                    "N_PLANT_STATES",
                    len(PLANT_STATES),
                    True,
                    "plant state: " + ", ".join(f"{n} [{u}]" for n, u in PLANT_STATES),
                ),
                scalar_in(nm, "u_V", "valve voltage [V]"),
            ],
            [
                array_arg(
                    nm,
                    "dx",
                    "N_PLANT_STATES",
                    len(PLANT_STATES),
                    False,
                    "dx/dt, per second of each state",
                )
            ],
            source=source_name(build_plant_rhs),
        ),
        "truth_step": KernelSpec(
            "truth_rk4_step",
            "One classical RK4 step of length h of the simulated rig: eq. (15) "
            "plus a first-order valve-spool lag. x_next must not alias x.",
            _reordered(build_truth_step(1), (2, 0, 1, 3, 4, 5)),
            [params_arg(nm), x_in, sc["u_cmd_V"], sc["mass_kg"], sc["tau_spool_s"], sc["h_s"]],
            [truth_x_arg(nm, "x_next", False, "state after the step")],
            source=source_name(build_truth_step),
        ),
        "truth_rhs": KernelSpec(
            "truth_rhs",
            "Right-hand side of the simulated rig: eq. (15) at the spool voltage plus the "
            "first-order spool lag. xdot must not alias x.",
            _reordered(build_truth_rhs(), (2, 0, 1, 3, 4)),
            [params_arg(nm), x_in, sc["u_cmd_V"], sc["mass_kg"], sc["tau_spool_s"]],
            [truth_x_arg(nm, "xdot", False, "dx/dt, per second of each state")],
            source=source_name(build_truth_rhs),
        ),
        "truth_dp54_derived": KernelSpec(
            "truth_dp54_derived",
            "Derived constants of pam_truth_dp54_step for one parameter set, mass_kg and "
            "tau_spool_s (exponents, the critical pressure ratio, flow coefficients): compute "
            "once, again whenever one of them changes.",
            dp54.init,
            [params_arg(nm), sc["mass_kg"], sc["tau_spool_s"]],
            [
                array_arg(
                    nm,
                    "derived",
                    "N_TRUTH_DERIVED",
                    dp54.n_derived,
                    False,
                    "the derived constants [mixed units]",
                )
            ],
            source="hoist.hoist of " + source_name(build_truth_dp54_step),
        ),
        "truth_dp54": KernelSpec(
            "truth_dp54_step",
            "One Dormand-Prince 5(4) step of length h_s of the simulated rig (derived from "
            "pam_truth_dp54_derived with the same prm, mass_kg, tau_spool_s): first same as "
            "last, x_next the 5th-order solution, x_err the embedded error estimate. No output "
            "may alias an input.",
            dp54.step,
            [
                params_arg(nm),
                array_arg(
                    nm,
                    "derived",
                    "N_TRUTH_DERIVED",
                    dp54.n_derived,
                    True,
                    "pam_truth_dp54_derived of prm, mass_kg, tau_spool_s",
                ),
                x_in,
                truth_x_arg(nm, "k1", True, "dx/dt at x (the k_next of the previous step)"),
                sc["u_cmd_V"],
                sc["mass_kg"],
                sc["tau_spool_s"],
                sc["h_s"],
            ],
            [
                truth_x_arg(nm, "x_next", False, "5th-order solution"),
                truth_x_arg(nm, "k_next", False, "dx/dt at x_next, per second"),
                truth_x_arg(nm, "x_err", False, "embedded error estimate"),
            ],
            source=source_name(build_truth_dp54_step),
        ),
        "truth_sample_start": KernelSpec(
            "truth_sample_start",
            "Before integrating a period of dt_s with u_cmd_V held: the times at which the "
            "spool crosses the edges of the valve's dead zone, and the spool rate.",
            build_truth_sample_start(),
            [
                params_arg(nm),
                x_in,
                sc["u_cmd_V"],
                sc["tau_spool_s"],
                scalar_in(nm, "dt_s", "sample period [s]"),
            ],
            [
                array_arg(
                    nm,
                    "events",
                    "N_SPOOL_EVENTS",
                    N_SPOOL_EVENTS,
                    False,
                    "times in (0, dt_s) of the dead-zone crossings, increasing (dt_s: none) [s]",
                ),
                scalar_out(nm, "spool_rate", "du_spool/dt at x for the new command [V/s]"),
            ],
            source=source_name(build_truth_sample_start),
        ),
        "traj_plan": KernelSpec(
            "traj_plan",
            "Time-optimal rest-to-rest plan z0 -> z1; limits outside [1e-4, 1e4] or "
            "non-finite inputs give plan[PAM_PLAN_VALID] = 0 and a plan that holds z0.",
            build_traj_plan(),
            [
                scalar_in(nm, "z0_m", "start position [m]"),
                scalar_in(nm, "z1_m", "end position [m]"),
                scalar_in(nm, "v_max", "velocity limit [m/s]"),
                scalar_in(nm, "a_max", "acceleration limit [m/s^2]"),
                scalar_in(nm, "j_max", "jerk limit [m/s^3]"),
            ],
            [plan_arg(nm, False, f"the plan ({P}_PLAN_* indices, model.trajectory.PLAN_FIELDS)")],
            source=source_name(build_traj_plan),
        ),
        "traj_replan": KernelSpec(
            "traj_replan",
            "Time-optimal plan from the state of the reference sample *now (any values: a "
            "state outside the limits is first braked as fast as j_max allows) to rest at z1; "
            "limits and validity as traj_plan (an invalid plan holds now->z_m at rest).",
            build_traj_replan(),
            [
                ref_arg(nm, "now", True, "the reference sample to start from"),
                scalar_in(nm, "z1_m", "end position [m]"),
                scalar_in(nm, "v_max", "velocity limit [m/s]"),
                scalar_in(nm, "a_max", "acceleration limit [m/s^2]"),
                scalar_in(nm, "j_max", "jerk limit [m/s^3]"),
            ],
            [plan_arg(nm, False, f"the plan ({P}_PLAN_* indices)")],
            source=source_name(build_traj_replan),
        ),
        "traj_eval": KernelSpec(
            "traj_eval",
            "Reference (position .. jerk) of a plan at time t since the plan's start: the "
            "start state (zero jerk) before t = 0, rest at z1 from plan[PAM_PLAN_T_TOTAL] on; a "
            "NaN or infinite t gives NaN in all four (pam_ctrl_step then reports "
            "PAM_STATUS_FAULT_REF).",
            build_traj_eval(),
            [
                plan_arg(nm, True, "a plan of pam_traj_plan or pam_traj_replan"),
                scalar_in(nm, "t_s", "time since the plan's start [s]"),
            ],
            [ref_arg(nm, "ref", False, "the reference sample at t_s")],
            source=source_name(build_traj_eval),
        ),
        "move_margin": KernelSpec(
            "kernel_move_margin",
            "How far a reference sample, travelled at the time-scale factor speed (its "
            "velocity, acceleration and jerk scaled by speed, speed^2, speed^3), lies outside "
            "the rig's envelope: <= 0 inside.",
            build_move_margin(),
            [
                params_arg(nm),
                ref_arg(nm, "ref", True, "the reference sample"),
                scalar_in(nm, "speed", "time-scale factor [1]"),
            ],
            [scalar_out(nm, "margin", "distance outside the envelope, <= 0 inside [1]")],
            source=source_name(build_move_margin),
        ),
    }
