"""The variables of the truth-plant FMU (:mod:`pamgen.sim.fmu.variables` has the controller's).

The plant FMU's parameters are the ``pam_params_t`` fields its integrators read, the truth
settings and the initial state; its inputs the valve command, the moving mass, the noise of the
pressure reading and the holding brake; its outputs the state and the measurements.
"""

from __future__ import annotations

from pamgen.model.parameters import RigParams, flatten, runtime_fields
from pamgen.sim.fmu.variables import (
    TRUTH_STATE,
    Block,
    FmuVariables,
    Variable,
    default_position,
    param_variable,
    signal_variables,
)


def plant_parameter_fields() -> list[int]:
    """Indices of the runtime parameters the truth plant's integrators read.

    Structural dependencies on the parameter vector of the CasADi graphs the plant's C is
    printed from: ``truth_rhs`` (and so ``pam_truth_rk4_step``), ``truth_dp54_step`` and
    ``truth_sample_start``: exactly the fields the plant reads.
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    from pamgen.model.truth.symbolic import (
        build_truth_dp54_step,
        build_truth_rhs,
        build_truth_sample_start,
    )

    used: set[int] = set()
    for f in (build_truth_rhs(), build_truth_dp54_step(), build_truth_sample_start()):
        for k in range(f.n_out()):
            used |= set(f.sparsity_jac(f.index_in("prm"), k).get_col())
    return sorted(used)


def plant_variables(params: RigParams) -> FmuVariables:
    """Variables of the truth-plant FMU.

    Parameters
    ----------
    params : RigParams
        The (true) rig's parameter file (start values).

    Returns
    -------
    FmuVariables
        Parameters (the ``pam_params_t`` fields the plant reads, ``truth.*`` settings, the
        initial state ``x0.*``), inputs (``valve_V``, ``mass_kg``, ``p_noise_Pa``), outputs
        (the state, and the measurements ``z_meas_m``, ``p_meas_Pa``).
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    from pamgen.model.truth.plant import TruthConfig, equilibrium_state

    # deferred: importing it at the top would load NumPy with this module
    from pamgen.sim.scenario_truth import DEFAULT_INTEGRATOR, DEFAULT_RTOL, DEFAULT_SUBSTEPS

    fields, values = runtime_fields(), flatten(params)
    used = plant_parameter_fields()
    prm = tuple(param_variable(fields[i], values[i], "tunable") for i in used)
    z0 = default_position(params)
    x0 = equilibrium_state(params, z0)
    cfg = TruthConfig()
    truth = (
        Variable(
            "truth.spool_tau_s",
            "Real",
            "tunable",
            cfg.spool_tau_s,
            "s",
            "valve spool time constant",
        ),
        Variable(
            "truth.encoder_resolution_m",
            "Real",
            "tunable",
            params.sensors.encoder_resolution_m,
            "m",
            "encoder count: z_meas_m is z rounded to it (0: no quantisation)",
        ),
        Variable(
            "truth.max_step_s",
            "Real",
            "tunable",
            params.controller.sample_period_s / DEFAULT_SUBSTEPS,
            "s",
            "longest RK4 step (truth.adaptive = false): doStep(h) takes ceil(h / max_step_s) "
            "equal steps",
        ),
        Variable(
            "truth.rtol",
            "Real",
            "tunable",
            DEFAULT_RTOL,
            "1",
            "relative tolerance of the adaptive integrator (truth.adaptive), in [1e-14, 1e-3]",
        ),
    )
    init = tuple(
        Variable(
            "x0." + s.name,
            "Real",
            "fixed",
            float(x0[i]),
            s.unit,
            f"initial {s.doc} (default: at rest, holding the load, at the middle of the range)",
        )
        for i, s in enumerate(TRUTH_STATE)
    )
    inputs = (
        Variable("valve_V", "Real", "input", params.valve.safe_voltage_V, "V", "valve command"),
        Variable("mass_kg", "Real", "input", params.load.mass_kg, "kg", "moving mass"),
        Variable(
            "p_noise_Pa",
            "Real",
            "input",
            0.0,
            "Pa",
            "added to the pressure reading p_meas_Pa (a noise sample of the master's)",
        ),
    )
    meas = (
        Variable("z_meas_m", "Real", "output", None, "m", "encoder reading (z rounded to a count)"),
        Variable(
            "p_meas_Pa",
            "Real",
            "output",
            None,
            "Pa",
            "pressure reading p + p_noise_Pa",
            depends=("p_noise_Pa",),
        ),
    )
    return FmuVariables(
        (
            Block("prm", prm, tuple(used), len(fields)),
            Block("truth", truth),
            Block("x0", init),
            Block("in", inputs),
            Block("x", signal_variables(TRUTH_STATE, "", "output", None)),
            Block("meas", meas),
            Block(
                "adaptive",
                (
                    Variable(
                        "truth.adaptive",
                        "Boolean",
                        "fixed",
                        DEFAULT_INTEGRATOR == "dp54",
                        "1",
                        "true: each doStep integrates adaptively (Dormand-Prince 5(4), truth.rtol, "
                        "steps split at the spool's dead-zone crossings: pamgen simulate's "
                        "default); false: RK4 steps of at most truth.max_step_s",
                    ),
                ),
            ),
            Block(
                "brake_in",
                (
                    Variable(
                        "brake",
                        "Boolean",
                        "input",
                        False,
                        "1",
                        "true: a holding brake holds the trolley where it is (any force); the "
                        "trolley also rests on the deflated end stop z = 0",
                    ),
                ),
            ),
        )
    )
