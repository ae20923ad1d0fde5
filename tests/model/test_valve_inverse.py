"""Inverse valve map (eq. 6, section 4.1): the bisection of the exact model and the crossing.

The forward map used as evidence is the parametric valve model (eq. 5-6).  The crossing is
checked against its definition point by point and, composed with the valve, against the exact
inverse: the loop gain it adds is at most ``CROSSING_CATCH_UP_GAIN`` (the old straight bridge
gave up to 8x, docs/analysis.md).  The controller's own inverse against the bisection and the
exact model: tests/verify/test_valve_inverse_accuracy.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pamgen.model.valve_inverse import (
    CROSSING_CATCH_UP_GAIN,
    crossing_inverse,
    crossing_of,
    effective_voltage_range,
    exact_voltage,
    forward_flow_function,
    invert_flow,
)


def cross(params, e):
    return crossing_of(e, params)


@pytest.mark.parametrize("halfwidth", [None, 0.004, 0.0])
def test_crossing_follows_its_definition(ref_params, halfwidth):
    """The reference rig's dead zone (w = 30 b), one narrower than b, and none (X(E) = E)."""
    if halfwidth is not None:
        valve = dataclasses.replace(ref_params.valve, deadzone_halfwidth_V=halfwidth)
        ref_params = dataclasses.replace(ref_params, valve=valve)
    v = ref_params.valve
    b, w, u0 = v.blend_width_V, v.deadzone_halfwidth_V, v.zero_shift_V
    e0 = min(w, b) * (1 - 1 / CROSSING_CATCH_UP_GAIN)
    g = b / (b - e0)
    assert g <= CROSSING_CATCH_UP_GAIN * (1 + 1e-15)
    e = np.linspace(-5 * b, 5 * b, 20001)
    u = cross(ref_params, e)
    if w == 0.0:
        np.testing.assert_allclose(u - u0, e, atol=1e-16)
    # odd about the shifted zero, no jump, non-decreasing
    np.testing.assert_allclose(u - u0, -(cross(ref_params, -e) - u0), atol=1e-15)
    assert np.all(np.diff(u) >= 0)
    assert np.max(np.diff(u)) <= max(w / e0 if e0 else 0, g, 1) * (e[1] - e[0]) * (1 + 1e-9)
    # beyond the band the exact inverse; inside +-e0 within the dead zone
    far = np.abs(e) >= b
    np.testing.assert_allclose(u[far], exact_voltage(ref_params, e[far]), atol=1e-14)
    inner = np.abs(e) <= e0
    assert np.all(np.abs(u[inner] - u0) <= w + 1e-15)
    # on the catch-up the slope is g
    up = (e > e0 * 1.01) & (e < b * 0.99)
    np.testing.assert_allclose(np.diff(u)[up[:-1] & up[1:]] / (e[1] - e[0]), g, rtol=1e-9)


@pytest.mark.parametrize("p_Pa", [1.5e5, 3.0e5, 6.0e5])
def test_crossing_composed_with_the_valve_is_the_exact_inverse_beyond_a_dead_band(ref_params, p_Pa):
    """phi(X(E)) against phi(exact(E)): equal beyond b, zero within e0, and nowhere a slope
    above g (a forward finite difference of the composition)."""
    phi = forward_flow_function(ref_params)
    v = ref_params.valve
    g, b = CROSSING_CATCH_UP_GAIN, v.blend_width_V
    e = np.linspace(-4 * b, 4 * b, 8001)
    pp = np.full(e.shape, p_Pa)
    f_cross, f_exact = phi(pp, cross(ref_params, e)), phi(pp, exact_voltage(ref_params, e))
    far = np.abs(e) >= b
    np.testing.assert_allclose(f_cross[far], f_exact[far], rtol=1e-12, atol=1e-18)
    assert np.all(f_cross[np.abs(e) <= b * (1 - 1 / g) * 0.999] == 0.0)
    slope = np.diff(f_cross) / np.diff(f_exact)
    assert np.nanmax(slope) <= g * (1 + 1e-6)
    assert np.all(np.abs(f_cross) <= np.abs(f_exact) * (1 + 1e-12))  # never more than asked


def test_inverse_saturates_beyond_capacity(ref_params):
    phi = forward_flow_function(ref_params)
    v, g = ref_params.valve, ref_params.gas
    e_min, e_max = effective_voltage_range(ref_params)
    p = np.array([1.2e5, 3e5, 6e5, g.supply_pressure_Pa])
    cap_in = phi(p, np.full(p.shape, v.voltage_max_V))
    e = invert_flow(phi, ref_params, p, cap_in * 1.5 + 1e-6)
    np.testing.assert_allclose(e, e_max, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cross(ref_params, e), v.voltage_max_V, atol=1e-12)
    p = np.array([g.ambient_pressure_Pa, 1.2e5, 3e5, 6e5])
    cap_out = phi(p, np.full(p.shape, v.voltage_min_V))
    e = invert_flow(phi, ref_params, p, cap_out * 1.5 - 1e-6)
    np.testing.assert_allclose(e, e_min, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cross(ref_params, e), v.voltage_min_V, atol=1e-12)


@pytest.mark.parametrize("halfwidth", [None, 0.004, 0.0])
def test_crossing_inverse_gives_the_effective_voltage_back(ref_params, halfwidth):
    if halfwidth is not None:
        valve = dataclasses.replace(ref_params.valve, deadzone_halfwidth_V=halfwidth)
        ref_params = dataclasses.replace(ref_params, valve=valve)
    e = np.concatenate([np.linspace(-0.1, 0.1, 4001), [-4.0, 3.0]])
    np.testing.assert_allclose(crossing_inverse(cross(ref_params, e), ref_params), e, atol=1e-14)
