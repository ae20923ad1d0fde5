"""The rig's envelope (model/envelope.py, model/move_check.py) and its C check pam_traj_check.

Evidence that is not the code under test: the equilibrium of eq. (8)/(12) by hand, the mass
flow from a numerical time derivative of the gas mass p V / (R T) along a planned move
(eq. 1-3 with the polytropic exponent), the planner's exact time-scaling property (a plan
with v/l, a/l^2, j/l^3 is the original one stretched by l), and the closed loop itself: a move
inside the envelope is tracked without lasting saturation, one outside it saturates.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import move_check as mc
from pamgen.model.envelope import move_requirements, plausibility_bounds
from pamgen.model.muscle import muscle_volume, piston_area
from pamgen.model.symbols import numeric_view
from pamgen.model.trajectory import KinematicLimits, eval_plan, plan_move
from tests.support.sil_support import PRECISIONS, c_controller, prm_vector, reference_params


def test_static_requirement_is_the_equilibrium_pressure():
    P = reference_params()
    prm = numeric_view(P)
    ld = P.load
    for z in np.linspace(P.controller.z_min_m, P.controller.z_max_m, 7):
        p_req, mdot, _, _ = move_requirements(z, 0.0, 0.0, 0.0, prm)
        want = P.gas.ambient_pressure_Pa + ld.mass_kg * ld.gravity_m_per_s2 / float(
            piston_area(z, prm)
        )
        assert float(p_req) == pytest.approx(want, rel=1e-12)
        assert float(mdot) == 0.0


def _hand_pressure(P, row, coulomb_tanh):
    """p0 + (m (g + z'') + f_c th + f_v z') / A(z), eq. (8), (9), (12), by hand (th given)."""
    ld = P.load
    area = float(np.polyval(P.muscle.area_coeffs[::-1], row[0]))
    force = ld.mass_kg * (ld.gravity_m_per_s2 + row[2]) + ld.coulomb_friction_N * coulomb_tanh
    return P.gas.ambient_pressure_Pa + (force + ld.viscous_friction_Ns_per_m * row[1]) / area


@pytest.mark.parametrize("move", [(0.3, 0.05, 0.15, 0.5, 5.0), (0.04, 0.29, 0.4, 3.0, 60.0)])
def test_required_flow_is_the_gas_mass_rate_along_a_move(move):
    """mdot = d/dt (p V)/(R T) for an isothermal gas; with the polytropic law of eq. (3) the
    pressure term is divided by chi: mdot = (V p'/chi + p V' z')/(R T).  Checked against a
    central difference of the hand-computed pressure and V(z(t)) along a move, the Coulomb
    friction held at its value (its reversal is a bounded step, not a flow: docs)."""
    P = reference_params()
    prm = numeric_view(P)
    plan = plan_move(move[0], move[1], KinematicLimits(*move[2:]))
    h = 1e-5
    rt = P.gas.R_J_per_kgK * P.gas.T_K
    chi = P.gas.polytropic_exponent
    eps = P.load.friction_tanh_velocity_m_per_s
    for t in np.linspace(0.01, 1.5, 23):
        rows = eval_plan(plan, [t - h, t, t + h])
        th = np.tanh(rows[1][1] / eps)
        p = [_hand_pressure(P, r, th) for r in rows]
        assert float(move_requirements(*rows[1], prm)[0]) == pytest.approx(p[1], rel=1e-7)
        vol = [float(np.polyval(P.muscle.volume_coeffs[::-1], r[0])) for r in rows]
        pdot, vdot = (p[2] - p[0]) / (2 * h), (vol[2] - vol[0]) / (2 * h)
        want = (vol[1] * pdot / chi + p[1] * vdot) / rt
        got = float(move_requirements(*rows[1], prm)[1])
        assert got == pytest.approx(want, rel=1e-5, abs=1e-9), t


def test_coulomb_reversal_is_a_bounded_mass_of_air():
    """What the envelope leaves out: the reversal's step of 2 f_c in the force.  Its air,
    V 2 f_c / (chi R T A), is what the valve's full flow at the holding pressure delivers in
    at most 25 ms anywhere in the operating range (4-21 ms on the reference rig): a
    transient of the loop, not a flow a move must be planned for."""
    P = reference_params()
    prm = numeric_view(P)
    g = P.gas
    rt = g.R_J_per_kgK * g.T_K
    for z in np.linspace(P.controller.z_min_m, P.controller.z_max_m, 9):
        area = float(piston_area(z, prm))
        air = (
            float(muscle_volume(z, prm))
            * 2
            * P.load.coulomb_friction_N
            / (g.polytropic_exponent * rt * area)
        )
        p_hold = float(move_requirements(z, 0.0, 0.0, 0.0, prm)[0])
        _, _, m_in, m_out = move_requirements(z, 0.0, 0.0, 0.0, prm)
        assert p_hold < P.controller.pressure_max_Pa
        assert air / min(float(m_in), -float(m_out)) < 0.025, z


def test_plausibility_bounds_exceed_what_the_rig_can_do():
    """Full supply on the largest area of the range, a load of half the mass: the bound is
    above it (margins), and far above the fig5 move."""
    P = reference_params()
    prm = numeric_view(P)
    b = plausibility_bounds(prm)
    zs = np.linspace(P.controller.z_min_m, P.controller.z_max_m, 301)
    a_max = (P.gas.supply_pressure_Pa - P.gas.ambient_pressure_Pa) * max(
        float(piston_area(z, prm)) for z in zs
    ) / (0.5 * P.load.mass_kg) + P.load.gravity_m_per_s2
    assert float(b.accel_m_per_s2) >= a_max
    assert float(b.velocity_m_per_s) > 1.0 and float(b.jerk_m_per_s3) > 100.0


@pytest.fixture(scope="module")
def random_plans():
    rng = np.random.default_rng(90210)
    P = reference_params()
    out = []
    for _ in range(40):
        z0, z1 = rng.uniform(P.controller.z_min_m, P.controller.z_max_m, 2)
        lim = KinematicLimits(rng.uniform(0.02, 1.0), rng.uniform(0.1, 10.0), rng.uniform(1, 300))
        out.append((plan_move(z0, z1, lim), lim))
    return out


def test_slowdown_is_the_time_stretch_that_fits(random_plans):
    P = reference_params()
    verdicts = set()
    for plan, lim in random_plans:
        res = mc.check_move(P, plan)
        verdicts.add(res.verdict)
        if res.verdict == mc.FITS:
            assert res.margin <= 0
        if res.verdict != mc.SLOWER:
            continue
        for factor, fits in ((res.slowdown * 1.001, True), (res.slowdown * 0.99, False)):
            lam = factor
            stretched = plan_move(
                plan[0 + 1],
                plan[-3],
                KinematicLimits(lim.v_max / lam, lim.a_max / lam**2, lim.j_max / lam**3),
            )
            again = mc.check_move(P, stretched)
            assert (again.verdict == mc.FITS) == fits, (lim, res, factor, again)
    assert {mc.FITS, mc.SLOWER} <= verdicts


def test_a_load_the_supply_cannot_hold_never_fits():
    heavy = reference_params().replace(load__mass_kg=130.0)
    plan = plan_move(0.3, 0.05, KinematicLimits(0.15, 0.5, 5.0))
    assert mc.check_move(heavy, plan).verdict == mc.NEVER


@pytest.mark.parametrize("precision", PRECISIONS)
def test_c_check_equals_python(precision, random_plans):
    cc = c_controller(precision)
    prm = prm_vector()
    P = reference_params()
    for plan, _ in random_plans:
        code, (slowdown, margin, t_worst) = cc.traj_check(prm, plan)
        res = mc.check_move(P, plan)
        if abs(res.margin) < 1e-4 * max(1.0, abs(margin)):
            continue  # on the edge: float may decide either way
        assert code == res.verdict
        tol = 1e-9 if precision == "double" else 1e-4
        assert margin == pytest.approx(res.margin, rel=tol, abs=tol)
        if code == mc.SLOWER:
            # the bisection may differ by its last step where a margin is within rounding of 0
            assert slowdown == pytest.approx(res.slowdown, rel=3 * 2.0**-mc.CHECK_STEPS)
    bad = np.array(random_plans[0][0])
    bad[-1] = 0.0  # valid flag
    assert cc.traj_check(prm, bad)[0] == mc.INVALID


def test_inside_the_envelope_is_tracked_outside_it_saturates():
    """The closed loop (generated C, model-consistent truth): fig5 fits and never saturates;
    the same move 3x faster is outside and saturates the valve for tens of ms."""
    from pamgen.model.truth.plant import equilibrium_state
    from pamgen.sim.events import EventLoop

    P = reference_params()
    ev = EventLoop(P)
    for lim, inside in (
        (KinematicLimits(0.15, 0.5, 5.0), True),
        (KinematicLimits(0.45, 4.5, 135.0), False),
    ):
        plan = plan_move(0.3, 0.05, lim)
        assert (mc.check_move(P, plan).verdict == mc.FITS) == inside
        n = 3500
        ref = eval_plan(plan, np.arange(n) * 1e-3 - 0.2)
        r = ev.run(P, equilibrium_state(P, 0.3), ref)
        if inside:
            assert r.longest_saturation_s() == 0.0
        else:
            assert r.longest_saturation_s() > 0.02
