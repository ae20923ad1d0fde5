"""The closed loop survives what a real rig does to it (issue 9): classes of events, drawn.

Generated C controller against the model-consistent truth plant (pamgen.sim.events), 1 kHz, 200 Pa
pressure noise, 1 um encoder.  Every case must settle to |e| <= 50 um within 2 s after its
event ends (a hand-over: within 2.5 s of it) and end without saturation (none in the last
0.5 s); the classes and their ranges are drawn with fixed seeds, not listed points.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.truth.plant import equilibrium_pressure, equilibrium_state, pressure_noise
from pamgen.sim.events import COLUMNS, EventLoop, hold
from tests.support.sil_support import reference_params

#: the hold after an event, bridged or latched: a latched pressure fault's controlled stop holds
#: on the encoder with the modelled pressure, whose prediction follows the valve's spool
TOL_M = 50e-6
SETTLE_S = 2.0
N = 4500  # 4.5 s per run
T_EVENT = 1.0


@pytest.fixture(scope="module")
def loop():
    return EventLoop(reference_params())


def _check(r, t_end, label, settle=SETTLE_S, tol_m=TOL_M):
    ts = r.settle_time(t_end, tol_m)
    assert ts <= settle, (
        f"{label}: settles after {ts:.3f} s (|e| max {np.abs(r.error).max():.3g} m)"
    )
    tail = r.t >= r.t[-1] - 0.5
    sat = (r.status & sg.status_bit("VALVE_SATURATED")) != 0
    assert not np.any(sat & tail), f"{label}: still saturating at the end"
    kept = [
        c
        for c in r.data.T[
            [
                i
                for i, n in enumerate(COLUMNS)
                if not n.endswith("meas_m") and not n.endswith("meas_Pa")
            ]
        ]
    ]
    assert np.all(np.isfinite(kept)), label


def _hold(loop, P, z, seed, **faults):
    """Hold z from rest with 200 Pa of noise (seed) and the faults."""
    noise = pressure_noise(N, 200.0, seed)
    return loop.run(P, equilibrium_state(P, z), hold(z, N), p_noise_Pa=noise, **faults)


def _draws(seed, n):
    rng = np.random.default_rng(seed)
    P = reference_params()
    return rng, P, [float(z) for z in rng.uniform(0.06, 0.27, n)]


def test_encoder_glitches_of_1_to_150_mm(loop):
    rng, P, zs = _draws(901, 10)
    for i, z in enumerate(zs):
        d = float(rng.choice([-1, 1]) * np.exp(rng.uniform(np.log(1e-3), np.log(0.15))))
        zo = np.zeros(N)
        k = int(T_EVENT * 1e3) + int(rng.integers(0, 50))
        zo[k : k + int(rng.integers(1, 4))] = d  # one to three samples
        r = _hold(loop, P, z, i, z_offset_m=zo)
        _check(r, k * 1e-3 + 3e-3, f"glitch {d * 1e3:.1f} mm at z = {z:.3f}")


def test_encoder_glitches_lasting_4_to_100_ms(loop):
    """A lasting glitch is let through once the physics bound has widened to it; when it ends,
    the position is re-acquired within 0.1 s (the bound spans the range after
    sqrt((z_max - z_min) / a_max) = 34 ms) and the loop settles."""
    rng, P, zs = _draws(911, 12)
    implausible = sg.status_bit("Z_IMPLAUSIBLE")
    for i, z in enumerate(zs):
        d = float(rng.choice([-1, 1]) * np.exp(rng.uniform(np.log(1e-3), np.log(0.15))))
        dur = int(np.exp(rng.uniform(np.log(4), np.log(100))))
        zo = np.zeros(N)
        k = int(T_EVENT * 1e3)
        zo[k : k + dur] = d
        r = _hold(loop, P, z, i, z_offset_m=zo)
        label = f"glitch {d * 1e3:.1f} mm for {dur} ms at z = {z:.3f}"
        t_end = (k + dur) * 1e-3
        assert not np.any(r.status[r.t > t_end + 0.1] & implausible), label
        _check(r, t_end, label)


def test_reference_velocity_spikes_of_half_to_ten_m_per_s(loop):
    rng, P, zs = _draws(902, 8)
    for i, z in enumerate(zs):
        v = float(rng.choice([-1, 1]) * rng.uniform(0.5, 10.0))
        ref = hold(z, N)
        ref[int(T_EVENT * 1e3), 1] = v
        r = loop.run(P, equilibrium_state(P, z), ref, p_noise_Pa=pressure_noise(N, 200.0, i))
        _check(r, T_EVENT, f"reference velocity spike {v:.2f} m/s")


def test_reference_steps_of_half_to_fifty_mm(loop):
    rng, P, zs = _draws(903, 8)
    for i, z in enumerate(zs):
        d = float(rng.choice([-1, 1]) * rng.uniform(0.5e-3, 50e-3))
        d = float(np.clip(z + d, 0.03, 0.29) - z)
        ref = hold(z, N)
        ref[int(T_EVENT * 1e3) :, 0] += d
        r = loop.run(P, equilibrium_state(P, z), ref, p_noise_Pa=pressure_noise(N, 200.0, i))
        _check(r, T_EVENT, f"reference step {d * 1e3:.1f} mm from {z:.3f}")


def test_pressure_reading_stuck_10_to_100_ms(loop):
    """Stuck at 1.2-10 bar while holding: up to supervision.pressure_bridge_s the prediction
    bridges it, longer it latches (P_FAULT) and the controlled stop holds the position on the
    encoder with the modelled pressure: bridged or latched, the hold stays within 50 um, and a
    latched fault stays latched."""
    rng, P, zs = _draws(904, 8)
    for i, z in enumerate(zs):
        dur = int(rng.integers(10, 101))
        value = float(rng.uniform(1.2e5, 1.0e6))
        pov = np.full(N, np.nan)
        k = int(T_EVENT * 1e3)
        pov[k : k + dur] = value
        r = _hold(loop, P, z, i, p_override_Pa=pov)
        latched = bool(np.any(r.status & sg.status_bit("SAFE_STOP")))
        if latched:  # and so it stays: latched until pam_ctrl_ack
            assert np.all(r.status[k + dur + 50 :] & sg.status_bit("P_FAULT")), (value, dur)
        _check(r, (k + dur) * 1e-3, f"pressure stuck at {value:.0f} Pa for {dur} ms", tol_m=TOL_M)


def _band_Pa(P, z):
    """The pressure offset at which the start's hold band ends at z: band m g / A(z), Pa."""
    return P.supervision.hold_band * (equilibrium_pressure(P, z) - P.gas.ambient_pressure_Pa)


