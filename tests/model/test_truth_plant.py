"""Truth plant: equilibrium, RK4 order, spool lag, saturation, sensors, mass step."""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from pamgen.model.muscle import piston_area
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.plant import plant_rhs
from pamgen.model.symbols import casadi_param_vector, numeric_view
from pamgen.model.truth.plant import (
    MISMATCH_FIG5,
    TruthConfig,
    TruthPlant,
    TruthPlantError,
    build_truth_measure,
    build_truth_rhs,
    build_truth_step,
    equilibrium_pressure,
    equilibrium_state,
    pressure_noise,
    scaled_params,
)

PARAMS_FILE = Path(__file__).resolve().parents[2] / "params" / "reference_rig.toml"
ALLOWED_OPS = {
    getattr(ca, f"OP_{n}")
    for n in (
        "INPUT OUTPUT CONST ADD SUB MUL DIV NEG SQ TWICE INV ASSIGN SQRT EXP EXPM1 LOG POW "
        "CONSTPOW "
        "SIN COS TANH SINH FABS SIGN COPYSIGN FMIN FMAX FLOOR LT LE EQ NE AND OR NOT IF_ELSE_ZERO"
    ).split()
}
TS = 1e-3


@pytest.fixture(scope="module")
def rig() -> RigParams:
    return load_params(PARAMS_FILE)


def quiet(**kw: object) -> TruthConfig:
    """Config without pressure noise."""
    return TruthConfig(pressure_noise_Pa=0.0, **kw)  # type: ignore[arg-type]


def test_equilibrium_pressure_balances_the_weight(rig: RigParams) -> None:
    for z0 in (0.05, 0.15, 0.30):
        p = equilibrium_pressure(rig, z0)
        area = piston_area(z0, numeric_view(rig))
        force = (p - rig.gas.ambient_pressure_Pa) * area
        assert force == pytest.approx(rig.load.mass_kg * rig.load.gravity_m_per_s2, rel=1e-12)
    x = equilibrium_state(rig, 0.15, mass=100.0)
    assert x[1:].tolist() == [0.15, 0.0, rig.valve.zero_shift_V]
    assert x[0] > equilibrium_pressure(rig, 0.15)
    with pytest.raises(TruthPlantError, match="supply"):
        equilibrium_pressure(rig, 0.15, mass=1e4)
    with pytest.raises(TruthPlantError, match="piston area"):
        equilibrium_pressure(rig, 5.0)


def test_equilibrium_stays_at_rest_with_u_in_dead_zone(rig: RigParams) -> None:
    plant = TruthPlant(rig, quiet())
    x0 = equilibrium_state(rig, 0.15)
    first = plant.reset(x0)
    u = rig.valve.zero_shift_V + 0.8 * rig.valve.deadzone_halfwidth_V
    for _ in range(500):
        s = plant.step(u, TS)
    assert s.t == pytest.approx(0.5)
    assert abs(s.state[1] - 0.15) < 1e-12 and abs(s.state[2]) < 1e-10
    assert s.state[0] == pytest.approx(x0[0], rel=1e-12)
    assert s.state[3] == pytest.approx(u, abs=1e-12)  # spool settled inside the zone
    assert s.z_meas_m == first.z_meas_m == pytest.approx(0.15, abs=1e-15)
    assert s.p_meas_Pa == s.state[0]  # noise off


def test_truth_rhs_is_eq15_plus_spool_lag(rig: RigParams) -> None:
    vec, view = casadi_param_vector()
    x3, u = ca.SX.sym("x", 3), ca.SX.sym("u")
    ref = ca.Function("ref", [x3, u, vec], [plant_rhs(x3, u, view)])
    prm = np.array(flatten(rig))
    rhs = build_truth_rhs()
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = np.array(
            [
                rng.uniform(1.2e5, 7e5),
                rng.uniform(0.02, 0.3),
                rng.uniform(-0.2, 0.2),
                rng.uniform(-4.9, 4.9),
            ]
        )
        u_cmd = rng.uniform(-8, 8)
        got = np.asarray(rhs(x, u_cmd, prm, rig.load.mass_kg, 3e-3)).ravel()
        want = np.asarray(ref(x[:3], x[3], prm)).ravel()
        np.testing.assert_allclose(got[:3], want, rtol=1e-12, atol=1e-12)
        u_sat = min(max(u_cmd, rig.valve.voltage_min_V), rig.valve.voltage_max_V)
        assert got[3] == pytest.approx((u_sat - x[3]) / 3e-3, rel=1e-12)


