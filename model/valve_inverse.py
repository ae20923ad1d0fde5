"""Inverse valve map U = phi^-1(p, mdot): the exact inverse of the flow and the dead-zone crossing.

The forward map (eq. 4-6) depends on U only through the effective voltage beyond the dead zone,
U_eff = U - U0 - w for U > U0 + w, U - U0 + w for U < U0 - w and 0 inside (U0 the shifted
zero, w the half-width).  Its plain inverse jumps at mdot = 0 across the dead zone.  The paper
bridges it by a straight line (Sec. 4.1); with a narrow bridge that line ends where the real
valve's flow rises steeply, and the composition inverse∘valve then has up to 8 times the
design's loop gain at slow motion: the linearised loop is unstable at +5 mm/s
(docs/analysis.md).

Here the two parts are separate:

* **Effective voltage** (in the step, :func:`effective_voltage_for_flow`): the E that delivers
  mdot at p.  Flow is proportional to U_eff in each direction (a = c U_eff, both orifice
  laws), so E = E_max mdot / mdot_in(p) for a filling flow and E_min mdot / mdot_out(p) for a
  venting one, from the valve's flow at its voltage limits, which the step computes anyway
  (its flow limits): one division, no table, exact to the flow limits' own error.
  :func:`invert_flow` (bisection of the exact model) is the independent reference the tests
  check it against.
* **Crossing** (in the step, :func:`crossing_voltage`): U = U0 + X(E) with X odd,
  X(E) = w E / e0 for |E| <= e0 (the dead zone crossed), w + g (|E| - e0) up to |E| = b
  (catching up with slope g), w + |E| beyond (the exact inverse), where b = ``blend_width_V``,
  g = :data:`CROSSING_CATCH_UP_GAIN` and e0 = b (1 - 1/g) (for w < b: e0 = w (1 - 1/g) and
  the catch-up slope b / (b - e0); w = 0: X(E) = E).  The voltage never jumps; the
  composition's slope is 0 inside +-e0 (a flow dead band of c e0 per direction), g on the
  catch-up and 1 beyond b, so the loop gain never exceeds g times the design's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import effective_voltage, valve_mass_flow

#: the venting divisor's least magnitude (zero flow at a pressure that can vent nothing), kg/s
MIN_FLOW_KG_PER_S = 1.0e-12
#: bisection steps: the bracket shrinks by 2^-60, below double resolution of any voltage range
_BISECTION_STEPS = 60


#: slope g of inverse∘crossing∘valve on the crossing's catch-up (module docstring): the loop
#: gain there is at most g times the design's (the gain margin of the moving loop is 13.5 dB on the
#: reference rig, docs/analysis.md), and the dead zone is crossed within +-(1 - 1/g) of the blend
#: width (0.2 of it for g = 1.25): a larger g crosses it more slowly in flow but brings the
#: high-gain band back
CROSSING_CATCH_UP_GAIN = 1.25


def _crossing_constants(halfwidth_V: Any, blend_V: Any) -> tuple[Any, Any, Any]:
    """(e0, w / e0, b / (b - e0)) of the crossing: its dead band and its two slopes.

    A dead zone narrower than b is crossed within share * w (none: X(E) = E); the slopes are
    written so that no w divides.  CasADi expressions or floats (``ca.fmin`` of floats is a
    float).
    """
    share = (CROSSING_CATCH_UP_GAIN - 1.0) / CROSSING_CATCH_UP_GAIN
    e0 = share * ca.fmin(halfwidth_V, blend_V)
    k_in = ca.fmax(halfwidth_V, blend_V) / (share * blend_V)
    return e0, k_in, blend_V / (blend_V - e0)


def crossing_voltage(e_V: Any, zero_shift_V: Any, halfwidth_V: Any, blend_V: Any) -> Any:
    """Set-point voltage U = U0 + X(E) for a desired effective voltage E, V.

    X is the odd, continuous crossing of the module docstring: the dead zone is crossed
    while |E| <= e0 = b (1 - 1/g), the exact inverse U0 +- w + E is met at |E| = b with slope g
    in between (g = :data:`CROSSING_CATCH_UP_GAIN`).  A dead zone narrower than b (w < b) is
    crossed within e0 = w (1 - 1/g), with the catch-up slope b / (b - e0) <= g; without a dead
    zone (w = 0) X(E) = E.

    Parameters
    ----------
    e_V : casadi.SX, casadi.DM or float
        Desired effective voltage beyond the dead zone (the table's value), V.
    zero_shift_V, halfwidth_V : casadi.SX or float
        Centre U0 and half-width w of the dead zone, V.
    blend_V : casadi.SX or float
        b, the effective voltage from which on the crossing is the exact inverse, V.

    Returns
    -------
    casadi.SX or casadi.DM
        Set-point voltage (not clipped to the voltage range), V.
    """
    e0, k_in, k_up = _crossing_constants(halfwidth_V, blend_V)

    def clip(x: Any, half: Any) -> Any:
        return ca.fmin(ca.fmax(x, -half), half)

    inner, band = clip(e_V, e0), clip(e_V, blend_V)
    return zero_shift_V + k_in * inner + k_up * (band - inner) + (e_V - band)


def effective_voltage_for_flow(mdot: Any, mdot_in: Any, mdot_out: Any, prm: Any) -> Any:
    """E(p, mdot): the effective voltage that delivers ``mdot`` at a pressure, exactly, V.

    The valve's flow is proportional to the effective voltage in each direction (eq. 4-6,
    :func:`pamgen.model.valve_flow.valve_mass_flow`, both orifice laws:
    ``mdot = max(E, 0) k_in(p) + min(E, 0) k_out(p)``), so the flows at the two voltage
    limits, ``mdot_in = E_max k_in(p)`` and ``mdot_out = E_min k_out(p)``, give the inverse
    without a table: ``E = E_max mdot / mdot_in`` for a filling flow, ``E_min mdot / mdot_out``
    for a venting one, 0 for none.  A flow beyond the valve's is clipped to it (E at the
    voltage limit).  Its error is the flow limits' own: for Saint-Venant with the fitted flow
    function, at most ``FLOW_SHAPE_TOL`` of the choked flow
    (:func:`pamgen.model.valve_flow.valve_flow_limits`); :func:`invert_flow` (bisection of the
    exact law) checks it (tests/verify/test_valve_inverse_accuracy.py).

    Parameters
    ----------
    mdot : casadi.SX
        Desired mass flow into the muscle, kg/s.
    mdot_in, mdot_out : casadi.SX
        The valve's flow at ``voltage_max_V`` (>= 0) and ``voltage_min_V`` (<= 0) at the
        pressure, kg/s.
    prm : SimpleNamespace
        Parameter view (the valve's dead zone and voltage range).

    Returns
    -------
    casadi.SX
        E in [E(U_min), E(U_max)] (:func:`effective_voltage_range`), V.
    """
    v = prm.valve
    e_max = effective_voltage(v.voltage_max_V, v.zero_shift_V, v.deadzone_halfwidth_V)
    e_min = effective_voltage(v.voltage_min_V, v.zero_shift_V, v.deadzone_halfwidth_V)
    m = ca.fmin(ca.fmax(mdot, mdot_out), mdot_in)
    filling = m > 0.0
    # the divisor is the full flow in the flow's direction: |full| >= |m| > 0 when filling or
    # venting; at zero flow a valve that can vent nothing (p = p0) divides 0 by -MIN_FLOW
    full = ca.if_else(filling, mdot_in, ca.fmin(mdot_out, -MIN_FLOW_KG_PER_S))
    return ca.if_else(filling, e_max, e_min) * (m / full)


def crossing_of(e_V: np.ndarray, params: RigParams) -> np.ndarray:
    """:func:`crossing_voltage` evaluated on an array with ``params``' valve (numpy), V.

    Parameters
    ----------
    e_V : numpy.ndarray
        Effective voltages, V.
    params : RigParams
        Parameter set (U0, w, b).

    Returns
    -------
    numpy.ndarray
        Set-point voltages (not clipped to the voltage range), same shape, V.
    """
    v = params.valve
    e = np.asarray(e_V, float)
    out = crossing_voltage(
        ca.DM(e.ravel()), v.zero_shift_V, v.deadzone_halfwidth_V, v.blend_width_V
    )
    return np.asarray(out, float).reshape(e.shape)


def crossing_inverse(u_V: np.ndarray, params: RigParams) -> np.ndarray:
    """E = X^-1(U - U0): the effective voltage whose crossing is the set-point voltage U, V.

    X is strictly increasing (slopes w / e0, b / (b - e0) and 1, all > 0), so every voltage
    has one E: the verification measures the float error of the command in E, where it is
    smooth, and carries it through the crossing (:mod:`pamgen.verify.golden`).

    Parameters
    ----------
    u_V : numpy.ndarray
        Set-point voltages, V.
    params : RigParams
        Parameter set (U0, w, b).

    Returns
    -------
    numpy.ndarray
        Effective voltages, V (:func:`crossing_voltage` of them gives ``u_V`` back).
    """
    v = params.valve
    w, b = v.deadzone_halfwidth_V, v.blend_width_V
    e0, k_in, k_up = _crossing_constants(w, b)
    d = np.asarray(u_V, float) - v.zero_shift_V
    a = np.abs(d)
    e = np.where(a <= w, a / k_in, np.where(a <= w + b, e0 + (a - w) / k_up, a - w))
    return np.sign(d) * e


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


def effective_voltage_range(params: RigParams) -> tuple[float, float]:
    """(E at the lowest, E at the highest set-point voltage), V."""
    v = params.valve
    return (
        v.voltage_min_V - v.zero_shift_V + v.deadzone_halfwidth_V,
        v.voltage_max_V - v.zero_shift_V - v.deadzone_halfwidth_V,
    )


def exact_voltage(params: RigParams, e_V: np.ndarray) -> np.ndarray:
    """The set-point voltage whose effective voltage is E (the inverse without crossing), V."""
    v = params.valve
    e = np.asarray(e_V, float)
    return v.zero_shift_V + e + np.sign(e) * v.deadzone_halfwidth_V


def invert_flow(
    phi: Callable[[np.ndarray, np.ndarray], np.ndarray],
    params: RigParams,
    p: np.ndarray,
    mdot: np.ndarray,
) -> np.ndarray:
    """Effective voltage E(p, mdot) that delivers mdot at p, clipped to the voltage range, V.

    Parameters
    ----------
    phi : callable
        Forward map phi(p, U) (:func:`forward_flow_function`).
    params : RigParams
        Parameter set (dead zone, voltage range).
    p, mdot : numpy.ndarray
        Pressures (Pa) and desired flows (kg/s), same shape.

    Returns
    -------
    numpy.ndarray
        E in [E(U_min), E(U_max)] (:func:`effective_voltage_range`); 0 at zero flow, V.
    """
    p, mdot = np.broadcast_arrays(np.asarray(p, float), np.asarray(mdot, float))
    e_min, e_max = effective_voltage_range(params)
    up = mdot > 0.0
    a = np.where(up, 0.0, e_min)
    b = np.where(up, e_max, 0.0)
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (a + b)
        below = phi(p, exact_voltage(params, mid)) < mdot
        a = np.where(below, mid, a)
        b = np.where(below, b, mid)
    return np.where(mdot == 0.0, 0.0, 0.5 * (a + b))