def test_hand_over_off_equilibrium_or_moving(loop):
    """Within the start's hold band (up to 90 % of it) and moving at up to 0.1 m/s: started,
    and settled within 2.5 s.  A hand-over while moving starts the estimate at the reference's
    rest: samples its prediction cannot explain may be flagged while it converges
    (Z_IMPLAUSIBLE, Z_FROZEN), nothing latches."""
    rng, P, zs = _draws(905, 10)
    g = P.gas
    for i, z in enumerate(zs):
        x0 = equilibrium_state(P, z)
        dp = float(rng.uniform(-0.9, 0.9)) * _band_Pa(P, z)
        x0[0] = float(np.clip(x0[0] + dp, g.ambient_pressure_Pa, g.supply_pressure_Pa))
        x0[2] = float(rng.uniform(-0.1, 0.1))
        r = loop.run(P, x0, hold(z, N), p_noise_Pa=pressure_noise(N, 200.0, i))
        latched = sg.SUPERVISION_MASK & ~sg.status_bit("Z_FROZEN")
        assert not np.any(r.status & latched), (z, dp)
        assert not np.any(r.status[500:] & sg.SUPERVISION_MASK), (z, dp)
        _check(
            r,
            0.0,
            f"hand-over at {x0[0] - equilibrium_pressure(P, z):+.0f} Pa, {x0[2]:+.3f} m/s",
            settle=2.5,
        )


