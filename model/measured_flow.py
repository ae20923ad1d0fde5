"""The valve's full flow at the measured pressure: one value per sample, read by two stages.

``pam_ctrl_step`` computes it first (``<prefix>_kernel_valve_flow``); the reference governor
(:mod:`pamgen.model.governor`) bounds its envelope with it, and the tracking law
(:mod:`pamgen.model.controller_step`) takes it for its flow limits and the anti-windup whenever
it accepts the pressure reading.  Then the law's own flow at the pressure it uses would be the
same operations on the same operands: the reading is finite, so the governor's substitute for a
non-finite one is not taken, and both clamp it into the flow law's range the same way.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model.controller_state import corrected_pressure
from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.logic import finite

__all__ = ["VALVE_FLOW", "measured_flow_capacity"]

#: the values of ``valve_flow`` (the kernels' array of the measured pressure's flow), kg/s
VALVE_FLOW = ("inflow_kg_per_s", "outflow_kg_per_s")


def measured_flow_capacity(y: Any, prm: Any) -> tuple[Any, Any]:
    """The valve's full inflow and outflow at the *measured* pressure, kg/s (in >= 0, out <= 0).

    The reading corrected by the sensor's offset
    (:func:`pamgen.model.controller_state.corrected_pressure`); a non-finite reading counts as
    ``controller.pressure_max_Pa``.

    Parameters
    ----------
    y : casadi.SX
        Measurement ``[z, p]`` (MEAS layout; the pressure as read, Pa).
    prm : SimpleNamespace
        Parameter view.

    Returns
    -------
    tuple
        ``(inflow, outflow)`` in kg/s, as :func:`pamgen.model.envelope_capacity.flow_capacity`.
    """
    p_meas = corrected_pressure(y[1], prm)
    return flow_capacity(ca.if_else(finite(p_meas), p_meas, prm.controller.pressure_max_Pa), prm)
