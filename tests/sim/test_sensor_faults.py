"""Issue 25 on the independent plant with noise: lying sensors noticed, the load stopped safely.

Every class is drawn over its range (pamgen.sim.fault_campaign, seeded), against the project's
independent plant (pamgen.sim.rig) with 200 Pa of pressure noise, once with no structural effect
and once with the realistic scenario's (ISO 6358 valve with leakage, a second-order spool, one
sample of delay, a lagged sensor with a 2 kPa offset, hysteresis, Stribeck friction).  The
benchmark (python -m benchmarks.bench_supervision) runs more cases of the same classes.
"""

from __future__ import annotations

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.sim import fault_campaign as fc

pytestmark = pytest.mark.xdist_group("sensor_faults")


@pytest.fixture(scope="module", params=["fig5", "realistic"])
def loop(request):
    lr, rig = fc.runner(request.param)
    return request.param, lr, rig


def test_stuck_frozen_or_scaled_pressure_is_detected_and_the_load_stopped(loop):
    """Stuck at any value in validity, frozen, stuck 10-30 kPa off the truth, or a gain of
    0.3-0.7 or 1.3-2, holding or moving at 20-150 mm/s: P_FAULT with the safe reaction within
    50 ms of the reading first differing from the truth by 10 kPa; the trolley at rest within
    v^2 / (2 a_max) + 5 mm of where it was at detection; within 5 mm of its rest point for the
    10 s after; the fault latched; no fault of the position (no fall)."""
    name, lr, rig = loop
    cases = fc.draw_pressure_cases(lr, 8, 251 if name == "fig5" else 252)
    for case in cases:
        m = fc.run_pressure_case(lr, rig, case)
        label = f"{name} {case.kind} {case.value:.4g} {case.move} at {case.k_fault}"
        if not m["differs"] and not m["detected"]:
            continue  # a frozen reading at rest that the truth never leaves: nothing to detect
        assert m["detected"], label
        assert m["latency_s"] <= 0.050, (label, m)
        assert m["rest_m"] <= m["budget_m"], (label, m)
        assert m["hold_s"] >= fc.HOLD_S - 1e-9 and m["hold_m"] <= 5.0e-3, (label, m)
        assert m["latched"] and not m["falls"], (label, m)


def test_encoder_frozen_while_moving_is_bridged_and_flagged(loop):
    """Frozen 5-50 ms while cruising at 20-150 mm/s (up and down): |z - z_d| <= 1 mm, the
    freeze flagged within 10 ms (in its first sample here), nothing latched."""
    name, lr, rig = loop
    rng = np.random.default_rng(253 if name == "fig5" else 254)
    for i in range(8):
        v, up = float(rng.uniform(0.02, 0.15)), bool(rng.uniform() < 0.5)
        dur, frac = float(rng.uniform(0.005, 0.05)), float(rng.uniform(0.0, 1.0))
        m = fc.run_freeze_case(lr, rig, v, up, dur, frac, 2000 + i)
        label = f"{name} frozen {dur * 1e3:.0f} ms at {v * 1e3:.0f} mm/s"
        assert m["max_error_m"] <= 1.0e-3, (label, m)
        assert m["flag_latency_s"] <= 0.010, (label, m)
        assert not m["flagged_outside"] and not m["latched"], (label, m)


def test_encoder_frozen_for_good_stops_the_load_on_dead_reckoning(loop):
    """Frozen for good while cruising at 20-150 mm/s: Z_FAULT after encoder_bridge_s (100 ms),
    latched; the load stopped on the dead-reckoned position within v^2 / (2 a_max) + 15 mm of
    where it was at detection (measured <= 12.6 mm past it on 60 draws each), then held within
    5 mm for 10 s (the muscle's creep at constant pressure: measured <= 4.3 mm on fig5's plant,
    0.2 mm on the realistic one) with the brake request; no position or pressure fault."""
    name, lr, rig = loop
    rng = np.random.default_rng(258 if name == "fig5" else 259)
    for i in range(6):
        v, up, frac = float(rng.uniform(0.02, 0.15)), bool(rng.uniform() < 0.5), rng.uniform()
        m = fc.run_encoder_fault_case(lr, rig, v, up, float(frac), 5000 + i)
        label = f"{name} frozen for good at {v * 1e3:.0f} mm/s"
        assert m["detected"] and abs(m["latency_s"] - 0.1) <= 0.0015, (label, m)
        assert m["overrun_m"] <= 15.0e-3, (label, m)
        assert m["hold_s"] >= fc.HOLD_S - 1e-9 and m["hold_m"] <= 5.0e-3, (label, m)
        assert m["latched"] and m["brake"] and not m["falls"], (label, m)


def test_encoder_spike_trains_reach_neither_the_position_nor_the_valve(loop):
    """One-sample spikes of 0.05-0.45 mm (either sign) every 50-200 ms while holding: static
    error <= 20 um, no sample at a valve limit, nothing latched."""
    name, lr, rig = loop
    rng = np.random.default_rng(255 if name == "fig5" else 256)
    for i in range(6):
        z = float(rng.uniform(fc.Z_LO, fc.Z_HI))
        amp = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.05e-3, 0.45e-3))
        period = float(rng.uniform(0.05, 0.2))
        m = fc.run_spike_case(lr, rig, z, amp, period, 3000 + i)
        label = f"{name} spikes {amp * 1e3:.2f} mm every {period * 1e3:.0f} ms at {z:.3f}"
        assert m["static_error_m"] <= 20e-6, (label, m)
        assert m["saturated"] == 0 and not m["latched"], (label, m)


def test_still_encoder_at_rest_is_never_flagged(loop):
    """Holding anywhere in the range for 4 s: the encoder repeats its reading most samples and
    is never flagged frozen."""
    name, lr, rig = loop
    rng = np.random.default_rng(257)
    for i in range(3):
        z = float(rng.uniform(fc.Z_LO, fc.Z_HI))
        m = fc.run_spike_case(lr, rig, z, 0.0, 1.0, 4000 + i)
        assert not m["latched"] and m["static_error_m"] <= 20e-6
        assert not m["bits"] & (fc.FROZEN | sg.SUPERVISION_MASK), m["bits"]
