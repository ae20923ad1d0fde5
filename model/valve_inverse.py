"""Inverse valve map U = phi^-1(p, mdot), computed numerically at generation time.

The forward map (eq. 6) is monotone non-decreasing in U with a flat dead zone around the shifted
zero, so its plain inverse jumps at mdot = 0 from the lower to the upper dead-zone edge.  As in
the paper, the dead zone is widened by a straight line: for flows between
mdot_lo(p) = phi(p, U_lo) and mdot_hi(p) = phi(p, U_hi), with U_lo/U_hi the dead-zone edges moved
out by ``blend_width_V``, U is the straight line from (mdot_lo, U_lo) to (mdot_hi, U_hi).
Outside it, U solves phi(p, U) = mdot by bisection (clipped to the voltage range).

Table coordinates: rows uniform in p on [p0 + 5 % (ps - p0), ps]; columns uniform in the flow
coordinate

    s(mdot) = sign(mdot) (sqrt(|mdot|/M + c^2) - c) / (sqrt(1 + c^2) - c)      on [-1, 1]

(M = mdot_max).  It is linear for |mdot| << c^2 M and like sqrt(|mdot|/M) beyond, so the columns
crowd around zero flow, where the dead zone and the static hold live, without the infinite
slope of a plain square root (which would make U infinitely sensitive to mdot near zero).
c^2 M is the flow at the end of the dead-zone bridge (generation-time constant).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import valve_mass_flow

#: the first table row sits this fraction of (ps - p0) above ambient: at p0 itself no air can
#: leave, so that row would be saturated at the lowest voltage for every outflow and the
#: bilinear blend would spread the saturation into the rows above (lower pressures clamp to it)
LOW_PRESSURE_MARGIN = 0.05
#: bisection steps: the bracket shrinks by 2^-60, below double resolution of any voltage range
_BISECTION_STEPS = 60


@dataclass(frozen=True)
class ValveTable:
    """Inverse valve table and its grid.

    Attributes
    ----------
    p_min_Pa, p_step_Pa : float
        First row pressure and row spacing, Pa.
    mdot_max_kg_per_s : float
        Flow at s = +-1, kg/s.
    knee : float
        c of the flow coordinate (see module docstring), 1.
    s_step : float
        Column spacing in s, 1.
    voltage_V : numpy.ndarray
        (pressure_points, flow_points) set-point voltages, V.
    """

    p_min_Pa: float
    p_step_Pa: float
    mdot_max_kg_per_s: float
    knee: float
    s_step: float
    voltage_V: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns)."""
        return self.voltage_V.shape  # type: ignore[return-value]


def flow_coordinate(mdot: Any, mdot_max: float, knee: float) -> Any:
    """Column coordinate s(mdot) of the table (CasADi expression or float), 1.

    Parameters
    ----------
    mdot : casadi.SX or float
        Mass flow, kg/s.
    mdot_max : float
        Flow at s = 1, kg/s.
    knee : float
        c of the coordinate, 1.

    Returns
    -------
    casadi.SX or float
        s in [-1, 1] for |mdot| <= mdot_max.
    """
    norm = math.sqrt(1.0 + knee * knee) - knee
    return ca.sign(mdot) * (ca.sqrt(ca.fabs(mdot) / mdot_max + knee * knee) - knee) / norm


def flow_of_coordinate(s_col: np.ndarray, mdot_max: float, knee: float) -> np.ndarray:
    """Inverse of :func:`flow_coordinate` (numpy), kg/s."""
    norm = math.sqrt(1.0 + knee * knee) - knee
    a = np.abs(s_col) * norm + knee
    return np.sign(s_col) * mdot_max * (a * a - knee * knee)


