"""The independent plant's end stop and holding brake, against hand calculations, C against Python.

The expected values come from the closed-vessel law (a constant choked inflow into a fixed
volume raises the pressure at chi R T mdot / V) and Newton's law at rest (the trolley leaves the
stop once (p - p0) A(0) exceeds m g), computed here, not taken from the plant's code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pamgen.core.resources import reference_params_file
from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.rig.effects import ALL_EFFECTS_ON, validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics

BASE = {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
R_AIR, ETA = 287.058, 1.4


def rig(effects=None):
    return build_rig(read_rig_file(reference_params_file()), BASE, validate_effects(effects or {}))


def choked_inflow(r, u_cmd: float) -> float:
    """Saint-Venant choked inflow at the opening c (U - U0 - w), kg/s (textbook formula)."""
    b = (2 / (ETA + 1)) ** (ETA / (ETA - 1))
    psi = math.sqrt(
        2 * ETA / (R_AIR * r.T_s * (ETA - 1)) * (b ** (2 / ETA) - b ** ((ETA + 1) / ETA))
    )
    return r.valve_c * (u_cmd - r.u_zero - r.u_half) * r.ps * psi


def test_c_equals_python_with_the_stop_and_the_brake():
    r = rig(ALL_EFFECTS_ON)
    py, c = RigPhysics(r), CPlant(r)
    rng = np.random.default_rng(31)
    for _ in range(2000):
        x = np.array(
            [
                rng.uniform(1e5, 8e5),
                rng.choice([rng.uniform(-0.002, 0.0), rng.uniform(0.0, 0.3)]),
                rng.normal(0, 0.05),
                rng.uniform(-7, 7),
                rng.normal(0, 500),
                rng.uniform(-1, 1),
                rng.uniform(1e5, 8e5),
            ]
        )
        u, m, braked = rng.uniform(-7, 7), rng.uniform(40, 130), bool(rng.integers(0, 2))
        np.testing.assert_allclose(c.rhs(x, u, m, braked), py.rhs(x, u, m, braked), rtol=1e-13)


def test_the_deflated_trolley_rests_on_the_stop_until_the_muscle_lifts_the_weight():
    r = rig()
    c = CPlant(r)
    u = r.u_zero + r.u_half + 0.05  # just past the dead zone: a small choked inflow
    x = np.array([r.p0, 0.0, 0.0, u, 0.0, 0.0, r.p0])  # the spool already at the command
    vol0 = r.b0
    pdot = r.chi * r.R * r.T * choked_inflow(r, u) / vol0
    area0 = r.c0
    t_lift = (r.mass * r.g / area0) / pdot  # (p - p0) A(0) = m g
    before, rc, _ = c.advance(x, u, r.mass, 0.98 * t_lift)
    assert rc == 0
    assert before[1] == 0.0 and before[2] == 0.0  # still on the stop
    assert before[0] == pytest.approx(r.p0 + pdot * 0.98 * t_lift, rel=1e-6)
    after, rc, _ = c.advance(x, u, r.mass, 1.05 * t_lift)
    assert rc == 0 and after[1] > 0.0 and after[2] > 0.0  # lifted off


def test_an_engaged_brake_holds_any_force_and_releases_into_newtons_law():
    r = rig()
    c = CPlant(r)
    z = 0.15
    u = r.u_max
    x = np.array([r.p0, z, 0.0, u, 0.0, 0.0, r.p0])
    held, rc, _ = c.advance(x, u, r.mass, 0.3, braked=True)
    assert rc == 0 and held[1] == z and held[2] == 0.0
    assert held[0] > r.p0 + 2.0 * r.mass * r.g / RigPhysics(r).area(z)  # far more than the weight
    dx = c.rhs(held, r.u_zero, r.mass, braked=False)
    want = ((held[0] - r.p0) * RigPhysics(r).area(z) - r.mass * r.g) / r.mass
    assert dx[2] == pytest.approx(want, rel=1e-12)
    assert c.rhs(held, r.u_zero, r.mass, braked=True)[2] == 0.0


def test_a_trolley_that_falls_onto_the_stop_stays_there():
    r = rig()
    c = CPlant(r)
    x = np.array([r.p0, 0.005, -0.05, r.u_zero, 0.0, 0.0, r.p0])
    # free fall from 5 mm at 5 cm/s: at the stop after about 0.025 s
    out, rc, _ = c.advance(x, r.u_zero, r.mass, 0.2)
    assert rc == 0
    assert out[1] == 0.0 and out[2] == 0.0