def _rk4_run(rig: RigParams, x0: np.ndarray, u: float, T: float, h: float) -> np.ndarray:
    f, prm, x = build_truth_step(1), np.array(flatten(rig)), np.array(x0, float)
    for _ in range(int(round(T / h))):
        x = np.asarray(f(x, u, prm, rig.load.mass_kg, 3e-3, h)).ravel()
    return x


def test_rk4_fourth_order(rig: RigParams) -> None:
    # smooth regime: spool outside the dead zone throughout (the dead-zone edge is a kink in
    # the right-hand side, where any one-step method drops order)
    x0 = equilibrium_state(rig, 0.15)
    x0[3] = 1.0
    ref = _rk4_run(rig, x0, 1.5, 0.03, 1e-4 / 8)
    err = [np.abs(_rk4_run(rig, x0, 1.5, 0.03, h) - ref) for h in (4e-4, 2e-4)]
    for i in (0, 2, 3):  # p, zdot, u_spool
        assert 12.0 < err[0][i] / err[1][i] < 21.0, (i, err[0][i] / err[1][i])


def test_truth_step_is_substeps_of_one_rk4_step(rig: RigParams) -> None:
    prm = np.array(flatten(rig))
    x0 = equilibrium_state(rig, 0.2)
    x0[3] = -1.0
    step = np.asarray(build_truth_step(10)(x0, -2.0, prm, 90.0, 3e-3, TS)).ravel()
    np.testing.assert_allclose(step, _rk4_run(rig, x0, -2.0, TS, TS / 10), rtol=1e-13)


def test_spool_lag_time_constant(rig: RigParams) -> None:
    plant = TruthPlant(rig, quiet())
    x0 = equilibrium_state(rig, 0.15)
    plant.reset(x0)
    u0, u1, tau = x0[3], x0[3] + 2.0, 3e-3
    for k in range(1, 16):
        s = plant.step(u1, TS)
        want = u1 + (u0 - u1) * math.exp(-k * TS / tau)
        # RK4 error on the linear lag: (h/tau)^5/120 per substep of the 2 V step
        assert s.state[3] == pytest.approx(want, abs=5e-8)
    # 63.2 % of the step after one time constant
    plant.reset(x0)
    for _ in range(3):
        s = plant.step(u1, TS)
    assert (s.state[3] - u0) / (u1 - u0) == pytest.approx(1 - math.exp(-1), abs=5e-8)


def test_command_saturates_to_voltage_limits(rig: RigParams) -> None:
    for u_cmd, limit in ((50.0, rig.valve.voltage_max_V), (-50.0, rig.valve.voltage_min_V)):
        plant = TruthPlant(rig, quiet())
        plant.reset(equilibrium_state(rig, 0.15))
        states = np.array([plant.step(u_cmd, TS).state for _ in range(40)])
        assert np.all(np.abs(states[:, 3]) <= abs(limit) + 1e-12)
        assert states[-1, 3] == pytest.approx(limit, abs=1e-4)


@pytest.mark.parametrize("mode", ["round", "floor"])
def test_encoder_quantisation_grid(mode: str) -> None:
    q = 1e-6
    f = build_truth_measure(mode)
    z = np.random.default_rng(7).uniform(0.0, 0.31, 2000)
    x = np.vstack([np.full_like(z, 3e5), z, np.zeros_like(z), np.zeros_like(z)])
    zq = np.asarray(f(x, 0.0, q))[0]
    counts = zq / q
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    err = z - zq
    if mode == "round":
        assert np.all(np.abs(err) <= 0.5 * q * (1 + 1e-6))
    else:
        assert np.all((err >= -1e-12 * q) & (err < q))
    # on-grid values are reproduced
    on_grid = np.array([0.15, 0.05, 0.3, 0.123456])
    xg = np.vstack([np.full(4, 3e5), on_grid, np.zeros(4), np.zeros(4)])
    np.testing.assert_allclose(
        np.asarray(build_truth_measure("round")(xg, 0.0, q))[0], on_grid, rtol=0, atol=1e-15
    )


