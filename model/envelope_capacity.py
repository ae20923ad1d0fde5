"""The valve's full flow at a muscle pressure.

Part of the rig's envelope (:mod:`pamgen.model.envelope`): a move needs a mass flow within
what the valve passes at the pressure it needs (``pam_traj_check``), a reference governed
online within what it passes at the measured pressure (:mod:`pamgen.model.governor`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model.valve_flow import (
    valve_flow_limits,
)

__all__ = ["flow_capacity"]


def flow_capacity(p: Any, prm: Any) -> tuple[Any, Any]:
    """The valve's full inflow (>= 0) and full outflow (<= 0) at the muscle pressure ``p``, kg/s.

    Eq. (6) at the voltage limits, with ``p`` clamped to [p0, ps] (where the flow law holds);
    in a view specialised for its heat capacity ratio
    (:func:`pamgen.model.symbols.specialise`) the fitted flow function the law uses
    (:func:`pamgen.model.valve_flow.valve_flow_limits`).
    """
    g = prm.gas
    p_valve = ca.fmin(ca.fmax(p, g.ambient_pressure_Pa), g.supply_pressure_Pa)
    return valve_flow_limits(p_valve, prm, getattr(prm, "flow_shape_eta", None))
