"""Inverse valve table U = phi^-1(p, mdot) (eq. 6, section 4.1): accuracy, shape, saturation.

The forward map used as evidence is the parametric valve model (eq. 5-6); the table's flow grid
is reconstructed from its documented column coordinate s(mdot) (``flow_coordinate``, checked
here to be inverted by ``flow_of_coordinate``).
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model.valve_inverse import (
    build_valve_table,
    flow_coordinate,
    flow_of_coordinate,
    forward_flow_function,
    invert_flow,
)


@pytest.fixture(scope="module")
def table_setup(ref_params):
    tab = build_valve_table(ref_params)
    phi = forward_flow_function(ref_params)
    rows, cols = tab.shape
    p = tab.p_min_Pa + tab.p_step_Pa * np.arange(rows)
    s = -1.0 + tab.s_step * np.arange(cols)
    mdot = flow_of_coordinate(s, tab.mdot_max_kg_per_s, tab.knee)
    back = np.array([float(flow_coordinate(x, tab.mdot_max_kg_per_s, tab.knee)) for x in mdot])
    np.testing.assert_allclose(back, s, rtol=0, atol=1e-12)
    return tab, phi, p, mdot


def bridge_ends(params):
    v = params.valve
    return (
        v.zero_shift_V - v.deadzone_halfwidth_V - v.blend_width_V,
        v.zero_shift_V + v.deadzone_halfwidth_V + v.blend_width_V,
    )


def test_table_grid(ref_params, table_setup):
    tab, _, p, mdot = table_setup
    g, tb = ref_params.gas, ref_params.table
    assert tab.shape == (tb.pressure_points, tb.flow_points)
    # the first row sits LOW_PRESSURE_MARGIN of the range above ambient (no outflow at p0)
    from pamgen.model.valve_inverse import LOW_PRESSURE_MARGIN

    p_first = g.ambient_pressure_Pa + LOW_PRESSURE_MARGIN * (
        g.supply_pressure_Pa - g.ambient_pressure_Pa
    )
    assert p[0] == pytest.approx(p_first) and p[-1] == pytest.approx(g.supply_pressure_Pa)
    assert mdot[tb.flow_points // 2] == 0.0  # zero flow is a grid column (odd column count)
    assert np.all(np.isfinite(tab.voltage_V))


def test_table_reproduces_forward_flow_outside_the_bridge(ref_params, table_setup):
    tab, phi, p, mdot = table_setup
    v = ref_params.valve
    u_lo, u_hi = bridge_ends(ref_params)
    n_checked = 0
    for i, pk in enumerate(p):
        m_lo = float(phi(np.array(pk), np.array(u_lo)))
        m_hi = float(phi(np.array(pk), np.array(u_hi)))
        for j, mj in enumerate(mdot):
            U = tab.voltage_V[i, j]
            if m_lo <= mj <= m_hi:
                continue  # on the straight-line bridge
            saturated = (
                U in (v.voltage_min_V, v.voltage_max_V)
                or np.isclose(U, [v.voltage_min_V, v.voltage_max_V], atol=1e-12).any()
            )
            achieved = float(phi(np.array(pk), np.array(U)))
            if saturated:
                # only where the demand exceeds what the valve can deliver at this pressure
                cap_in = float(phi(np.array(pk), np.array(v.voltage_max_V)))
                cap_out = float(phi(np.array(pk), np.array(v.voltage_min_V)))
                assert mj >= cap_in * (1 - 1e-9) or mj <= cap_out * (1 - 1e-9)
                continue
            # bisection to 2^-60 of the voltage range: flow matches to rounding
            assert abs(achieved - mj) <= 1e-10 * tab.mdot_max_kg_per_s, (i, j, achieved, mj)
            n_checked += 1
    assert n_checked > 0.5 * tab.voltage_V.size


def test_table_monotone_along_rows(table_setup):
    tab, *_ = table_setup
    assert np.all(np.diff(tab.voltage_V, axis=1) >= 0.0)


def test_table_bridge_is_the_straight_line(ref_params, table_setup):
    tab, phi, p, mdot = table_setup
    u_lo, u_hi = bridge_ends(ref_params)
    for i, pk in enumerate(p):
        m_lo = float(phi(np.array(pk), np.array(u_lo)))
        m_hi = float(phi(np.array(pk), np.array(u_hi)))
        inside = (mdot >= m_lo) & (mdot <= m_hi)
        if m_hi > m_lo:
            line = u_lo + (u_hi - u_lo) * (mdot - m_lo) / (m_hi - m_lo)
            np.testing.assert_allclose(tab.voltage_V[i, inside], line[inside], rtol=0, atol=1e-12)
        # the zero-flow column always lies on the bridge
        assert inside[mdot.size // 2]


def test_inverse_is_continuous_across_zero_flow(ref_params):
    """No jump: on ever finer flow grids through the dead zone the largest step shrinks ~ h."""
    phi = forward_flow_function(ref_params)
    v = ref_params.valve
    u_lo, u_hi = bridge_ends(ref_params)
    for pk in (1.5e5, 6.0e5):
        m_lo = float(phi(np.array(pk), np.array(u_lo)))
        m_hi = float(phi(np.array(pk), np.array(u_hi)))
        span = 3.0 * max(m_hi, -m_lo)
        steps = []
        for n in (301, 3001):
            md = np.linspace(-span, span, n)
            U = invert_flow(phi, np.full(n, pk), md, u_lo, u_hi, v.voltage_min_V, v.voltage_max_V)
            assert np.all(np.diff(U) >= -1e-12)
            steps.append(np.abs(np.diff(U)).max())
        assert steps[1] < 0.15 * steps[0], steps
        # at the bridge ends the line meets the bisected inverse
        for m_end, u_end in ((m_lo, u_lo), (m_hi, u_hi)):
            d = 1e-9 * span
            U = invert_flow(
                phi,
                np.full(2, pk),
                np.array([m_end - d, m_end + d]),
                u_lo,
                u_hi,
                v.voltage_min_V,
                v.voltage_max_V,
            )
            assert np.all(np.abs(U - u_end) < 1e-5)


def test_inverse_saturates_beyond_capacity(ref_params):
    phi = forward_flow_function(ref_params)
    v, g = ref_params.valve, ref_params.gas
    u_lo, u_hi = bridge_ends(ref_params)
    p = np.array([1.2e5, 3e5, 6e5, g.supply_pressure_Pa])
    cap_in = phi(p, np.full(p.shape, v.voltage_max_V))
    U = invert_flow(phi, p, cap_in * 1.5 + 1e-6, u_lo, u_hi, v.voltage_min_V, v.voltage_max_V)
    np.testing.assert_allclose(U, v.voltage_max_V, rtol=0, atol=1e-12)
    p = np.array([g.ambient_pressure_Pa, 1.2e5, 3e5, 6e5])
    cap_out = phi(p, np.full(p.shape, v.voltage_min_V))
    U = invert_flow(phi, p, cap_out * 1.5 - 1e-6, u_lo, u_hi, v.voltage_min_V, v.voltage_max_V)
    np.testing.assert_allclose(U, v.voltage_min_V, rtol=0, atol=1e-12)


def test_table_saturated_cells_are_exactly_the_infeasible_demands(ref_params, table_setup):
    tab, phi, p, mdot = table_setup
    v = ref_params.valve
    for i, pk in enumerate(p):
        cap_in = float(phi(np.array(pk), np.array(v.voltage_max_V)))
        cap_out = float(phi(np.array(pk), np.array(v.voltage_min_V)))
        infeasible_up = mdot > cap_in
        infeasible_down = mdot < cap_out
        np.testing.assert_allclose(tab.voltage_V[i, infeasible_up], v.voltage_max_V, atol=1e-12)
        np.testing.assert_allclose(tab.voltage_V[i, infeasible_down], v.voltage_min_V, atol=1e-12)
    # the corner rows really are infeasible somewhere: no inflow at ps, no outflow at p0
    assert tab.voltage_V[-1, -1] == pytest.approx(v.voltage_max_V)
    assert tab.voltage_V[0, 0] == pytest.approx(v.voltage_min_V)