def forward_flow_function(params: RigParams) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Vectorised numeric phi(p, U) of the parametric valve model (eq. 5-6).

    Parameters
    ----------
    params : RigParams
        Parameter set.

    Returns
    -------
    callable
        ``phi(p, U)`` for equal-shape arrays, kg/s.
    """
    p, u = ca.SX.sym("p"), ca.SX.sym("U")
    f = ca.Function("phi", [p, u], [valve_mass_flow(p, u, numeric_view(params))])

    maps: dict[int, ca.Function] = {}  # one map per size: a call on row vectors rebuilds it

    def phi(pp: np.ndarray, uu: np.ndarray) -> np.ndarray:
        pp, uu = np.broadcast_arrays(np.asarray(pp, float), np.asarray(uu, float))
        n = pp.size
        if n not in maps:
            maps[n] = f.map(n)
        out = maps[n](pp.ravel()[None, :], uu.ravel()[None, :])
        return np.asarray(out).reshape(pp.shape)

    return phi


def invert_flow(
    phi: Callable[[np.ndarray, np.ndarray], np.ndarray],
    p: np.ndarray,
    mdot: np.ndarray,
    u_lo: float,
    u_hi: float,
    u_min: float,
    u_max: float,
) -> np.ndarray:
    """Numerically invert a monotone valve map with the dead zone bridged by a straight line.

    Parameters
    ----------
    phi : callable
        Forward map phi(p, U), non-decreasing in U, constant in [u_lo, u_hi].
    p, mdot : numpy.ndarray
        Pressures (Pa) and desired flows (kg/s), same shape.
    u_lo, u_hi : float
        Ends of the bridging line (dead-zone edges moved out by the blend width), V.
    u_min, u_max : float
        Voltage range, V.

    Returns
    -------
    numpy.ndarray
        Set-point voltages, V.
    """
    p, mdot = np.broadcast_arrays(np.asarray(p, float), np.asarray(mdot, float))
    m_lo, m_hi = phi(p, np.full(p.shape, u_lo)), phi(p, np.full(p.shape, u_hi))
    up = mdot > m_hi
    down = mdot < m_lo
    a = np.where(up, u_hi, u_min)
    b = np.where(up, u_max, u_lo)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (a + b)
        below = phi(p, mid) < mdot
        a = np.where(below, mid, a)
        b = np.where(below, b, mid)
    solved = 0.5 * (a + b)
    span = m_hi - m_lo
    frac = np.divide(mdot - m_lo, span, out=np.full(p.shape, 0.5), where=span > 0)
    line = u_lo + (u_hi - u_lo) * frac
    return np.where(up | down, solved, line)


def build_valve_table(params: RigParams) -> ValveTable:
    """Tabulate the inverse valve map on the generation-time grid.

    Parameters
    ----------
    params : RigParams
        Parameter set (valve, pressures, table sizes).

    Returns
    -------
    ValveTable
        The table and its grid.
    """
    g, v, tb = params.gas, params.valve, params.table
    phi = forward_flow_function(params)
    p_first = g.ambient_pressure_Pa + LOW_PRESSURE_MARGIN * (
        g.supply_pressure_Pa - g.ambient_pressure_Pa
    )
    p_rows = np.linspace(p_first, g.supply_pressure_Pa, tb.pressure_points)
    m_in = float(phi(np.array(g.ambient_pressure_Pa), np.array(v.voltage_max_V)))
    m_out = -float(phi(np.array(g.supply_pressure_Pa), np.array(v.voltage_min_V)))
    mdot_max = max(m_in, m_out)
    u_lo = v.zero_shift_V - v.deadzone_halfwidth_V - v.blend_width_V
    u_hi = v.zero_shift_V + v.deadzone_halfwidth_V + v.blend_width_V
    bridge = max(float(np.max(np.abs(phi(p_rows, np.full(p_rows.shape, u))))) for u in (u_lo, u_hi))
    knee = math.sqrt(bridge / mdot_max)
    s_cols = np.linspace(-1.0, 1.0, tb.flow_points)
    mdot_cols = flow_of_coordinate(s_cols, mdot_max, knee)
    pp, mm = np.meshgrid(p_rows, mdot_cols, indexing="ij")
    volts = invert_flow(phi, pp, mm, u_lo, u_hi, v.voltage_min_V, v.voltage_max_V)
    return ValveTable(
        float(p_rows[0]),
        float(p_rows[1] - p_rows[0]),
        mdot_max,
        knee,
        float(s_cols[1] - s_cols[0]),
        volts,
    )
