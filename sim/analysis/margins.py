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

import math
from typing import Any

import casadi as ca
import numpy as np

from pamgen.core.extras import require
from pamgen.model.loop_linear import LinearLoop, bridge_voltages
from pamgen.model.parameters import RigParams
from pamgen.model.valve_inverse import (
    build_valve_table,
    crossing_of,
    flow_coordinate,
    forward_flow_function,
)

__all__ = ["bridge_describing_function", "bridge_flow", "state_space"]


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


def bridge_describing_function(
    params: RigParams, p_Pa: float, amplitudes: np.ndarray, n_theta: int = 128, tables: Any = None
) -> np.ndarray:
    """Describing function of the composition valve(crossing(table(mdot))) around zero flow.

    The fundamental's gain N(A) = (1/(pi A)) int_0^{2 pi} f(A sin t) sin t dt of
    f(mdot) = phi(p, X(E_table(p, mdot))) (the actual table, bilinear, the dead-zone crossing
    and the valve model): N -> 0 for amplitudes inside the crossing's dead band, N -> 1 far
    beyond the crossing band.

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
    tables : (ValveTable, callable), optional
        The table and the forward valve map phi of ``params`` (built when absent).

    Returns
    -------
    numpy.ndarray
        N(A), 1.
    """
    tab, phi = tables or (build_valve_table(params), forward_flow_function(params))
    rows, cols = tab.shape
    theta = (np.arange(n_theta) + 0.5) * 2.0 * np.pi / n_theta
    m = np.outer(amplitudes, np.sin(theta))
    x_p = min(max((p_Pa - tab.p_min_Pa) / tab.p_step_Pa, 0.0), rows - 1.0)
    i = min(math.floor(x_p), rows - 2)
    fi = x_p - i
    s = np.asarray(flow_coordinate(ca.DM(m), tab.mdot_max_kg_per_s), float)
    x_s = np.clip((np.clip(s, -1.0, 1.0) + 1.0) / tab.s_step, 0.0, cols - 1.0)
    j = np.minimum(np.floor(x_s).astype(int), cols - 2)
    fj = x_s - j
    t = tab.voltage_V
    top = t[i, j] + fj * (t[i, j + 1] - t[i, j])
    bot = t[i + 1, j] + fj * (t[i + 1, j + 1] - t[i + 1, j])
    u = crossing_of(top + fi * (bot - top), params)
    f = phi(np.full(u.shape, p_Pa), u)
    return (f * np.sin(theta)).sum(axis=1) * (2.0 / n_theta) / amplitudes


def bridge_flow(params: RigParams, p_Pa: float) -> tuple[float, float]:
    """Flows at the crossing band's ends at pressure p, (mdot_lo < 0, mdot_hi > 0), kg/s."""
    phi = forward_flow_function(params)
    lo, hi = bridge_voltages(params)
    return float(phi(np.array(p_Pa), np.array(lo))), float(phi(np.array(p_Pa), np.array(hi)))