def test_hand_over_outside_the_hold_band_is_refused(loop):
    """At rest and unbraked with a pressure beyond the band (1.1-3 times it, either side, up to
    the supply): the start is refused, the step commands the safe voltage and requests the
    brake in every sample, and the load (the muscle closed) does not fall."""
    rng, P, zs = _draws(913, 8)
    g = P.gas
    want = sg.status_bit("SAFE_STOP") | sg.status_bit("BRAKE_REQUEST")
    for i, z in enumerate(zs):
        x0 = equilibrium_state(P, z)
        dp = float(rng.choice([-1, 1]) * rng.uniform(1.1, 3.0)) * _band_Pa(P, z)
        x0[0] = float(np.clip(x0[0] + dp, g.ambient_pressure_Pa + 1e3, g.supply_pressure_Pa))
        n = 1000
        r = loop.run(P, x0, hold(z, n), p_noise_Pa=pressure_noise(n, 200.0, i))
        assert np.all(r.status & want == want), (z, dp)
        assert np.all(r.col("valve_V") == P.valve.safe_voltage_V)


def test_corrupted_state_and_sensor_dropouts_recover_within_0_1_s(loop):
    """A NaN state, or an infinite pressure reading for 1 ms up to supervision.pressure_bridge_s:
    tracking resumes by itself (no fault, no reset) within 0.1 s of sane inputs, without
    pam_ctrl_init; each bad reading is a P_FAULT in its own sample, bridged by the prediction.
    Longer, the fault latches and the controlled stop holds the position."""
    rng, P, zs = _draws(906, 8)
    bridge = int(round(P.supervision.pressure_bridge_s / P.controller.sample_period_s))
    p_fault, latched = sg.status_bit("P_FAULT"), sg.status_bit("SAFE_STOP")
    for i, z in enumerate(zs):
        k = int(T_EVENT * 1e3)
        poison = np.zeros(N)
        pov = np.full(N, np.nan)  # NaN: no override
        dur = 1
        if i % 2:
            poison[k] = 1.0
        else:
            dur = int(rng.integers(1, 2 * bridge + 1))
            pov[k : k + dur] = np.inf
        r = _hold(loop, P, z, i, poison_state=poison, p_override_Pa=pov)
        t_end = T_EVENT + dur * 1e-3
        late = r.t > t_end + 0.1
        if i % 2:
            assert np.any(r.status & sg.status_bit("STATE_RESET"))
        else:
            assert np.all(r.status[k : k + dur] & p_fault)
        if dur < bridge:
            assert not np.any(r.status[late] & (sg.FAULT_MASK | sg.SUPERVISION_MASK))
            assert not np.any(r.status[late] & sg.status_bit("STATE_RESET"))
        else:
            assert np.all(r.status[late] & (p_fault | latched) == p_fault | latched), dur
        _check(
            r,
            t_end,
            f"{'state' if i % 2 else 'sensor'} event of {dur} ms at z = {z:.3f}",
            tol_m=TOL_M,
        )


#: the saturating plants are gross model errors: a controller for them is commissioned with the
#: supervision's allowances widened to them (the valve's flow half the model's, a 15 ms spool,
#: 44 % less load than the model); with the defaults the supervision stops them (below)
COARSE = {
    "supervision__flow_uncertainty": 0.6,
    "supervision__pressure_lag_s": 0.025,
    "supervision__hold_band": 0.5,
}


def _saturating_truth(P, plant):
    tau = 3e-3
    truth = P
    if plant == "valve gain x0.5":
        truth = P.replace(valve__area_gain_m2_per_V=0.5 * P.valve.area_gain_m2_per_V)
    elif plant == "spool lag 15 ms":
        tau = 15e-3
    else:
        truth = P.replace(load__mass_kg=50.0)
    return truth, tau


@pytest.fixture(scope="module")
def coarse_loop():
    return EventLoop(reference_params().replace(**COARSE))


