"""The loader's feasibility rules (issue 27), each drawn over its class, against physics.

Every rule is checked on seeded random rigs around the reference, not at the issue's points:
the rule must fire exactly when an independent computation says the rig cannot do what the
rule states.  The independent computations are written here from the physics (hold pressure
by root finding with SciPy, the valve flow of the *independent* plant ``pamgen.sim.rig``, the
ZOH discretisation of :func:`scipy.signal.cont2discrete`), not from the rules' code.
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.signal import cont2discrete

from pamgen.model.param_rules.design import design_matrices, expm, state_feedback
from pamgen.model.param_rules.sampling import sampled_loop
from pamgen.sim.rig.params import build_rig
from pamgen.sim.rig.physics import RigPhysics
from tests.support.hostile_params import reference_data
from tests.support.param_cases import violations_of

N_DRAWS = 16


def _fires(errs: list[str], key: str, text: str) -> bool:
    return any(e.startswith(f"{key}: ") and text in e for e in errs)


def _area(d: dict, z: float) -> float:
    return float(np.polyval(d["muscle"]["area_coeffs"][::-1], z))


def _hold_pressure(d: dict, z: float, h: float) -> float:
    """p solving (p - p0) A(z) (1 - alpha h) = m g, by root finding (not the closed form)."""
    g, ld, mu = d["gas"], d["load"], d["muscle"]
    w = ld["mass_kg"] * ld["gravity_m_per_s2"]

    def balance(p: float) -> float:
        return (p - g["ambient_pressure_Pa"]) * _area(d, z) * (
            1.0 - mu["hysteresis_fraction"] * h
        ) - w

    return brentq(balance, g["ambient_pressure_Pa"], 1e9)


def _zgrid(d: dict, n: int = 81) -> np.ndarray:
    c = d["controller"]
    return np.linspace(c["z_min_m"], c["z_max_m"], n)


def _rig(d: dict) -> RigPhysics:
    """The independent plant of a (possibly infeasible) parameter mapping."""
    secs = {s: dict(d[s]) for s in ("gas", "muscle", "load", "valve", "controller")}
    return RigPhysics(build_rig(secs, {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}))


@pytest.mark.parametrize("seed", range(3))
def test_window_top_warns_iff_the_hold_pressure_exceeds_pressure_max(seed):
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(N_DRAWS):
        d = copy.deepcopy(reference_data())
        d["load"]["mass_kg"] = float(rng.uniform(40.0, 140.0))
        d["muscle"]["hysteresis_fraction"] = float(rng.choice([0.0, rng.uniform(0.0, 0.05)]))
        d["controller"]["pressure_max_Pa"] = float(rng.uniform(6.0e5, 7.9e5))
        need = max(_hold_pressure(d, z, 1.0) for z in _zgrid(d))
        holds_bottom = _hold_pressure(d, _zgrid(d)[0], 1.0) <= d["controller"]["pressure_max_Pa"]
        errs, warns = violations_of(d)
        expect = holds_bottom and need > d["controller"]["pressure_max_Pa"] * (1 + 1e-9)
        fired = _fires(warns, "controller.pressure_max_Pa", "the pressure window should hold")
        assert not _fires(errs, "controller.pressure_max_Pa", "the pressure window")
        if abs(need / d["controller"]["pressure_max_Pa"] - 1.0) > 1e-3:  # off the boundary
            assert fired == expect, (d["load"]["mass_kg"], need, errs)
        hits += fired
    assert 0 < hits < N_DRAWS  # the draws cross the boundary


@pytest.mark.parametrize("seed", range(3))
def test_window_bottom_fires_iff_pressure_min_exceeds_a_hold_pressure(seed):
    rng = np.random.default_rng(100 + seed)
    hits = 0
    for _ in range(N_DRAWS):
        d = copy.deepcopy(reference_data())
        d["load"]["mass_kg"] = float(rng.uniform(30.0, 90.0))
        low = min(_hold_pressure(d, z, -1.0) for z in _zgrid(d))
        p0 = d["gas"]["ambient_pressure_Pa"]
        d["controller"]["pressure_min_Pa"] = max(p0, float(low * rng.uniform(0.7, 1.3)))
        errs, _ = violations_of(d)
        fired = _fires(errs, "controller.pressure_min_Pa", "the pressure window must hold")
        if abs(low / d["controller"]["pressure_min_Pa"] - 1.0) > 1e-3:
            assert fired == (low < d["controller"]["pressure_min_Pa"]), (low, errs)
        hits += fired
    assert 0 < hits < N_DRAWS


def test_window_nowhere_says_so():
    d = copy.deepcopy(reference_data())
    d["controller"]["pressure_min_Pa"] = 7.5e5
    errs, _ = violations_of(d)
    assert any("controller.pressure_min_Pa" in e and "held nowhere" in e for e in errs), errs


@pytest.mark.parametrize("seed", range(3))
def test_coulomb_rule_fires_iff_gravity_cannot_lower_the_load(seed):
    """Lowering at pressure_min needs m g > f_c + (pmin - p0) A(z) (1 + alpha) at every z."""
    rng = np.random.default_rng(200 + seed)
    hits = 0
    for _ in range(N_DRAWS):
        d = copy.deepcopy(reference_data())
        m = float(rng.uniform(30.0, 90.0))
        d["load"]["mass_kg"] = m
        p0 = d["gas"]["ambient_pressure_Pa"]
        d["controller"]["pressure_min_Pa"] = p0 + float(rng.choice([0.0, rng.uniform(0, 2e4)]))
        d["load"]["coulomb_friction_N"] = float(rng.uniform(0.3, 1.5) * m * 9.81)
        pmin = d["controller"]["pressure_min_Pa"]
        # the force the muscle keeps at pressure_min, lowering (h = -1), worst where A is largest
        least = max((pmin - p0) * _area(d, z) for z in _zgrid(d, 401))
        room = m * 9.81 - least
        errs, _ = violations_of(d)
        if any("controller.pressure_min_Pa" in e for e in errs):
            continue  # the window rule reports a window above the hold pressure instead
        fired = _fires(errs, "load.coulomb_friction_N", "gravity must lower the load")
        if abs(d["load"]["coulomb_friction_N"] / room - 1.0) > 1e-3:
            assert fired == (d["load"]["coulomb_friction_N"] >= room), errs
        hits += fired
    assert hits > 0


def _valve_speeds_independent(d: dict) -> tuple[float, float]:
    """Slowest lift and lowering at full valve over the range, from the independent plant."""
    ph = _rig(d)
    rt = d["gas"]["R_J_per_kgK"] * d["gas"]["T_K"]
    ups, downs = [], []
    for z in _zgrid(d, 161):
        _, dv = ph.volume(float(z))
        p_up, p_dn = _hold_pressure(d, z, 1.0), _hold_pressure(d, z, -1.0)
        ups.append(ph.valve_flow(p_up, d["valve"]["voltage_max_V"]) * rt / (p_up * dv))
        downs.append(-ph.valve_flow(p_dn, d["valve"]["voltage_min_V"]) * rt / (p_dn * dv))
    return min(ups), min(downs)


@pytest.mark.parametrize("seed", range(2))
def test_valve_speed_rule_agrees_with_the_independent_plant(seed):
    rng = np.random.default_rng(300 + seed)
    hits = 0
    for _ in range(N_DRAWS // 2):
        d = copy.deepcopy(reference_data())
        d["valve"]["area_gain_m2_per_V"] = 4.5e-6 * 10.0 ** float(rng.uniform(-3.5, 0.0))
        d["controller"]["range_return_speed_m_per_s"] = float(10.0 ** rng.uniform(-3, -1))
        d["sensors"]["pressure_noise_Pa"] = 0.0  # this rule alone
        up, down = _valve_speeds_independent(d)
        v = d["controller"]["range_return_speed_m_per_s"]
        errs, _ = violations_of(d)
        fired = _fires(errs, "valve.area_gain_m2_per_V", "must move the load at")
        if min(abs(up / v - 1.0), abs(down / v - 1.0)) > 0.05:  # the plants differ by < 5 %
            assert fired == (min(up, down) < v), (up, down, v, errs)
        hits += fired
    assert 0 < hits < N_DRAWS // 2


@pytest.mark.parametrize("seed", range(2))
def test_linear_range_rule_agrees_with_the_independent_plant(seed):
    """The valve's full pressure rate over Kp against one noise sigma, independent plant."""
    rng = np.random.default_rng(400 + seed)
    hits = 0
    for _ in range(N_DRAWS // 2):
        d = copy.deepcopy(reference_data())
        d["valve"]["area_gain_m2_per_V"] = 4.5e-6 * 10.0 ** float(rng.uniform(-2.5, 0.0))
        d["sensors"]["pressure_noise_Pa"] = float(10.0 ** rng.uniform(1.0, 3.5))
        d["controller"]["range_return_speed_m_per_s"] = 0.0  # this rule alone
        ph, g = _rig(d), d["gas"]
        kp = d["controller"]["force_loop_gain_per_s"]
        rate = []
        for z in _zgrid(d, 161):
            vol, _ = ph.volume(float(z))
            fill = ph.valve_flow(_hold_pressure(d, z, 1.0), d["valve"]["voltage_max_V"])
            vent = -ph.valve_flow(_hold_pressure(d, z, -1.0), d["valve"]["voltage_min_V"])
            k = g["polytropic_exponent"] * g["R_J_per_kgK"] * g["T_K"] / vol / kp
            rate.append(min(fill, vent) * k)
        lin, sigma = min(rate), d["sensors"]["pressure_noise_Pa"]
        errs, warns = violations_of(d)
        fired = _fires(errs, "valve.area_gain_m2_per_V", "must stay linear against the pressure")
        if abs(lin / sigma - 1.0) > 0.05:
            assert fired == (lin < sigma), (lin, sigma, errs)
        warned = any("should keep the pressure loop linear" in w for w in warns)
        if not fired and abs(lin / (6 * sigma) - 1.0) > 0.05:
            assert warned == (lin < 6 * sigma), (lin, sigma, warns)
        hits += fired
    assert hits > 0


@pytest.mark.parametrize("seed", range(2))
def test_mass_rule_fires_iff_the_weight_is_within_the_force_noise(seed):
    rng = np.random.default_rng(500 + seed)
    for _ in range(N_DRAWS):
        d = copy.deepcopy(reference_data())
        m = float(10.0 ** rng.uniform(-2.0, 2.0))
        d["load"]["mass_kg"] = m
        d["load"]["coulomb_friction_N"] = 0.0  # the friction rule aside
        d["sensors"]["pressure_noise_Pa"] = float(rng.uniform(0.0, 400.0))
        a_max = max(_area(d, z) for z in _zgrid(d, 401))
        noise = 6.0 * d["sensors"]["pressure_noise_Pa"] * a_max
        errs, _ = violations_of(d)
        fired = _fires(errs, "load.mass_kg", "consistent with the muscle's force range")
        if abs(m * 9.81 / max(noise, 1e-9) - 1.0) > 1e-3:
            assert fired == (m * 9.81 <= noise), (m, noise, errs)


def test_mass_in_tonnes_is_refused_by_name():
    d = copy.deepcopy(reference_data())
    d["load"]["mass_kg"] = 0.09
    errs, _ = violations_of(d)
    assert _fires(errs, "load.mass_kg", "consistent with the muscle's force range"), errs
    assert _fires(errs, "load.coulomb_friction_N", "gravity must lower the load"), errs


@pytest.mark.parametrize("seed", range(2))
def test_viscous_rule_agrees_with_the_independent_plant(seed):
    """The load's terminal fall speed against the speed the valve vents for."""
    rng = np.random.default_rng(600 + seed)
    hits = 0
    for _ in range(N_DRAWS // 2):
        d = copy.deepcopy(reference_data())
        d["load"]["viscous_friction_Ns_per_m"] = float(10.0 ** rng.uniform(1.0, 4.7))
        _, down = _valve_speeds_independent(d)
        ld, p0 = d["load"], d["gas"]["ambient_pressure_Pa"]
        pmin = d["controller"]["pressure_min_Pa"]
        room = min(
            ld["mass_kg"] * 9.81 - ld["coulomb_friction_N"] - (pmin - p0) * _area(d, z)
            for z in _zgrid(d)
        )
        terminal = room / ld["viscous_friction_Ns_per_m"]
        errs, _ = violations_of(d)
        fired = _fires(errs, "load.viscous_friction_Ns_per_m", "the friction at the speed")
        if abs(terminal / down - 1.0) > 0.05:
            assert fired == (terminal < down), (terminal, down, errs)
        hits += fired
    assert 0 < hits < N_DRAWS // 2


@pytest.mark.parametrize("seed", range(3))
def test_sampled_loop_matches_scipy_zoh(seed):
    """The discretisation of the rule equals scipy's ZOH of the same system, any design."""
    rng = np.random.default_rng(700 + seed)
    for _ in range(8):
        m, fv = rng.uniform(10, 200), rng.uniform(0, 500)
        kp, ts = rng.uniform(20, 900), rng.uniform(1e-4, 2e-3)
        poles = tuple(-rng.uniform(1.0, 900.0, 3))
        k = state_feedback(m, fv, kp, poles)
        ac = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0 / m, 0.0, -fv / m]])
        phi, gam, *_ = cont2discrete((ac, np.array([[1.0], [0.0], [0.0]]), np.eye(3), 0), ts)
        want = phi - gam @ (kp * (k + np.eye(3)[0]))[None, :]
        assert np.allclose(sampled_loop(m, fv, kp, poles, ts), want, rtol=1e-9, atol=1e-12)
        a, b = design_matrices(m, fv, kp)
        placed = np.sort_complex(np.linalg.eigvals(a - b @ k[None, :]))
        assert np.allclose(placed, np.sort(poles), rtol=1e-4)  # clustered poles: conditioning
        x = rng.normal(size=(3, 3)) * rng.uniform(0.1, 30.0)
        assert np.allclose(expm(x), _expm_eig(x), rtol=1e-9, atol=1e-9)