def test_pressure_noise_seeded_with_sigma(rig: RigParams) -> None:
    runs = []
    for seed, n in ((11, 4000), (11, 100), (12, 100)):
        plant = TruthPlant(rig, TruthConfig(seed=seed))
        first = plant.reset(equilibrium_state(rig, 0.15))
        samples = [first] + [plant.step(rig.valve.zero_shift_V, TS) for _ in range(n - 1)]
        runs.append(np.array([s.p_meas_Pa - s.state[0] for s in samples]))
    np.testing.assert_array_equal(runs[0][:100], runs[1])
    assert not np.allclose(runs[1], runs[2])
    n = runs[0].size
    np.testing.assert_allclose(runs[0], pressure_noise(n, 200.0, 11), rtol=0, atol=1e-9)
    assert np.std(runs[0]) == pytest.approx(200.0, rel=0.05)
    assert abs(np.mean(runs[0])) < 4 * 200.0 / math.sqrt(n)


def test_mass_step_acceleration(rig: RigParams) -> None:
    m0, m1, g = rig.load.mass_kg, 100.0, rig.load.gravity_m_per_s2
    plant = TruthPlant(rig, quiet(mass_step=(2.0, m1)))
    u = rig.valve.zero_shift_V
    plant.reset(equilibrium_state(rig, 0.15), t0=1.95)
    for _ in range(50):
        s = plant.step(u, TS)
    assert s.t == pytest.approx(2.0) and s.mass_kg == m0  # the period that ended at 2 s
    assert abs(s.state[2]) < 1e-12
    # right at the step instant the trolley accelerates at -dm g / m_new
    a = plant.derivative(u)[2]
    assert a == pytest.approx(-(m1 - m0) * g / m1, rel=1e-9)
    s = plant.step(u, TS)
    assert s.mass_kg == m1
    # friction (f_c tanh(zdot/eps)) and the pressure change slow it slightly
    assert s.state[2] == pytest.approx(a * TS, rel=0.15) and s.state[2] < 0.0
    # closed-form check through the rhs: mass is a run-time input
    rhs = build_truth_rhs()
    x_eq = equilibrium_state(rig, 0.15)
    acc = float(rhs(x_eq, u, np.array(flatten(rig)), m1, 3e-3)[2])
    assert acc == pytest.approx(-(m1 - m0) * g / m1, rel=1e-9)


def test_config_and_input_validation(rig: RigParams) -> None:
    bad = [
        dict(spool_tau_s=0.0),
        dict(encoder_resolution_m=-1e-6),
        dict(pressure_noise_Pa=math.nan),
        dict(quantisation="ceil"),
        dict(substeps=0),
        dict(integrator="euler"),
        dict(rtol=0.0),
        dict(mass_step=(2.0, -1.0)),
    ]
    for kw in bad:
        with pytest.raises(TruthPlantError, match=next(iter(kw))):
            TruthConfig(**kw)  # type: ignore[arg-type]
    plant = TruthPlant(rig)
    with pytest.raises(TruthPlantError, match="x0"):
        plant.reset([1.0, 2.0])
    plant.reset([3e5, 0.15, 0.0])
    assert plant.state[3] == rig.valve.zero_shift_V
    with pytest.raises(TruthPlantError, match="Ts"):
        plant.step(0.0, 0.0)
    with pytest.raises(TruthPlantError, match="u_cmd"):
        plant.step(math.nan, TS)


def test_scaled_params_mismatch_set(rig: RigParams) -> None:
    c = scaled_params(rig, **MISMATCH_FIG5)
    assert c.load.mass_kg == pytest.approx(1.05 * rig.load.mass_kg)
    np.testing.assert_allclose(c.muscle.area_coeffs, np.array(rig.muscle.area_coeffs) * 1.05)
    assert c.load.coulomb_friction_N == pytest.approx(1.5 * rig.load.coulomb_friction_N)
    assert c.load.viscous_friction_Ns_per_m == pytest.approx(
        1.33 * rig.load.viscous_friction_Ns_per_m
    )
    assert c.valve.deadzone_halfwidth_V == pytest.approx(0.83 * rig.valve.deadzone_halfwidth_V)
    assert c.muscle.volume_coeffs == rig.muscle.volume_coeffs and c.gas == rig.gas


def test_truth_functions_are_printable_sx() -> None:
    for fn in (
        build_truth_rhs(),
        build_truth_step(1),
        build_truth_step(2),
        build_truth_measure("round"),
        build_truth_measure("floor"),
    ):
        assert fn.is_a("SXFunction")
        ops = {fn.instruction_id(k) for k in range(fn.n_instructions())}
        assert ops <= ALLOWED_OPS, fn.name()
