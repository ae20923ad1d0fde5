"""The valve's full flow at a muscle pressure: exact, and as a cheap inscribed lower bound.

Part of the rig's envelope (:mod:`pamgen.model.envelope`): a move needs a mass flow within
what the valve passes at the pressure it needs (``pam_traj_check``), a reference governed
online within what it passes at the measured pressure (:mod:`pamgen.model.governor`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model.valve_flow import (
    ISO_6358,
    critical_pressure_ratio,
    flow_law_of,
    valve_flow_limits,
)

__all__ = ["flow_capacity", "flow_capacity_bound"]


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


#: segments of the inscribed lower bound of the valve's full inflow, and the ratio by which
#: their nodes close in on the supply pressure (where the flow falls like a square root)
CAPACITY_IN_SEGMENTS, CAPACITY_IN_RATIO = 5, 0.4
#: segments of the bound of the full outflow below the choked range (uniform in pressure)
CAPACITY_OUT_SEGMENTS = 6


def _critical_ratio(prm: Any) -> Any:
    if flow_law_of(prm) == ISO_6358:
        return prm.valve.critical_ratio
    return critical_pressure_ratio(prm.gas.heat_capacity_ratio)


def _min_of_lines(p: Any, nodes: list[tuple[Any, Any]], start: Any) -> Any:
    """min(start, lines through consecutive nodes) at ``p``: a concave polyline's value."""
    out = start
    for (p_a, m_a), (p_b, m_b) in zip(nodes[:-1], nodes[1:], strict=True):
        slope = (m_b - m_a) / (p_b - p_a)
        out = ca.fmin(out, (m_a - slope * p_a) + slope * p)  # intercept: parameter-only
    return out


def flow_capacity_bound(p: Any, prm: Any) -> tuple[Any, Any]:
    """Inscribed lower bounds of :func:`flow_capacity`'s magnitudes: (inflow, outflow), kg/s.

    Both full flows are concave in the muscle pressure on [p0, ps] (the choked flows are
    constant and linear; the subsonic ones fall like square roots toward ps and rise from 0
    at p0), so the polyline through their values at a few parameter-only pressures lies below
    them and equals the minimum of its lines: a few multiply-adds and minima per sample, no
    power, every node a derived constant.  The inflow's nodes close in on ps
    (:data:`CAPACITY_IN_RATIO`), the outflow's are uniform up to the choked range, above which
    the bound is the choked line itself.  The gap to the exact flows (a few percent of the
    choked flow on the reference rig) is what a decision taken on the bound gives away;
    ``tests/model/test_envelope.py`` checks the bound below the exact flows.  The nodes are
    :func:`flow_capacity`'s (the fitted flow function in a specialised view).

    Returns
    -------
    tuple of casadi.SX
        The inflow bound (>= 0) and the magnitude of the outflow bound (>= 0), kg/s.
    """
    g = prm.gas
    p0, ps = g.ambient_pressure_Pa, g.supply_pressure_Pa
    p_c = ca.fmin(ca.fmax(p, p0), ps)
    b = _critical_ratio(prm)
    gap = (1.0 - b) * ps
    p_in = [ps - gap * CAPACITY_IN_RATIO**k for k in range(CAPACITY_IN_SEGMENTS)] + [ps]
    m_in = [flow_capacity(x, prm)[0] for x in p_in[:-1]] + [0.0]
    inflow = _min_of_lines(p_c, list(zip(p_in, m_in, strict=True)), m_in[0])
    p_top = p0 / b
    p_out = [
        p0 + (p_top - p0) * (k / CAPACITY_OUT_SEGMENTS) for k in range(1, CAPACITY_OUT_SEGMENTS + 1)
    ]
    m_out = [-flow_capacity(x, prm)[1] for x in p_out]
    choked = m_out[-1] / p_top * p_c
    outflow = _min_of_lines(p_c, [(p0, 0.0), *zip(p_out, m_out, strict=True)], choked)
    return inflow, outflow