def _expm_eig(x: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eig(x)
    return np.real(v @ np.diag(np.exp(w)) @ np.linalg.inv(v))


@pytest.mark.parametrize("seed", range(2))
def test_sampled_rule_fires_iff_the_sampled_loop_is_unstable(seed):
    rng = np.random.default_rng(800 + seed)
    hits = 0
    for _ in range(N_DRAWS // 2):
        d = copy.deepcopy(reference_data())
        c = d["controller"]
        slow = float(10.0 ** rng.uniform(2.0, 3.1))
        c["tracking_poles_per_s"] = [-slow, -1.1 * slow, -1.2 * slow]
        c["observer_poles_per_s"] = [-2.0 * slow, -2.2 * slow]
        c["velocity_observer_pole_per_s"] = -min(4.0 * slow, 9.0 / c["sample_period_s"])
        ld = d["load"]
        rho = max(
            abs(
                np.linalg.eigvals(
                    sampled_loop(
                        ld["mass_kg"],
                        ld["viscous_friction_Ns_per_m"],
                        c["force_loop_gain_per_s"],
                        tuple(c["tracking_poles_per_s"]),
                        c["sample_period_s"],
                    )
                )
            )
        )
        errs, _ = violations_of(d)
        fired = _fires(errs, "controller.tracking_poles_per_s", "sampled tracking loop")
        if abs(rho - 1.0) > 1e-3:
            assert fired == (rho >= 1.0), (slow, rho, errs)
        hits += fired
    assert 0 < hits < N_DRAWS // 2


def test_slow_poles_warn_with_the_expected_error():
    d = copy.deepcopy(reference_data())
    d["controller"]["tracking_poles_per_s"] = [-0.01, -0.0101, -0.0102]
    errs, warns = violations_of(d)
    assert not errs
    hit = [w for w in warns if w.startswith("controller.tracking_poles_per_s: should give")]
    assert hit and "the loop does not follow the reference" in hit[0], warns
    d["controller"]["tracking_poles_per_s"] = [-3.0, -3.5, -4.0]
    _, warns = violations_of(d)
    m = [w for w in warns if "expected error" in w]
    assert m and re.search(r"expected error (\d\.\d+) mm", m[0]), warns


def test_expected_error_scales_as_derived():
    """err * |1 + K1| * |P_slowest| is the same rate for any pole set (the estimate's form)."""
    from pamgen.model.param_checks import _View
    from pamgen.model.param_rules.sampling import RESIDUAL_RATE_M_PER_S, expected_error

    rng = np.random.default_rng(900)
    ref = reference_data()
    for _ in range(10):
        d = copy.deepcopy(ref)
        s = float(10.0 ** rng.uniform(-1, 1.5))
        d["controller"]["tracking_poles_per_s"] = [-s, -1.3 * s, -1.7 * s]
        ld, c = d["load"], d["controller"]
        k1 = state_feedback(
            ld["mass_kg"],
            ld["viscous_friction_Ns_per_m"],
            c["force_loop_gain_per_s"],
            tuple(c["tracking_poles_per_s"]),
        )[0]
        view = _View(
            {
                k: {kk: tuple(v) if isinstance(v, list) else v for kk, v in body.items()}
                for k, body in d.items()
            }
        )
        err = expected_error(view)
        assert math.isclose(err * abs(1 + k1) * s, RESIDUAL_RATE_M_PER_S, rel_tol=1e-9)
