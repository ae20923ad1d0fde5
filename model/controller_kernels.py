"""The controller's CasADi functions (kernels) for one parameter set, and their cache.

One sample is ``ctrl_update`` -> ``ctrl_output``:

* ``ctrl_update(prm, gains, state, meas, ref)``: the tracking law of one sample,
  :func:`pamgen.model.controller_step.sample_step` (re-initialisation of a lost state, checks,
  estimate, supervision, observer, feedback and feed-forward, inverse force and flow,
  anti-windup, observer update, pressure prediction, and the effective voltage that delivers
  the commanded flow, :func:`pamgen.model.valve_inverse.effective_voltage_for_flow`);
* ``ctrl_output(prm, e_V, status, direct, u_direct)`` (:func:`output_voltage`): that
  effective voltage carried across the dead zone
  (:func:`pamgen.model.valve_inverse.crossing_voltage`), or a voltage the update chose directly
  (the safe voltage on a fault, the return voltage outside the range); voltage limits; final
  status;
* ``ctrl_init`` and ``ctrl_ack`` (:mod:`pamgen.model.controller_state`) and ``gains``.

The same kernels are evaluated by the Python reference (:mod:`pamgen.model.reference`) and
printed to C (:mod:`pamgen.codegen`).  What the parameter file fixes at generation time
(:func:`pamgen.model.symbols.specialise`) is baked in; every other parameter stays an input.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model import controller_step as step
from pamgen.model import signals as sg
from pamgen.model.casadi_graph import divisions_as_products, input_symbols
from pamgen.model.controller_state import ack_state, start_state
from pamgen.model.gains import gain_size, gains_function, split_gains
from pamgen.model.measured_flow import measured_flow_capacity
from pamgen.model.parameters import RigParams, runtime_fields
from pamgen.model.symbols import build_view, casadi_param_vector, specialise, with_constants
from pamgen.model.trace import Trace
from pamgen.model.valve_inverse import crossing_voltage

#: set-point voltages this close to a voltage limit count as saturated, V
SATURATION_TOL_V = 1.0e-6


@dataclass(frozen=True)
class ControllerKernels:
    """CasADi functions of the controller.

    Attributes
    ----------
    update, output, init, ack, gains : casadi.Function
        The kernels (see module docstring); ``init(prm, gains, meas, ref, braked) -> (state,
        status)``, ``ack(prm, gains, state, meas, ref, braked) -> (state_next, status)`` and
        ``gains(prm) -> gains``.
    update_traced : casadi.Function
        ``update`` with the named intermediates of :func:`sample_step` as extra outputs
        *before* its own, and with a sixth input, ``valve_flow``: the flow limits of an
        accepted pressure reading (what the C is printed from; the same values as ``update``
        when ``valve_flow`` is ``valve_flow(prm, gains, meas)``).
    update_trace : list of (str, str)
        ``(section, name)`` of each extra output of ``update_traced``.
    valve_flow : casadi.Function
        ``valve_flow(prm, gains, meas) -> valve_flow``: the valve's full inflow and outflow
        at the measured pressure, kg/s (:mod:`pamgen.model.measured_flow`), which
        ``pam_ctrl_step`` computes once per sample for the governor and the law.
    """

    update: ca.Function
    output: ca.Function
    init: ca.Function
    ack: ca.Function
    gains: ca.Function
    update_traced: ca.Function | None = None
    update_trace: tuple[tuple[str, str], ...] = ()
    valve_flow: ca.Function | None = None


def output_voltage(prm: Any, e_V: Any, status: Any, direct: Any, u_direct: Any) -> tuple[Any, Any]:
    """The set-point voltage within the limits, and the status with the saturation bit.

    The update's effective voltage carried across the dead zone
    (:func:`pamgen.model.valve_inverse.crossing_voltage`), or the directly chosen voltage.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    e_V : casadi.SX
        The effective voltage the update commands (beyond the dead zone), V.
    status : casadi.SX
        The update's status bits, as a real.
    direct : casadi.SX
        Non-zero: use ``u_direct`` instead of ``e_V``.
    u_direct : casadi.SX
        The voltage the update chose directly, V.

    Returns
    -------
    tuple of casadi.SX
        The valve set-point voltage within its limits (V) and the status with
        ``VALVE_SATURATED``.
    """
    v = prm.valve
    u_cross = crossing_voltage(e_V, v.zero_shift_V, v.deadzone_halfwidth_V, v.blend_width_V)
    u = ca.if_else(direct != 0.0, u_direct, u_cross)
    u = ca.fmin(ca.fmax(u, v.voltage_min_V), v.voltage_max_V)
    sat = ca.logic_or(
        u >= v.voltage_max_V - SATURATION_TOL_V, u <= v.voltage_min_V + SATURATION_TOL_V
    )
    bit = float(sg.status_bit("VALVE_SATURATED"))
    return u, status + bit * sat


def build_kernels(params: RigParams, merge_repeated: bool = True) -> ControllerKernels:
    """Build all controller kernels for one parameter set.

    The kernels of the last few parameter sets are kept in this process (a command such as
    ``pamgen reidentify`` builds them for generation, the SIL check and the analysis): the
    CasADi functions are immutable, so a kept result is the same as a new one.
    :func:`build_kernels_uncached` always builds.

    Parameters
    ----------
    params : RigParams
        Parameters; what they fix at generation time is baked in
        (:func:`pamgen.model.symbols.specialise`), everything else stays a symbolic input.
    merge_repeated : bool
        Apply ``casadi.cse`` (the same values; ``False`` gives the graphs exactly as the
        equations build them, for the benchmark's CasADi baseline).

    Returns
    -------
    ControllerKernels
        The CasADi functions.
    """
    return _kept_kernels(params, merge_repeated)


@functools.lru_cache(maxsize=4)
def _kept_kernels(params: RigParams, merge_repeated: bool) -> ControllerKernels:
    return build_kernels_uncached(params, merge_repeated)


def build_kernels_uncached(params: RigParams, merge_repeated: bool = True) -> ControllerKernels:
    """:func:`build_kernels` without the kept results: the graphs built anew (same values).

    Parameters
    ----------
    params : RigParams
        Parameters.
    merge_repeated : bool
        Apply ``casadi.cse``.

    Returns
    -------
    ControllerKernels
        The CasADi functions.
    """
    prm_vec, prm = casadi_param_vector()
    with_constants(prm, params)  # the valve's flow law (generation-time)
    specialise(prm, params)  # what these parameters fix at generation time
    gains = ca.SX.sym("gains", gain_size())
    st = ca.SX.sym("state", len(sg.STATE))
    y = ca.SX.sym("meas", len(sg.MEAS))
    r = ca.SX.sym("ref", len(sg.REF))
    opts = {"live_variables": False}
    vf = ca.SX.sym("valve_flow", 2)
    tr = Trace()
    up = step.sample_step(prm, gains, st, y, r)
    # the printed update: the flow limits of an accepted reading from the valve_flow kernel
    up_tr = step.sample_step(prm, gains, st, y, r, tr, (vf[0], vf[1]))
    # casadi.cse merges the subexpressions the equations build twice (the valve's flow at
    # both voltage limits shares its pressure terms, the compensation force appears in the
    # command and in the back-calculation): the same operations on the same operands, so the
    # same values, computed once
    names = ("e_V", "state", "diag", "status", "direct", "u_direct")
    merge = ca.cse if merge_repeated else (lambda x: x)
    # every division by a parameter-only value multiplies by its reciprocal, a derived
    # constant of the generated code (pamgen.model.casadi_graph)
    args = [prm_vec, gains, st, y, r]

    def per_sample(outs: list[Any]) -> list[Any]:
        return merge(divisions_as_products(args, outs, (0, 1)))

    update = ca.Function(
        "ctrl_update",
        args,
        per_sample([up[n] for n in names]),
        ["prm", "gains", "state", "meas", "ref"],
        ["e_V", "state_next", "diag", "status", "direct", "u_direct"],
        opts,
    )
    # the same expressions with the named intermediates first: CasADi sorts depth-first,
    # output by output, so the instructions come section by section (pamgen.model.trace)
    n_tr = len(tr.items)
    args_tr = [*args, vf]
    traced = ca.Function(
        "ctrl_update",
        args_tr,
        merge(divisions_as_products(args_tr, [*tr.outputs(), *(up_tr[n] for n in names)], (0, 1))),
        ["prm", "gains", "state", "meas", "ref", "valve_flow"],
        [*(f"trace_{i}" for i in range(n_tr)), *update.name_out()],
        opts,
    )
    flow = ca.Function(
        "valve_flow",
        [prm_vec, gains, y],
        merge(
            divisions_as_products(
                [prm_vec, gains, y], [ca.vertcat(*measured_flow_capacity(y, prm))], (0, 1)
            )
        ),
        ["prm", "gains", "meas"],
        ["valve_flow"],
        opts,
    )
    e_in, status = ca.SX.sym("e_V"), ca.SX.sym("status")
    direct, u_direct = ca.SX.sym("direct"), ca.SX.sym("u_direct")
    u, st_out = output_voltage(prm, e_in, status, direct, u_direct)
    output = ca.Function(
        "ctrl_output",
        [prm_vec, e_in, status, direct, u_direct],
        merge(divisions_as_products([prm_vec, e_in, status, direct, u_direct], [u, st_out], (0,))),
        ["prm", "e_V", "status", "direct", "u_direct"],
        ["u", "status_out"],
        opts,
    )
    braked = ca.SX.sym("braked")
    g_split = split_gains(gains)
    st_init, init_status = start_state(prm, g_split, y, r, braked)
    init = ca.Function(
        "ctrl_init",
        [prm_vec, gains, y, r, braked],
        merge([ca.vertcat(*st_init), init_status]),
        ["prm", "gains", "meas", "ref", "braked"],
        ["state", "status"],
        opts,
    )
    st_ack, ack_status = ack_state(prm, g_split, [st[i] for i in range(st.numel())], y, r, braked)
    ack = ca.Function(
        "ctrl_ack",
        [prm_vec, gains, st, y, r, braked],
        merge([ca.vertcat(*st_ack), ack_status]),
        ["prm", "gains", "state", "meas", "ref", "braked"],
        ["state_next", "status"],
        opts,
    )
    gfun = gains_function()
    return ControllerKernels(update, output, init, ack, gfun, traced, tuple(tr.labels()), flow)


def printed_update(k: ControllerKernels) -> ca.Function:
    """The update as it is printed: ``update_traced`` without its trace outputs.

    ``ctrl_update(prm, gains, state, meas, ref, valve_flow)``, the flow limits of an accepted
    reading from ``valve_flow`` (the same values as ``k.update`` when ``valve_flow`` is
    ``k.valve_flow(prm, gains, meas)``).
    """
    f = k.update_traced
    assert f is not None
    n_tr = len(k.update_trace)
    sx_in = input_symbols(f)
    return ca.Function(
        "ctrl_update",
        sx_in,
        f.call(sx_in)[n_tr:],
        f.name_in(),
        f.name_out()[n_tr:],
        {"live_variables": False},
    )


def param_view_of(vec: Any) -> Any:
    """View of a flat parameter vector (numpy or SX) in the :mod:`pamgen.model.symbols` layout."""
    return build_view([vec[i] for i in range(len(runtime_fields()))])
