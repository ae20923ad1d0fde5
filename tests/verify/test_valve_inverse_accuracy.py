"""The controller's inverse valve map against the exact valve model, over the envelope.

The update commands the effective voltage ``E = E_max mdot / mdot_in(p)`` (filling) or
``E_min mdot / mdot_out(p)`` (venting) from the flow limits it computes anyway
(:func:`pamgen.model.valve_inverse.effective_voltage_for_flow`; for Saint-Venant the limits use
the fitted flow function).  Two independent checks: the exact forward model (eq. 5-6 with
``exp``/``log``, :func:`pamgen.model.valve_inverse.forward_flow_function`) at that voltage,
carried across the dead zone by the crossing, delivers the demanded flow; and the voltage
equals the bisection of the exact model (:func:`pamgen.model.valve_inverse.invert_flow`).  Both
orifice laws, pressures from ambient to supply, demands over the whole flow range and beyond it
(clipped at the voltage limits).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.symbols import numeric_view, specialise
from pamgen.model.valve_flow import FLOW_SHAPE_TOL
from pamgen.model.valve_inverse import (
    crossing_of,
    effective_voltage_for_flow,
    effective_voltage_range,
    forward_flow_function,
    invert_flow,
)
from tests.support.sil_support import reference_params

N = 4000


def _iso(params):
    return params.replace(valve__flow_law=1, valve__critical_ratio=0.3)


def _controller_inverse(params):
    """E(p, mdot) as the update computes it (the specialised view: the fitted flow function)."""
    prm = specialise(numeric_view(params), params)
    p, m = ca.SX.sym("p"), ca.SX.sym("m")
    m_in, m_out = flow_capacity(p, prm)
    e = effective_voltage_for_flow(m, m_in, m_out, prm)
    f = ca.Function("e", [p, m], [e, m_in, m_out]).map(N)
    return lambda pp, mm: tuple(np.asarray(x).ravel() for x in f(pp[None, :], mm[None, :]))


@pytest.mark.parametrize("law", ["saint_venant", "iso6358"])
def test_the_inverse_delivers_the_demanded_flow_through_the_exact_model(law):
    params = reference_params() if law == "saint_venant" else _iso(reference_params())
    g, v = params.gas, params.valve
    phi, inverse = forward_flow_function(params), _controller_inverse(params)
    rng = np.random.default_rng(31 if law == "saint_venant" else 32)
    p = rng.uniform(g.ambient_pressure_Pa * 1.001, g.supply_pressure_Pa * 0.999, N)
    cap_in = phi(p, np.full(N, v.voltage_max_V))
    cap_out = -phi(p, np.full(N, v.voltage_min_V))
    frac = rng.uniform(-1.0, 1.0, N)
    mdot = np.where(frac > 0, frac * cap_in, frac * cap_out)
    e, m_in, m_out = inverse(p, mdot)
    # the limits the law computes are the exact model's at the voltage limits
    choked = max(np.max(cap_in), np.max(cap_out))
    tol = (FLOW_SHAPE_TOL if law == "saint_venant" else 1e-12) * choked
    assert np.max(np.abs(m_in - cap_in)) <= tol
    assert np.max(np.abs(-m_out - cap_out)) <= tol
    u = crossing_of(e, params)
    # beyond the crossing band the crossing is the exact inverse of the dead zone: the flow
    # delivered is the demand, to the flow limits' error scaled by the demand's share of them
    edge = v.zero_shift_V + np.sign(e) * (v.deadzone_halfwidth_V + v.blend_width_V)
    beyond = np.abs(e) > v.blend_width_V
    assert beyond.mean() > 0.98
    err = np.abs(phi(p, u) - mdot)[beyond]
    assert np.max(err) <= 2.0 * tol
    # (beyond the band the voltage is beyond the dead zone's edge)
    assert np.all(np.abs(u - v.zero_shift_V)[beyond] >= np.abs(edge - v.zero_shift_V)[beyond])
    # and E is the bisection of the exact model, within the same error carried by dE/dmdot
    e_bis = invert_flow(phi, params, p, mdot)
    e_min, e_max = effective_voltage_range(params)
    slope = np.where(mdot > 0, e_max / cap_in, e_min / -cap_out)
    assert np.all(np.abs(e - e_bis) <= np.abs(slope) * 2.0 * tol + 1e-12)


def test_a_demand_beyond_the_valve_gives_the_voltage_limit_and_no_flow_gives_zero():
    params = reference_params()
    g, v = params.gas, params.valve
    phi, inverse = forward_flow_function(params), _controller_inverse(params)
    rng = np.random.default_rng(33)
    p = rng.uniform(g.ambient_pressure_Pa, g.supply_pressure_Pa, N)
    cap_in = phi(p, np.full(N, v.voltage_max_V))
    cap_out = -phi(p, np.full(N, v.voltage_min_V))
    e_min, e_max = effective_voltage_range(params)
    e, _, _ = inverse(p, cap_in * rng.uniform(1.0, 5.0, N) + 1e-9)
    assert np.allclose(e, e_max, rtol=1e-12, atol=0.0)
    e, _, _ = inverse(p, -cap_out * rng.uniform(1.0, 5.0, N) - 1e-9)
    assert np.allclose(e, e_min, rtol=1e-12, atol=0.0)
    # zero demand: E = 0, at ambient (nothing can vent) and at supply (nothing can fill) too
    p_edge = np.concatenate([np.full(2, g.ambient_pressure_Pa), np.full(2, g.supply_pressure_Pa)])
    p_all = np.concatenate([p[: N - 4], p_edge])
    e, _, _ = inverse(p_all, np.zeros(N))
    assert np.all(e == 0.0) and np.all(np.isfinite(e))
