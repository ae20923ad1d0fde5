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

TOL_M = 50e-6
SETTLE_S = 2.0
N = 4500  # 4.5 s per run
T_EVENT = 1.0


@pytest.fixture(scope="module")
def loop():
    return EventLoop(reference_params())


def _check(r, t_end, label, settle=SETTLE_S):
    ts = r.settle_time(t_end, TOL_M)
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
    rng, P, zs = _draws(904, 8)
    for i, z in enumerate(zs):
        dur = int(rng.integers(10, 101))
        value = float(rng.uniform(1.2e5, 1.0e6))
        pov = np.full(N, np.nan)
        k = int(T_EVENT * 1e3)
        pov[k : k + dur] = value
        r = _hold(loop, P, z, i, p_override_Pa=pov)
        _check(r, (k + dur) * 1e-3, f"pressure stuck at {value:.0f} Pa for {dur} ms")


def test_hand_over_off_equilibrium_or_moving(loop):
    rng, P, zs = _draws(905, 10)
    g = P.gas
    for i, z in enumerate(zs):
        x0 = equilibrium_state(P, z)
        dp = float(rng.uniform(-2e5, 2e5))
        x0[0] = float(np.clip(x0[0] + dp, g.ambient_pressure_Pa, g.supply_pressure_Pa))
        x0[2] = float(rng.uniform(-0.1, 0.1))
        r = loop.run(P, x0, hold(z, N), p_noise_Pa=pressure_noise(N, 200.0, i))
        _check(
            r,
            0.0,
            f"hand-over at {x0[0] - equilibrium_pressure(P, z):+.0f} Pa, {x0[2]:+.3f} m/s",
            settle=2.5,
        )


def test_corrupted_state_and_sensor_dropouts_recover_within_0_1_s(loop):
    """A NaN state, or an infinite pressure reading for 1-50 ms: tracking resumes by itself
    (no fault, no reset) within 0.1 s of sane inputs, without pam_ctrl_init."""
    rng, P, zs = _draws(906, 6)
    for i, z in enumerate(zs):
        k = int(T_EVENT * 1e3)
        poison = np.zeros(N)
        pov = np.full(N, np.nan)  # NaN: no override
        dur = 1
        if i % 2:
            poison[k] = 1.0
        else:
            dur = int(rng.integers(1, 51))
            pov[k : k + dur] = np.inf
        r = _hold(loop, P, z, i, poison_state=poison, p_override_Pa=pov)
        t_end = T_EVENT + dur * 1e-3
        late = r.t > t_end + 0.1
        assert not np.any(r.status[late] & (sg.FAULT_MASK | sg.status_bit("STATE_RESET")))
        assert np.any(r.status & (sg.FAULT_MASK | sg.status_bit("STATE_RESET")))
        _check(r, t_end, f"{'state' if i % 2 else 'sensor'} event at z = {z:.3f}")


@pytest.mark.parametrize(
    "plant", ["valve gain x0.5", "spool lag 15 ms", "50 kg on the 90 kg controller"]
)
def test_saturating_plants(loop, plant):
    rng, P, zs = _draws(907, 5)
    tau = 3e-3
    truth = P
    if plant == "valve gain x0.5":
        truth = P.replace(valve__area_gain_m2_per_V=0.5 * P.valve.area_gain_m2_per_V)
    elif plant == "spool lag 15 ms":
        tau = 15e-3
    else:
        truth = P.replace(load__mass_kg=50.0)
    for i, z in enumerate(zs):
        # the hand-over onto the wrong plant, then a glitch and a reference step
        zo = np.zeros(N)
        zo[1500] = float(rng.uniform(2e-3, 0.1))
        ref = hold(z, N)
        ref[2500:, 0] += float(np.clip(rng.uniform(-0.03, 0.03), 0.03 - z, 0.29 - z))
        r0 = loop.run(
            truth,
            equilibrium_state(truth, z),
            hold(z, 1500),
            spool_tau_s=tau,
            p_noise_Pa=pressure_noise(1500, 200.0, i),
        )
        assert np.abs(r0.error).max() <= 5e-3, f"{plant}: excursion {np.abs(r0.error).max():.4f} m"
        r = loop.run(
            truth,
            equilibrium_state(truth, z),
            ref,
            z_offset_m=zo,
            spool_tau_s=tau,
            p_noise_Pa=pressure_noise(N, 200.0, i),
        )
        _check(r, 2.5, f"{plant} at z = {z:.3f}")


@pytest.mark.parametrize("Ts", [0.4e-3, 1.25e-3])
def test_hand_over_flags_no_sample_of_a_genuine_motion(Ts):
    """A hand-over far off equilibrium moves the trolley fast, but within the rig's physics:
    the plausibility bound includes the estimator's own worst-case prediction error, so no
    genuine sample is rejected, at any sample rate (at 0.4 ms the bound without it was 30 um
    and the falling trolley's samples were rejected, which left a limit cycle)."""
    P = reference_params().replace(controller__sample_period_s=Ts)
    lp = EventLoop(P)
    n = int(3.5 / Ts)
    rng = np.random.default_rng(912)
    g = P.gas
    for i, z in enumerate(rng.uniform(0.08, 0.25, 4)):
        x0 = equilibrium_state(P, float(z))
        sign = 1.0 if i % 2 else -1.0
        x0[0] = float(np.clip(x0[0] + sign * rng.uniform(1e5, 2e5), g.ambient_pressure_Pa, 7e5))
        r = lp.run(P, x0, hold(float(z), n), p_noise_Pa=pressure_noise(n, 200.0, i))
        label = f"Ts {Ts * 1e3:g} ms, hand-over {x0[0] - equilibrium_pressure(P, z):+.0f} Pa"
        assert not np.any(r.status & sg.status_bit("Z_IMPLAUSIBLE")), label
        _check(r, 0.0, label, settle=2.5)
