"""The dead zone at rest and the python-control view of the linearised loop (``pamgen analyze``).

The margins, poles and operating grid are computed at the model level with NumPy and SciPy
(:mod:`pamgen.model.loop_margins`: ``pamgen generate``'s margin gate shares them).  This module
adds what only the analysis report needs:

* at rest, the describing function of the dead-zone bridge (the gain an oscillation of a
  given flow amplitude sees) against the rest loop's margins (:func:`bridge_describing_function`);
* :func:`state_space`: the loop as a python-control ``StateSpace``, for users of python-control
  (the optional ``analyze`` extra) and the tests' cross-check.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from pamgen.core.extras import require
from pamgen.model.controller_kernels import output_voltage
from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.loop_linear import LinearLoop, bridge_voltages
from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view, specialise
from pamgen.model.valve_flow import valve_mass_flow
from pamgen.model.valve_inverse import effective_voltage_for_flow, forward_flow_function

__all__ = ["bridge_describing_function", "bridge_flow", "inverse_valve_flow", "state_space"]


def state_space(loop: LinearLoop) -> Any:
    """The loop transfer L as a python-control ``StateSpace`` (discrete, dt = Ts).

    Needs the ``analyze`` extra (python-control).

    Parameters
    ----------
    loop : LinearLoop
        The linearised loop.

    Returns
    -------
    control.StateSpace
        L from the valve command injected at the break to the command the controller
        returns; the closed loop is ``control.feedback(L, 1)``.
    """
    A, B, C, D = loop.open_loop()
    ct = require("control", "analyze", "pamgen.sim.analysis.margins.state_space")
    return ct.ss(A, B, C, D, loop.sample_period_s)


def inverse_valve_flow(params: RigParams) -> Callable[[float, np.ndarray], np.ndarray]:
    """The composition valve(crossing(inverse(mdot))) at a pressure, as the controller has it.

    The controller's inverse (:func:`pamgen.model.valve_inverse.effective_voltage_for_flow`
    with its flow limits: the fitted flow function where the build fixes the heat capacity
    ratio, :func:`pamgen.model.symbols.specialise`), its dead-zone crossing and voltage
    limits, then the valve model phi of eq. (5-6).

    Parameters
    ----------
    params : RigParams
        The rig.

    Returns
    -------
    callable
        ``f(p_Pa, mdot)``: the flow the valve passes for the desired flows ``mdot`` (an array)
        at the muscle pressure ``p_Pa``, kg/s.
    """
    view = specialise(numeric_view(params), params)  # the controller's generation-time view
    p, m = ca.SX.sym("p"), ca.SX.sym("mdot")
    e = effective_voltage_for_flow(m, *flow_capacity(p, view), view)
    u, _ = output_voltage(view, e, 0.0, 0.0, 0.0)  # the crossing and the voltage limits
    fn = ca.Function("inverse_valve_flow", [p, m], [valve_mass_flow(p, u, view)])

    def f(p_Pa: float, mdot: np.ndarray) -> np.ndarray:
        mm = np.asarray(mdot, float)
        out = fn.map(mm.size)(np.full((1, mm.size), float(p_Pa)), mm.reshape(1, -1))
        return np.asarray(out, float).reshape(mm.shape)

    return f


def bridge_describing_function(
    params: RigParams,
    p_Pa: float,
    amplitudes: np.ndarray,
    n_theta: int = 128,
    flow: Callable[[float, np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Describing function of the composition valve(crossing(inverse(mdot))) around zero flow.

    The fundamental's gain N(A) = (1/(pi A)) int_0^{2 pi} f(A sin t) sin t dt of
    f(mdot) = phi(p, X(E(p, mdot))) (the controller's inverse, the dead-zone crossing and the
    valve model, :func:`inverse_valve_flow`): N -> 0 for amplitudes inside the crossing's dead
    band, N -> 1 far beyond the crossing band.

    Parameters
    ----------
    params : RigParams
        The rig.
    p_Pa : float
        Muscle pressure, Pa.
    amplitudes : numpy.ndarray
        Flow amplitudes A, kg/s.
    n_theta : int
        Quadrature points over one period.
    flow : callable, optional
        :func:`inverse_valve_flow` of ``params`` (built when absent).

    Returns
    -------
    numpy.ndarray
        N(A), 1.
    """
    f_of = flow or inverse_valve_flow(params)
    theta = (np.arange(n_theta) + 0.5) * 2.0 * np.pi / n_theta
    amps = np.asarray(amplitudes, float)
    f = f_of(p_Pa, np.outer(amps, np.sin(theta)))
    return (f * np.sin(theta)).sum(axis=1) * (2.0 / n_theta) / amps


def bridge_flow(params: RigParams, p_Pa: float) -> tuple[float, float]:
    """Flows at the crossing band's ends at pressure p, (mdot_lo < 0, mdot_hi > 0), kg/s."""
    phi = forward_flow_function(params)
    lo, hi = bridge_voltages(params)
    return float(phi(np.array(p_Pa), np.array(lo))), float(phi(np.array(p_Pa), np.array(hi)))
