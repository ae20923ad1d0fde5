"""The start-up's kernels: the CasADi functions the generated `<prefix>_startup` is printed from.

:func:`build_startup_kernels` builds, for one parameter set (its valve law is a generation-time
constant), the per-sample state machine (:func:`pamgen.model.startup_step.startup_sample`), the
power-on state and the settings' defaults (:func:`pamgen.model.startup.default_config`).  The
Python reference evaluates the same functions (:mod:`pamgen.verify.startup` checks the C
against them).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.gains import gain_size
from pamgen.model.parameters import RigParams
from pamgen.model.startup import default_config, start_condition
from pamgen.model.startup_step import startup_sample
from pamgen.model.symbols import casadi_param_vector, with_constants


@dataclass(frozen=True)
class StartupKernels:
    """CasADi functions of the start-up.

    Attributes
    ----------
    update : casadi.Function
        ``startup_update(prm, gains, cfg, state, meas) -> (state_next, out, status, handover,
        ctrl_state)``.
    init : casadi.Function
        ``startup_init(prm) -> state``: the power-on state.
    config : casadi.Function
        ``startup_default_config(prm) -> cfg``.
    """

    update: ca.Function
    init: ca.Function
    config: ca.Function


@functools.lru_cache(maxsize=4)
def build_startup_kernels(params: RigParams) -> StartupKernels:
    """The start-up's CasADi functions for one parameter set (its valve law).

    Parameters
    ----------
    params : RigParams
        Parameters; only ``valve.flow_law`` is baked in, everything else stays symbolic.

    Returns
    -------
    StartupKernels
        ``update``, ``init`` and ``config``.
    """
    prm_vec, prm = casadi_param_vector()
    with_constants(prm, params)
    gains = ca.SX.sym("gains", gain_size())
    cfg = ca.SX.sym("cfg", len(ss.CONFIG))
    st = ca.SX.sym("state", len(ss.STATE))
    y = ca.SX.sym("meas", len(sg.MEAS))
    opts = {"live_variables": False}
    r = startup_sample(prm, gains, cfg, st, y)
    names = ("state", "out", "status", "handover", "ctrl_state")
    update = ca.Function(
        "startup_update",
        [prm_vec, gains, cfg, st, y],
        ca.cse([r[n] for n in names]),
        ["prm", "gains", "cfg", "state", "meas"],
        ["state_next", "out", "status", "handover", "ctrl_state"],
        opts,
    )
    power_on = [0.0] * len(ss.STATE)
    power_on[[s.name for s in ss.STATE].index("phase")] = float(ss.phase("START"))
    init = ca.Function(
        "startup_init", [prm_vec], [ca.SX(ca.DM(power_on))], ["prm"], ["state"], opts
    )
    config = ca.Function(
        "startup_default_config",
        [prm_vec],
        [ca.cse(ca.vertcat(*default_config(prm)))],
        ["prm"],
        ["cfg"],
        opts,
    )
    return StartupKernels(update, init, config)


@functools.cache
def start_condition_function() -> ca.Function:
    """CasADi function ``startup_start_ok(prm, meas, braked) -> ok`` (:func:`start_condition`).

    Returns
    -------
    casadi.Function
        SX function over the flat parameters, the measurement ``[z, p]`` and the brake flag.
    """
    prm_vec, prm = casadi_param_vector()
    y = ca.SX.sym("meas", len(sg.MEAS))
    braked = ca.SX.sym("braked")
    ok = start_condition(prm, y[0], y[1], braked)
    return ca.Function(
        "startup_start_ok",
        [prm_vec, y, braked],
        [ca.if_else(ok, 1.0, 0.0)],
        ["prm", "meas", "braked"],
        ["ok"],
        {"live_variables": False},
    )
