"""The start-up's model pieces against hand calculations, scipy and the independent plant.

The start condition and hold band are recomputed here from their formulas (docs/startup.md)
with the parameter file's numbers; the position loop's poles come from numpy's polynomial
roots; the highest holdable position from scipy's root finder on A(z); the valve's inverse from
the independent plant's own flow law (sim/rig), not from the model it was derived from.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from pamgen.model import startup_signals as ss
from pamgen.model.parameters import flatten
from pamgen.model.startup import (
    flow_voltage,
    highest_holdable,
    loop_gains,
)
from pamgen.model.startup_kernels import build_startup_kernels, start_condition_function
from pamgen.model.symbols import numeric_view
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.startup_loop import drawn_rig
from tests.support.sil_support import reference_params


def _area(params, z):
    c = params.muscle.area_coeffs
    return sum(ci * z**i for i, ci in enumerate(c))


def test_start_condition_is_the_hold_band_around_the_equilibrium_pressure():
    P = reference_params()
    fn = start_condition_function()
    prm = np.asarray(flatten(P), float)
    g, ld = P.gas, P.load
    rng = np.random.default_rng(301)
    n_in = n_out = 0
    for _ in range(400):
        z = float(rng.uniform(0.0, P.controller.z_max_m))
        weight = ld.mass_kg * ld.gravity_m_per_s2
        p_eq = g.ambient_pressure_Pa + weight / _area(P, z)
        band = P.supervision.hold_band * (p_eq - g.ambient_pressure_Pa)
        p = float(p_eq + rng.uniform(-2.0, 2.0) * band)
        # pam_ctrl_init's rule (docs/supervision.md): |(p - p0) A(z) - m g| <= hold_band m g
        want = abs((p - g.ambient_pressure_Pa) * _area(P, z) - weight) <= (
            P.supervision.hold_band * weight
        )
        got = float(fn(prm, [z, p], 0.0)) == 1.0
        assert got == want, (z, p, p_eq, band)
        assert float(fn(prm, [z, p], 1.0)) == 1.0  # braked: any valid pressure
        n_in, n_out = n_in + want, n_out + (not want)
    assert n_in > 100 and n_out > 100
    for y in ([np.nan, 2e5], [0.1, np.nan], [0.1, 0.0], [0.1, 1.01e6], [1e3, 2e5], [0.1, np.inf]):
        assert float(fn(prm, y, 1.0)) == 0.0, y  # readings init would refuse, braked or not


def test_the_band_admits_every_plus_minus_ten_percent_plant_at_rest():
    """The true hold pressure of +-10 % mass and area draws lies inside the band (the reason for
    its share); evidence: the independent plant's own rest state."""
    P = reference_params()
    fn = start_condition_function()
    prm = np.asarray(flatten(P), float)
    rng = np.random.default_rng(302)
    for _ in range(300):
        rig = drawn_rig(P, rng)
        z = float(rng.uniform(P.controller.z_min_m, P.controller.z_max_m))
        x = RigPhysics(rig).rest_state(z)
        assert float(fn(prm, [z, x[0]], 0.0)) == 1.0


def test_the_position_loop_has_a_triple_pole_at_the_slowest_tracking_pole():
    P = reference_params()
    kv, kp, ki = (float(x) for x in loop_gains(numeric_view(P)))
    m, fv = P.load.mass_kg, P.load.viscous_friction_Ns_per_m
    roots = np.roots([m, fv + m * kv, m * kp, m * ki])
    w = min(abs(x) for x in P.controller.tracking_poles_per_s)
    np.testing.assert_allclose(np.sort(roots.real), [-w, -w, -w], rtol=1e-4)
    assert np.all(np.abs(roots.imag) < 1e-3 * w)


def test_highest_holdable_position_against_scipy():
    P = reference_params()
    ld, c, g = P.load, P.controller, P.gas
    need = (1 + P.supervision.hold_band) * (
        ld.mass_kg * ld.gravity_m_per_s2 + ld.coulomb_friction_N
    )
    z_star = brentq(
        lambda z: (c.pressure_max_Pa - g.ambient_pressure_Pa) * _area(P, z) - need,
        c.z_min_m,
        c.z_max_m,
    )
    got = float(highest_holdable(numeric_view(P)))
    assert got == pytest.approx(z_star, abs=1e-9)
    cfg = np.asarray(build_startup_kernels(P).config(flatten(P)), float).ravel()
    i = [s.name for s in ss.CONFIG].index("z_goal_max_m")
    assert cfg[i] == pytest.approx(min(z_star, c.z_max_m - 0.02 * (c.z_max_m - c.z_min_m)))
    assert cfg[[s.name for s in ss.CONFIG].index("lift_speed_m_per_s")] <= (
        c.range_return_speed_m_per_s
    )


def test_flow_voltage_inverts_the_independent_plants_valve():
    """Beyond the crossing band the command passes the asked flow through the independent
    plant's valve (sim/rig: its own Saint-Venant law, dead zone and shifted zero)."""
    P = reference_params()
    prm = numeric_view(P)
    rig = RigPhysics(drawn_rig(P, np.random.default_rng(0), spread=0.0))
    p_sym, m_sym = ca.SX.sym("p"), ca.SX.sym("m")
    fv = ca.Function("fv", [p_sym, m_sym], [flow_voltage(prm, p_sym, m_sym)])
    rng = np.random.default_rng(303)
    v = P.valve
    for _ in range(300):
        p = float(rng.uniform(1.2e5, 7.5e5))
        full_in = rig.valve_flow(p, v.voltage_max_V)
        full_out = -rig.valve_flow(p, v.voltage_min_V)
        mdot = float(rng.uniform(-0.9 * full_out, 0.9 * full_in))
        if abs(mdot) < 0.01 * max(full_in, full_out):
            continue  # inside the crossing band the command crosses the dead zone
        u = float(fv(p, mdot))
        assert rig.valve_flow(p, u) == pytest.approx(mdot, rel=1e-9)
    assert float(fv(3e5, 1.0)) == v.voltage_max_V
    assert float(fv(3e5, -1.0)) == v.voltage_min_V
    assert math.isclose(float(fv(3e5, 0.0)), v.zero_shift_V, abs_tol=1e-15)
