"""Render the generated C sources from the symbolic kernels (Jinja2 templates, StrictUndefined).

Templates hold file structure only; every expression comes from :mod:`pamgen.printer`, every
name from :class:`pamgen.kernels.Naming`, every number from the model.  No timestamps: the
output is a pure function of the parameter file, the model sources and the tool versions.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace
from typing import Any

import casadi as ca
import jinja2
import numpy as np

from pamgen.api_version import API_VERSION, api_version_string
from pamgen.cflags import C_STANDARD, STRICT_FLAGS, WARNING_FLAGS
from pamgen.example import DEMO, reactions
from pamgen.hoist import Hoisted, hoist
from pamgen.kernels import (
    CArg,
    KernelSpec,
    Naming,
    array_arg,
    emit_kernel,
    gains_bindings,
    params_arg,
    scalar_in,
    scalar_out,
    signal_arg,
)
from pamgen.model import signals as sg
from pamgen.model.controller_step import COORDS, build_kernels
from pamgen.model.gains import GAIN_FIELDS
from pamgen.model.move_check import (
    CHECK_POINTS,
    CHECK_STEPS,
    FITS,
    INVALID,
    NEVER,
    SLOWER,
    build_move_margin,
)
from pamgen.model.parameters import RigParams, flatten, runtime_fields
from pamgen.model.plant import PLANT_STATES, build_equilibrium_pressure, build_plant_rhs
from pamgen.model.trajectory import (
    PLAN_FIELDS,
    build_traj_eval,
    build_traj_plan,
    build_traj_replan,
)
from pamgen.model.truth_plant import (
    build_truth_dp54_step,
    build_truth_rhs,
    build_truth_sample_start,
    build_truth_step,
)
from pamgen.outputs import OUTPUT_FILES, files_of
from pamgen.printer import MATH_MACROS, c_literal
from pamgen.progress import StepFn, noop

BANNER_SOURCE = "pamgen (model/, codegen/) from {params_name}"
#: macros types.h.jinja defines as selections rather than as libm functions
SELECT_MACROS = ("SIGN", "FMIN", "FMAX")


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("pamgen", "templates"),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def derived_constants(k: Any) -> tuple[Hoisted, ca.Function, ca.Function]:
    """The controller step split into derived constants and the per-sample rest.

    Parameters
    ----------
    k : ControllerKernels
        The symbolic kernels (:func:`pamgen.model.controller_step.build_kernels`).

    Returns
    -------
    hoisted : Hoisted
        ``ctrl_update`` with the work on ``prm`` and ``gains`` alone moved into
        ``hoisted.init(prm, gains) -> derived`` (:func:`pamgen.hoist.hoist`: the same
        operations, so the same values as ``ctrl_update``).
    derive : casadi.Function
        ``gains_derive(prm, gains) -> derived``.
    gains_all : casadi.Function
        ``gains_compute(prm) -> (gains, derived)``.
    """
    upd = hoist(k.update, (0, 1), 2, "gains_derive")
    prm = ca.SX.sym("prm", k.gains.sparsity_in(0))
    g = k.gains(prm)
    gains_all = ca.Function(
        "gains_compute", [prm], [g, upd.init(prm, g)], ["prm"], ["gains", "derived"],
        {"live_variables": False},
    )  # fmt: skip
    return upd, upd.init, gains_all


def _reordered(fn: ca.Function, order: tuple[int, ...]) -> ca.Function:
    """The SX function ``fn`` with its inputs in ``order`` (the C API puts ``prm`` first)."""
    syms = [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]
    return ca.Function(
        fn.name(),
        [syms[i] for i in order],
        fn.call(syms),
        [fn.name_in(i) for i in order],
        fn.name_out(),
        {"live_variables": False},
    )


#: progress steps of :func:`render_sources`
RENDER_STEPS = 4


def _kernel_specs(
    params: RigParams, nm: Naming, step: StepFn = noop
) -> tuple[dict[str, KernelSpec], object]:
    step("derive the controller (SymPy, CasADi)")
    k = build_kernels(params)
    step("plant and planner kernels")
    # the truth's parameter-only work (prm, mass, tau) runs once, not at every step
    dp54 = hoist(build_truth_dp54_step(), (0, 4, 5), 1, "truth_dp54_derived")
    gains_out = CArg(f"{nm.t('gains')} *gains", "gains", gains_bindings("gains"))
    gains_in = CArg(f"const {nm.t('gains')} *gains", "gains", gains_bindings("gains"))
    gains_io = CArg(f"{nm.t('gains')} *gains", "gains", gains_bindings("gains"))
    upd, derive, gains_all = derived_constants(k)
    derived = CArg("", "gains", [f"gains->derived[{i}]" for i in range(upd.n_derived)])
    specs = {
        "gains": KernelSpec(
            "gains_compute",
            "Gains of eq. (27), (33), (37), the exactly discretised observer and the "
            "plausibility bounds from the parameters, and the derived constants of the step "
            "(gains->derived, as pam_gains_derive).",
            gains_all,
            [params_arg(nm)],
            [gains_out, derived],
        ),
        "derive": KernelSpec(
            "gains_derive",
            "The derived constants of pam_kernel_ctrl_update (gains->derived): everything "
            "the step computes from the parameters and the gains alone. Call after changing "
            "a gain or a parameter by hand; pam_gains_compute calls it.",
            derive,
            [params_arg(nm), gains_io],
            [derived],
        ),
        "update": KernelSpec(
            "kernel_ctrl_update",
            "Controller sample up to the inverse valve table (model.controller_step.ctrl_update; "
            "the parameter-only work read from gains->derived).",
            upd.step,
            [
                params_arg(nm),
                gains_in,
                derived,
                signal_arg(nm, "state", sg.STATE, "state", True),
                signal_arg(nm, "meas", sg.MEAS, "meas", True),
                signal_arg(nm, "ref", sg.REF, "ref", True),
            ],
            [
                array_arg(nm, "coords", len(COORDS), False),
                signal_arg(nm, "state", sg.STATE, "state_next", False),
                signal_arg(nm, "output", sg.DIAG, "out", False),
                scalar_out(nm, "status"),
                scalar_out(nm, "direct"),
                scalar_out(nm, "u_direct"),
            ],
            inplace={1: 3},
        ),  # state_next may be the state itself
        "output": KernelSpec(
            "kernel_ctrl_output",
            "Table or direct voltage, voltage limits and final status "
            "(model.controller_step.ctrl_output).",
            k.output,
            [
                params_arg(nm),
                scalar_in(nm, "u_table"),
                scalar_in(nm, "status_in"),
                scalar_in(nm, "direct"),
                scalar_in(nm, "u_direct"),
            ],
            [scalar_out(nm, "valve_V"), scalar_out(nm, "status_out")],
        ),
        "init": KernelSpec(
            "ctrl_init",
            "Initial controller state from the first measurement and reference.",
            k.init,
            [
                params_arg(nm),
                gains_in,
                signal_arg(nm, "meas", sg.MEAS, "meas", True),
                signal_arg(nm, "ref", sg.REF, "ref", True),
            ],
            [signal_arg(nm, "state", sg.STATE, "state", False)],
        ),
        "equilibrium": KernelSpec(
            "kernel_equilibrium_pressure",
            "Absolute pressure p_Pa [Pa] that holds mass_kg [kg] at rest at z_m [m]: "
            "p0 + m g / A(z) (eq. 8 at rest, eq. 12).",
            build_equilibrium_pressure(),
            [params_arg(nm), scalar_in(nm, "z_m"), scalar_in(nm, "mass_kg")],
            [scalar_out(nm, "p_Pa")],
        ),
        "plant": KernelSpec(
            "plant_rhs",
            "Plant right-hand side, eq. (15) with valve (eq. 6), volume (eq. 7), "
            "friction (eq. 9) and force (eq. 14); x = [p (Pa), z (m), zdot (m/s)].",
            build_plant_rhs(),
            [params_arg(nm), array_arg(nm, "x", 3, True), scalar_in(nm, "u_V")],
            [array_arg(nm, "dx", 3, False)],
        ),
        "truth_step": KernelSpec(
            "truth_rk4_step",
            "One classical RK4 step of length h of the simulated rig: eq. (15) "
            "plus a first-order valve-spool lag; x = [p (Pa), z (m), zdot (m/s), u_spool (V)], "
            "mass in kg, tau_spool in s (model.truth_plant).",
            build_truth_step(1),
            [
                array_arg(nm, "x", 4, True),
                scalar_in(nm, "u_cmd_V"),
                params_arg(nm),
                scalar_in(nm, "mass_kg"),
                scalar_in(nm, "tau_spool_s"),
                scalar_in(nm, "h_s"),
            ],
            [array_arg(nm, "x_next", 4, False)],
        ),
        "truth_rhs": KernelSpec(
            "truth_rhs",
            "Right-hand side of the simulated rig: eq. (15) at the spool voltage plus the "
            "first-order spool lag; x = [p (Pa), z (m), zdot (m/s), u_spool (V)], mass in kg, "
            "tau_spool in s (model.truth_plant).",
            _reordered(build_truth_rhs(), (2, 0, 1, 3, 4)),
            [
                params_arg(nm),
                array_arg(nm, "x", 4, True),
                scalar_in(nm, "u_cmd_V"),
                scalar_in(nm, "mass_kg"),
                scalar_in(nm, "tau_spool_s"),
            ],
            [array_arg(nm, "xdot", 4, False)],
        ),
        "truth_dp54_derived": KernelSpec(
            "truth_dp54_derived",
            "Derived constants of pam_truth_dp54_step for one parameter set, mass_kg and "
            "tau_spool_s (exponents, the critical pressure ratio, flow coefficients): compute "
            "once, again whenever one of them changes.",
            dp54.init,
            [params_arg(nm), scalar_in(nm, "mass_kg"), scalar_in(nm, "tau_spool_s")],
            [array_arg(nm, "derived", dp54.n_derived, False)],
        ),
        "truth_dp54": KernelSpec(
            "truth_dp54_step",
            "One Dormand-Prince 5(4) step of length h_s of the simulated rig (model."
            "truth_symbolic.build_truth_dp54_step; derived from pam_truth_dp54_derived with the "
            "same prm, mass_kg, tau_spool_s): k1 = dx/dt at x (first same as last: the k_next "
            "of the previous step while the inputs are held), x_next the 5th-order solution, "
            "k_next = dx/dt at x_next, x_err the embedded error estimate.",
            dp54.step,
            [
                params_arg(nm),
                array_arg(nm, "derived", dp54.n_derived, True),
                array_arg(nm, "x", 4, True),
                array_arg(nm, "k1", 4, True),
                scalar_in(nm, "u_cmd_V"),
                scalar_in(nm, "mass_kg"),
                scalar_in(nm, "tau_spool_s"),
                scalar_in(nm, "h_s"),
            ],
            [
                array_arg(nm, "x_next", 4, False),
                array_arg(nm, "k_next", 4, False),
                array_arg(nm, "x_err", 4, False),
            ],
        ),
        "truth_sample_start": KernelSpec(
            "truth_sample_start",
            "Before integrating a period of dt_s with u_cmd_V held (model.truth_symbolic."
            "build_truth_sample_start): events = the times in (0, dt_s) at which the spool "
            "crosses the edges of the valve's dead zone (dt_s if it does not), increasing; "
            "spool_rate = du_spool/dt at x for the new command [V/s].",
            build_truth_sample_start(),
            [
                params_arg(nm),
                array_arg(nm, "x", 4, True),
                scalar_in(nm, "u_cmd_V"),
                scalar_in(nm, "tau_spool_s"),
                scalar_in(nm, "dt_s"),
            ],
            [array_arg(nm, "events", 2, False), scalar_out(nm, "spool_rate")],
        ),
        "traj_plan": KernelSpec(
            "traj_plan",
            "Time-optimal rest-to-rest plan z0 -> z1 [m] under v_max [m/s], a_max "
            "[m/s^2], j_max [m/s^3] (model.trajectory); limits outside [1e-4, 1e4] or "
            "non-finite inputs give plan[PAM_PLAN_VALID] = 0 and a plan that holds z0.",
            build_traj_plan(),
            [scalar_in(nm, n) for n in ("z0_m", "z1_m", "v_max", "a_max", "j_max")],
            [array_arg(nm, "plan", len(PLAN_FIELDS), False)],
        ),
        "traj_replan": KernelSpec(
            "traj_replan",
            "Time-optimal plan from the state of the reference sample *now (position, "
            "velocity, acceleration; any values: a state outside the limits is first braked "
            "as fast as j_max allows) to rest at z1 [m]; limits and validity as traj_plan "
            "(an invalid plan holds now->z_m at rest).",
            build_traj_replan(),
            [
                signal_arg(nm, "ref", sg.REF, "now", True),
                *(scalar_in(nm, n) for n in ("z1_m", "v_max", "a_max", "j_max")),
            ],
            [array_arg(nm, "plan", len(PLAN_FIELDS), False)],
        ),
        "traj_eval": KernelSpec(
            "traj_eval",
            "Reference (position .. jerk) of a plan at time t [s] since the plan's "
            "start: the start state (zero jerk) before t = 0, rest at z1 from "
            "plan[PAM_PLAN_T_TOTAL] on; a NaN or infinite t gives NaN in all four "
            "(pam_ctrl_step then reports PAM_STATUS_FAULT_REF).",
            build_traj_eval(),
            [array_arg(nm, "plan", len(PLAN_FIELDS), True), scalar_in(nm, "t_s")],
            [signal_arg(nm, "ref", sg.REF, "ref", False)],
        ),
        "move_margin": KernelSpec(
            "kernel_move_margin",
            "How far a reference sample, travelled at the time-scale factor speed (its "
            "velocity, acceleration and jerk scaled by speed, speed^2, speed^3), lies outside "
            "the rig's envelope: <= 0 inside (model.envelope.move_margin).",
            build_move_margin(),
            [params_arg(nm), signal_arg(nm, "ref", sg.REF, "ref", True), scalar_in(nm, "speed")],
            [scalar_out(nm, "margin")],
        ),
    }
    return specs, k


def _struct_fields_params() -> list[dict[str, object]]:
    seen: dict[str, dict[str, object]] = {}
    for sf in runtime_fields():
        if sf.c_name not in seen:
            seen[sf.c_name] = {"name": sf.c_name, "len": 0, "unit": sf.unit, "doc": sf.doc}
        if sf.index is not None:
            seen[sf.c_name]["len"] = int(seen[sf.c_name]["len"]) + 1  # type: ignore[call-overload]
    return list(seen.values())


def _initializer(values: list[float], lengths: list[int], prefix: str) -> list[str]:
    """One initializer entry per struct field: a literal or a brace list."""
    out, i = [], 0
    for n in lengths:
        if n == 0:
            out.append(c_literal(values[i], prefix))
            i += 1
        else:
            out.append("{" + ", ".join(c_literal(v, prefix) for v in values[i : i + n]) + "}")
            i += n
    return out


def render_sources(
    params: RigParams, params_name: str, prefix: str = "pam", step: StepFn = noop
) -> dict[str, str]:
    """Render every generated file but the manifest (:data:`pamgen.outputs.OUTPUT_FILES`).

    Parameters
    ----------
    params : RigParams
        Validated parameter set.
    params_name : str
        Name of the parameter file for the banner (a relative path, no timestamp).
    prefix : str
        Lower-case prefix of every C symbol and file name.
    step : callable, optional
        Progress callback, called :data:`RENDER_STEPS` times.

    Returns
    -------
    dict
        Output path (relative to the output directory) to contents.
    """
    nm = Naming(prefix)
    specs, k = _kernel_specs(params, nm, step)
    step("print the C kernels")
    # the model's and the specs' texts name C symbols with the default prefix
    emitted = {
        key: emit_kernel(dataclasses.replace(spec, doc=_prefixed(spec.doc, prefix)), nm)
        for key, spec in specs.items()
    }
    prm_vals = flatten(params)
    pfields = _struct_fields_params()
    gains = np.asarray(k.gains(prm_vals), float).ravel().tolist()
    derived_vals = np.asarray(specs["derive"].fn(prm_vals, gains), float).ravel().tolist()
    tab = k.table
    ctx = {
        "p": nm.p,
        "P": nm.P,
        "real": nm.real,
        "banner_source": BANNER_SOURCE.format(params_name=params_name),
        "math_functions": [
            (mac, mac.lower(), mac.lower() + "f") for mac in MATH_MACROS if mac not in SELECT_MACROS
        ],
        "n_params": len(prm_vals),
        "n_gains": len(gains),
        "param_fields": pfields,
        "param_init": _initializer(prm_vals, [int(f["len"]) for f in pfields], nm.P),
        "gain_fields": GAIN_FIELDS,
        "gain_init": _initializer(
            gains + derived_vals, [g.length for g in GAIN_FIELDS] + [len(derived_vals)], nm.P
        ),
        "n_derived": len(derived_vals),
        "state": sg.STATE,
        "meas": sg.MEAS,
        "ref": sg.REF,
        "diag": sg.DIAG,
        # the model's texts name the C functions with the default prefix
        "status_bits": [(n, b, _prefixed(doc, prefix)) for n, b, doc in sg.STATUS_BITS],
        "fault_mask": sg.FAULT_MASK,
        "not_tracking_mask": sg.NOT_TRACKING_MASK,
        "state_machine": sg.STATE_MACHINE_DOC.splitlines(),
        "plant_states": PLANT_STATES,
        "kernels": SimpleNamespace(**emitted),
        "table_rows": tab.shape[0],
        "table_cols": tab.shape[1],
        "table": [[c_literal(v, nm.P) for v in row] for row in tab.voltage_V.tolist()],
        "table_p_min": c_literal(tab.p_min_Pa, nm.P),
        "table_p_step": c_literal(tab.p_step_Pa, nm.P),
        "table_mdot_max": c_literal(tab.mdot_max_kg_per_s, nm.P),
        "sample_period": c_literal(params.controller.sample_period_s, nm.P),
        "sample_period_us": round(params.controller.sample_period_s * 1e6),
        "coords": COORDS,
        "plan_fields": PLAN_FIELDS,
        "n_truth_derived": len(specs["truth_dp54_derived"].outputs[0].bindings),
        "check": {
            "points": CHECK_POINTS,
            "steps": CHECK_STEPS,
            "codes": [
                ("FITS", FITS, "the plan fits the envelope as it is"),
                ("SLOWER", SLOWER, "it fits when stretched in time by result->slowdown"),
                ("NEVER", NEVER, "no speed fits: the load cannot be held along its path"),
                ("INVALID", INVALID, f"the plan is invalid (plan[{nm.P}_PLAN_VALID] = 0)"),
            ],
            "n_seg": sum(1 for n, _, _ in PLAN_FIELDS if n.endswith("_t")),
        },
    }
    ctx.update(_build_context(prefix))
    ctx["reactions"] = [{**r, "doc": _prefixed(str(r["doc"]), prefix)} for r in reactions(prefix)]
    ctx["demo"] = {
        k: (str(v) if isinstance(v, int) else c_literal(v, nm.P)) for k, v in DEMO.items()
    }
    step("render the files")
    env = _env()
    return {
        f.path(prefix): env.get_template(f.template).render(ctx)
        for f in OUTPUT_FILES
        if f.template is not None
    }


def _prefixed(text: str, prefix: str) -> str:
    """A model text that names C symbols (``pam_ctrl_init``) with the prefix of this run."""
    return text.replace("pam_", f"{prefix}_").replace("PAM_", f"{prefix.upper()}_")


def _build_context(prefix: str) -> dict[str, object]:
    """File lists, flags and the API version for the build files, the example and the banners."""
    return {
        "api_version": api_version_string(),
        "api_major": API_VERSION[0],
        "api_minor": API_VERSION[1],
        "headers": files_of("header", prefix),
        "controller_sources": files_of("library", prefix),
        "plant_sources": files_of("plant", prefix),
        "example_sources": files_of("example", prefix),
        "c_standard": C_STANDARD,
        "warning_flags": WARNING_FLAGS,
        "strict_flags": STRICT_FLAGS,
    }