@pytest.mark.parametrize(
    "plant", ["valve gain x0.5", "spool lag 15 ms", "50 kg on the 90 kg controller"]
)
def test_saturating_plants(coarse_loop, plant):
    rng, P, zs = _draws(907, 5)
    truth, tau = _saturating_truth(P, plant)
    for i, z in enumerate(zs):
        # the hand-over onto the wrong plant, then a glitch and a reference step
        zo = np.zeros(N)
        zo[1500] = float(rng.uniform(2e-3, 0.1))
        ref = hold(z, N)
        ref[2500:, 0] += float(np.clip(rng.uniform(-0.03, 0.03), 0.03 - z, 0.29 - z))
        r0 = coarse_loop.run(
            truth,
            equilibrium_state(truth, z),
            hold(z, 1500),
            spool_tau_s=tau,
            p_noise_Pa=pressure_noise(1500, 200.0, i),
        )
        assert np.abs(r0.error).max() <= 5e-3, f"{plant}: excursion {np.abs(r0.error).max():.4f} m"
        r = coarse_loop.run(
            truth,
            equilibrium_state(truth, z),
            ref,
            z_offset_m=zo,
            spool_tau_s=tau,
            p_noise_Pa=pressure_noise(N, 200.0, i),
        )
        assert not np.any(r.status & sg.SUPERVISION_MASK), plant
        _check(r, 2.5, f"{plant} at z = {z:.3f}")


@pytest.mark.parametrize(
    "plant", ["valve gain x0.5", "spool lag 15 ms", "50 kg on the 90 kg controller"]
)
def test_default_supervision_keeps_a_gross_model_error_safe(loop, plant):
    """With the default allowances the same plants are beyond what the supervision assumes:
    the wrong load is refused at the start (the safe voltage holds it); the half valve and the
    slow spool track where their error stays within the allowances and else make the pressure
    miss its prediction (P_FAULT, the controlled stop, a hold). Never a fault of the position
    or a fall: the position stays within 35 mm of the reference (a 30 mm step at most)."""
    rng, P, zs = _draws(907, 5)
    truth, tau = _saturating_truth(P, plant)
    stopped = 0
    for i, z in enumerate(zs):
        ref = hold(z, N)
        ref[2500:, 0] += float(np.clip(rng.uniform(-0.03, 0.03), 0.03 - z, 0.29 - z))
        r = loop.run(
            truth,
            equilibrium_state(truth, z),
            ref,
            spool_tau_s=tau,
            p_noise_Pa=pressure_noise(N, 200.0, i),
        )
        assert not np.any(r.status & sg.FAULT_MASK)
        assert np.abs(r.error).max() <= 35e-3
        if np.any(r.status & sg.status_bit("SAFE_STOP")):
            stopped += 1
            k = int(np.argmax(r.status & sg.status_bit("SAFE_STOP") != 0))
            assert np.all(r.status[k:] & sg.status_bit("SAFE_STOP")), plant  # latched
        else:
            _check(r, 2.5, f"{plant} at z = {z:.3f} with the default supervision")
    if plant.startswith("50 kg"):
        assert stopped == len(zs)


@pytest.mark.parametrize("Ts", [0.4e-3, 1.25e-3])
def test_hand_over_flags_no_sample_of_a_genuine_motion(Ts):
    """A hand-over at the edge of the start's hold band moves the trolley fast (up to 2.5 m/s^2),
    but within what the encoder gate allows (the estimator's own prediction error for the
    unmodelled jerk, model.supervision): no genuine sample is rejected, at any sample rate (at
    0.4 ms a bound without the prediction error was 30 um and the falling trolley's samples
    were rejected, which left a limit cycle)."""
    P = reference_params().replace(controller__sample_period_s=Ts)
    lp = EventLoop(P)
    n = int(3.5 / Ts)
    rng = np.random.default_rng(912)
    g = P.gas
    for i, z in enumerate(rng.uniform(0.08, 0.25, 4)):
        x0 = equilibrium_state(P, float(z))
        sign = 1.0 if i % 2 else -1.0
        dp = sign * rng.uniform(0.5, 0.95) * _band_Pa(P, float(z))
        x0[0] = float(np.clip(x0[0] + dp, g.ambient_pressure_Pa, 7e5))
        r = lp.run(P, x0, hold(float(z), n), p_noise_Pa=pressure_noise(n, 200.0, i))
        label = f"Ts {Ts * 1e3:g} ms, hand-over {x0[0] - equilibrium_pressure(P, z):+.0f} Pa"
        assert not np.any(r.status & sg.status_bit("Z_IMPLAUSIBLE")), label
        _check(r, 0.0, label, settle=2.5)
