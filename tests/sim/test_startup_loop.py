"""The generated start-up in closed loop on the independent plant (issue 30's acceptance, sampled).

Each class of start (deflated, braked, mid-stroke) is drawn over its range on plants whose
factors are drawn +-10 % (seeded), with 200 Pa pressure noise; the whole 200 plants per class
run in benchmarks/bench_startup.py.  Per run: the hand-over within 10 s, never faster than
range_return_speed_m_per_s, never above z_max, the first 2 s after the hand-over within 0.5 mm
of the hold position.  Then the refusals: a load the pressure limit cannot balance, a pressure
outside the hold band, invalid readings, a brake that does not hold, a time-out.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.startup_loop import (
    START_KINDS,
    StartupRunner,
    drawn_rig,
    start_state,
    startup_metrics,
)
from tests.support.sil_support import reference_params

pytestmark = pytest.mark.xdist_group("startup_loop")

#: plants per class here (200 in the benchmark)
N_PLANTS = 25
NOISE_PA = 200.0
SAMPLES = 13_000  # the 10 s time-out, the 2 s hold, and margin


@pytest.fixture(scope="module")
def runner():
    return StartupRunner.for_params(reference_params())


def _noise(rng):
    return rng.normal(0.0, NOISE_PA, SAMPLES)


@pytest.mark.parametrize("kind", START_KINDS)
def test_every_drawn_start_hands_over_slowly_and_holds(runner, kind):
    P = reference_params()
    c = P.controller
    rng = np.random.default_rng(3000 + START_KINDS.index(kind))
    for i in range(N_PLANTS):
        rig = drawn_rig(P, rng)
        x0, braked = start_state(kind, rig, P, rng)
        run = runner.run(rig, x0, _noise(rng), braked)
        m = startup_metrics(run)
        label = f"{kind} #{i}: z0 {x0[1]:.4f} m, p0 {x0[0]:.0f} Pa, {m}"
        assert run.plant_status == 0, label
        assert m["t_handover_s"] <= 10.0, label
        assert m["v_max_m_per_s"] <= c.range_return_speed_m_per_s, label
        assert m["z_max_m"] <= max(c.z_max_m, x0[1]), label
        assert m["hold_dev_m"] <= 0.5e-3, label
        k = run.handover_k
        assert c.z_min_m <= run.z_hold_m <= c.z_max_m, label
        # the controller runs from the hand-over on without a fault
        assert not np.any(run.col("status")[k:].astype(int) & sg.FAULT_MASK), label


def _heavy_rig(P, p_hold):
    """The nominal plant with the load that rests at 0.302 m at ``p_hold``: the force over the
    ambient pressure holds the weight, so the gauge hold pressure scales with the mass."""
    rig = drawn_rig(P, np.random.default_rng(0), spread=0.0)
    p_nom = RigPhysics(rig).rest_state(0.302)[0]
    p0 = P.gas.ambient_pressure_Pa
    return rig.replace(mass=rig.mass * (p_hold - p0) / (p_nom - p0))


def test_braked_where_pressure_max_cannot_balance_the_load_is_refused(runner):
    """A heavy plant braked near the top: its hold pressure there exceeds pressure_max, so no
    release can be bumpless within the limits; the sequence stops with the brake engaged."""
    P = reference_params()
    c = P.controller
    rig = _heavy_rig(P, 0.5 * (c.pressure_max_Pa + P.gas.supply_pressure_Pa))
    x0 = RigPhysics(rig).rest_state(0.302)
    assert x0[0] > c.pressure_max_Pa
    x0[0] = x0[6] = P.gas.ambient_pressure_Pa
    run = runner.run(rig, x0, _noise(np.random.default_rng(1)), True)
    status = run.startup_status
    assert status & ss.status_bit("FAULT_HOLD") and status & ss.status_bit("BRAKE_ENGAGED")
    assert run.handover_k is None
    assert np.max(np.abs(run.col("zdot_m_per_s"))) <= c.range_return_speed_m_per_s


def test_a_load_hanging_above_pressure_max_is_lowered_on_its_own_air(runner):
    """A heavy plant hanging near the top at a pressure above pressure_max (the supply holds
    it): the sequence never asks for more than the muscle has, lowers it slowly to where
    pressure_max holds it, and hands over there."""
    P = reference_params()
    c = P.controller
    rig = _heavy_rig(P, 0.5 * (c.pressure_max_Pa + P.gas.supply_pressure_Pa))
    x0 = RigPhysics(rig).rest_state(0.302)
    assert c.pressure_max_Pa < x0[0] < rig.ps
    run = runner.run(rig, x0, _noise(np.random.default_rng(8)), False)
    m = startup_metrics(run)
    assert m["t_handover_s"] <= 10.0 and m["hold_dev_m"] <= 0.5e-3, m
    assert m["v_max_m_per_s"] <= c.range_return_speed_m_per_s, m
    assert m["z_max_m"] <= x0[1] + 1e-6 and run.z_hold_m < x0[1], m
    assert np.max(run.col("p_Pa")) <= x0[0] + 6 * P.sensors.pressure_noise_Pa


def test_a_pressure_outside_the_hold_band_at_rest_is_refused_without_acting(runner):
    """A sensor reading 2.5 bar high on a trolley hanging at rest: pam_ctrl_init would refuse
    it, so the sequence never commands anything but the safe voltage."""
    P = reference_params()
    rig = drawn_rig(P, np.random.default_rng(0), spread=0.0).replace(sens_offset=2.5e5)
    x0 = RigPhysics(rig).rest_state(0.15)
    run = runner.run(rig, x0, _noise(np.random.default_rng(2)), False)
    status = run.startup_status
    assert status & ss.status_bit("FAULT_PRESSURE_BAND")
    assert np.all(run.col("valve_V") == P.valve.safe_voltage_V)
    assert run.handover_k is None


@pytest.mark.parametrize("reading", [np.nan, 0.0, 2.0e6])
def test_invalid_readings_are_waited_out_at_the_safe_voltage_until_the_time_out(runner, reading):
    P = reference_params()
    rig = drawn_rig(P, np.random.default_rng(0), spread=0.0)
    x0, _ = start_state("braked", rig, P, np.random.default_rng(3))
    noise = np.full(SAMPLES, reading - x0[0] if np.isfinite(reading) else reading)
    run = runner.run(rig, x0, noise, True)
    st = run.startup_status
    assert st & ss.status_bit("WAIT_SENSORS") and st & ss.status_bit("BRAKE_ENGAGED")
    assert np.all(run.col("valve_V") == P.valve.safe_voltage_V)
    assert np.all(run.col("z_m") == x0[1])  # the brake held the trolley throughout
    assert st & ss.status_bit("FAULT_TIMEOUT")
    assert run.col("t_s")[-1] == pytest.approx(P.controller.sample_period_s * (10_000 - 1))


def test_a_brake_that_does_not_hold_is_a_fault(runner):
    """The settings say a brake is fitted, the rig has none and its light load (80 % of the
    model's) rests on the end stop: the pressure that balances the model's load lifts it, which
    an engaged brake would not allow.  The sequence stops before the trolley is fast."""
    P = reference_params()
    rig = drawn_rig(P, np.random.default_rng(0), spread=0.0).replace(mass=0.8 * P.load.mass_kg)
    x0, _ = start_state("deflated", rig, P, np.random.default_rng(4))
    run = runner.run(rig, x0, _noise(np.random.default_rng(5)), False, config={"brake_fitted": 1})
    status = run.startup_status
    assert status & ss.status_bit("FAULT_BRAKE")
    assert run.handover_k is None
    assert np.max(np.abs(run.col("zdot_m_per_s"))) <= P.controller.range_return_speed_m_per_s
    assert np.max(run.col("z_m")) <= 30e-6  # 20 counts and a sample


def test_a_move_that_cannot_finish_in_time_times_out(runner):
    P = reference_params()
    rig = drawn_rig(P, np.random.default_rng(0), spread=0.0)
    x0, _ = start_state("deflated", rig, P, np.random.default_rng(6))
    run = runner.run(
        rig, x0, _noise(np.random.default_rng(7)), False, config={"lift_speed_m_per_s": 1e-3}
    )
    status = run.startup_status
    assert status & ss.status_bit("FAULT_TIMEOUT")
    assert run.col("t_s")[-1] == pytest.approx(9.999)
    # moving at a tenth of the lift speed's default, after a lift-off at the force ramp's pace
    assert np.max(np.abs(run.col("zdot_m_per_s"))) <= 0.25 * P.controller.range_return_speed_m_per_s


def test_after_the_hand_over_the_brake_follows_the_controller_s_brake_request(runner):
    """One brake output: a braked start hands over with the brake released; a pressure reading
    that then sticks 2 bar high is a sensor fault (SAFE_STOP), the controller asks for the
    brake once the load is stopped (BRAKE_REQUEST), and the independent plant's ideal brake
    holds it from the next sample on: its own velocity exactly 0, its position unchanged."""
    from pamgen.sim.harness import Injections

    P = reference_params()
    rng = np.random.default_rng(3030)
    rig = drawn_rig(P, rng, spread=0.0)
    x0, braked = start_state("braked", rig, P, rng)
    assert braked
    noise = np.zeros(SAMPLES)
    first = runner.run(rig, x0, noise, braked, after_s=4.0)
    k0 = first.handover_k
    assert k0 is not None
    stuck = np.full(SAMPLES, np.nan)
    k_fault = k0 + 500
    stuck[k_fault:] = first.col("p_meas_Pa")[k0] + 2e5
    run = runner.run(
        rig, x0, noise, braked, after_s=4.0, injections=Injections(p_override_Pa=stuck)
    )
    assert run.handover_k == k0
    status = run.col("status").astype(int)
    zdot, z = run.col("zdot_m_per_s"), run.col("z_m")
    req = status & sg.status_bit("BRAKE_REQUEST") != 0
    assert not req[k0:k_fault].any()  # released at the hand-over, no request while tracking
    assert np.all(status[k_fault + 50 :] & sg.status_bit("SAFE_STOP"))
    k_req = int(np.nonzero(req)[0][0])
    assert k_fault < k_req and req[k_req:].all()
    assert np.any(zdot[k0:k_req] != 0.0)  # the load floated on the muscle before
    np.testing.assert_array_equal(zdot[k_req + 1 :], 0.0)
    np.testing.assert_array_equal(z[k_req + 1 :], z[k_req + 1])
