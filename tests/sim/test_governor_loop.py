"""The reference governor in the closed loop against the independent plant (issue 26).

Evidence the controller was not derived from: :mod:`pamgen.sim.rig` (the independent plant of
the ``realistic`` and ``fig5_mismatch`` scenarios: hysteresis, a delay, a lagged sensor with an
offset, ISO 6358 flow, leakage, Stribeck friction; a controller whose model is wrong), driven by
references fed sample by sample as a motion generator of a user's would (not planned, not
checked).  Each class is drawn over its range with a seeded generator:

* sines of 0.5-5 Hz at +-10-+-100 mm, starting with a jump in velocity (some partly outside
  the range): the trolley never leaves [z_min - 5 mm, z_max + 5 mm], keeps the mean of the
  reference clamped into the range within 5 mm, and REF_LIMITED
  is set whenever it trails the reference by more than the law's own errors;
* steps up to the full stroke: no divergence, REF_LIMITED while the step is joined, and the
  hold afterwards reached;
* an infeasible sine switched to a hold that ``pam_traj_check`` accepts: the error is within
  0.5 mm from 1 s after the switch on;
* the scenarios' planned moves: REF_LIMITED never set.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.move_check import FITS, check_move
from pamgen.model.trajectory import KinematicLimits, plan_move
from pamgen.sim.references import sine_reference
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, rig_vector
from pamgen.sim.scenario import load_scenario

TS = 1e-3
BIT = sg.status_bit("REF_LIMITED")
PLANTS = ("realistic", "fig5_mismatch")


@cache
def _loop(name):
    sc = load_scenario(name)
    return sc, LoopRunner.for_scenario(sc), rig_vector(sc)


def _run(name, ref, z0, seed=1):
    sc, runner, rig = _loop(name)
    res = runner.run(
        rig, pressure_noise(runner.n_steps, 200.0, seed), x0=RigPhysics(rig).rest_state(z0), ref=ref
    )
    assert res.plant_status == 0 and len(res.data) == runner.n_steps
    return sc, res


def sine(n, center, amp, freq, t0=0.5, phase=0.0):
    """sine_reference at the loop's sample period, (n, 4)."""
    return sine_reference(n, center, amp, freq, t0, phase, ts=TS)


def _in_range(sc, z):
    c = sc.controller_params().controller
    return z.min() >= c.z_min_m - 5e-3 and z.max() <= c.z_max_m + 5e-3


def _sine_cases():
    rng = np.random.default_rng(2026)
    out = []
    for k in range(10):
        amp = rng.uniform(0.01, 0.1)
        freq = rng.uniform(0.5, 5.0)
        center = rng.uniform(0.02 + amp + 0.01, 0.305 - amp - 0.01)
        out.append((PLANTS[k % 2], center, amp, freq, rng.uniform(0, 2 * np.pi)))
    # the case and the corners of the class
    out += [
        ("realistic", 0.15, 0.05, 2.0, 0.0),
        ("realistic", 0.15, 0.1, 5.0, 0.0),
        ("fig5_mismatch", 0.15, 0.01, 5.0, 0.0),
        ("realistic", 0.19, 0.1, 0.5, 0.0),
        # partly outside the range: the phase shifts the sine's mean by -amp sin(phase)
        ("realistic", 0.135, 0.08, 3.5, 1.13),
        ("fig5_mismatch", 0.177, 0.099, 1.12, 4.92),
    ]
    return out


@pytest.mark.parametrize(("plant", "center", "amp", "freq", "phase"), _sine_cases())
def test_a_sine_never_diverges_and_keeps_its_mean(plant, center, amp, freq, phase):
    n = 6000
    ref = sine(n, center, amp, freq, phase=phase)
    sc, res = _run(plant, ref, ref[0, 0])
    z, status = res.col("z_m"), res.col("status").astype(int)
    assert _in_range(sc, z), (z.min(), z.max())
    assert not np.any(status & sg.FAULT_MASK)
    assert not np.any(status & sg.SUPERVISION_MASK)  # no false alarm under the governor
    # the mean over whole periods of the last 3 s, of the reference the governor can follow:
    # clamped into [z_min, z_max] (a sine whose phase shifts it partly out of the range is
    # followed where it is inside)
    per = int(round(1.0 / freq / TS))
    k0 = n - (3000 // per) * per
    c = sc.controller_params().controller
    z_ref = np.clip(ref[k0:, 0], c.z_min_m, c.z_max_m)
    assert abs(np.mean(z[k0:]) - np.mean(z_ref)) <= 5e-3, np.mean(z[k0:]) - np.mean(z_ref)
    # while the trolley trails the reference by more than the law's own errors, the
    # governor is acting (a law following the reference itself would be within ~1 mm)
    far = np.abs(z - ref[:, 0]) > 5e-3
    assert np.all(status[far] & BIT), np.nonzero(far & ~(status & BIT).astype(bool))[0][:5]


def test_two_hertz_fifty_millimetres_holds_the_mean_and_is_limited():
    """The issue's case: a +-50 mm sine around 150 mm at 2 Hz ran away to 296 mm before."""
    n = 6000
    sc, res = _run("realistic", sine(n, 0.15, 0.05, 2.0), 0.15)
    z, status = res.col("z_m"), res.col("status").astype(int)
    assert abs(np.mean(z[3000:]) - 0.15) <= 5e-3
    assert np.mean(status[3000:] & BIT != 0) > 0.95
    assert np.mean(status & sg.status_bit("VALVE_SATURATED") != 0) < 0.05
    assert not np.any(status & sg.status_bit("RANGE_RETURN"))
    assert not np.any(status & sg.SUPERVISION_MASK)


def _step_cases():
    rng = np.random.default_rng(7)
    cases = [(0.02, 0.305), (0.305, 0.02), (0.022, 0.303), (0.303, 0.022), (0.15, 0.16)]
    cases += [tuple(rng.uniform(0.02, 0.305, 2)) for _ in range(5)]
    cases += [(0.134, 0.1348), (0.25, 0.2494)]  # jumps of less than a millimetre
    # both plants for every case: the full-stroke steps saturate the valve (on the realistic
    # plant, an ISO 6358 valve the model takes for Saint-Venant's), the pressure supervision
    # must not take that for a sensor fault
    return [(plant, a, b) for plant in PLANTS for a, b in cases]


@pytest.mark.parametrize(("plant", "z0", "z1"), _step_cases())
def test_a_step_is_joined_without_divergence(plant, z0, z1, gains_of):
    n = 6000
    ref = np.zeros((n, 4))
    ref[:, 0] = np.where(np.arange(n) * TS < 0.5, z0, z1)
    sc, res = _run(plant, ref, z0)
    z, status = res.col("z_m"), res.col("status").astype(int)
    assert _in_range(sc, z)
    assert not np.any(status & sg.FAULT_MASK)
    assert not np.any(status & sg.SUPERVISION_MASK)  # no false alarm under the governor
    c = sc.controller_params().controller
    # the jump itself is governed: a sample passes only as a motion the rig can make in one
    # sample, which is less than T times the rig's plausible velocity (a jump of about a
    # millimetre or less may pass, and the law follows it: checked below)
    v_plausible = gains_of(sc.controller_params())["plaus"][1]
    if abs(z1 - z0) > c.sample_period_s * v_plausible:
        assert status[501] & BIT
    if c.z_min_m + 2e-3 <= z1 <= c.z_max_m - 2e-3 and c.z_min_m + 2e-3 <= z0 <= c.z_max_m - 2e-3:
        # (a hold at the range's very end is left to the law's range return when the trolley
        # drifts over it, which on a plant the model cannot hold there it does: not tested)
        e = np.abs(z - z1)
        assert np.all(e[3500:] <= 0.5e-3), e[3500:].max()  # joined within 3 s
        assert not np.any(status[3500:] & BIT)  # and then followed as it is


def _past_the_end_cases():
    """Sines swinging 1-30 mm beyond z_min or z_max (some wholly outside), both plants."""
    rng = np.random.default_rng(555)
    out = [("realistic", 0.1094, 0.0571, 0.53, 1.319)]  # to -3 mm: it fell to the stop before
    for k in range(7):
        freq, amp, over = rng.uniform(0.5, 5.0), rng.uniform(0.01, 0.1), rng.uniform(0.001, 0.03)
        low = k % 2 == 0
        center = 0.02 - over + amp if low else 0.305 + over - amp
        out.append((PLANTS[k % 2], center, amp, freq, np.pi / 2 if low else -np.pi / 2))
    return out


@pytest.mark.parametrize(("plant", "center", "amp", "freq", "phase"), _past_the_end_cases())
def test_a_sine_swinging_past_an_end_stops_at_it(plant, center, amp, freq, phase):
    """Toward an end the governed reference moves no faster than it can stop there."""
    ref = sine(6000, center, amp, freq, phase=phase)
    sc, res = _run(plant, ref, float(np.clip(ref[0, 0], 0.02, 0.305)))
    z, status = res.col("z_m"), res.col("status").astype(int)
    assert _in_range(sc, z), (z.min(), z.max())
    assert not np.any(status & sg.FAULT_MASK)
    assert not np.any(status & sg.SUPERVISION_MASK)


def _recovery_cases():
    rng = np.random.default_rng(31)
    out = []
    for k in range(8):
        amp = rng.uniform(0.03, 0.1)
        freq = rng.uniform(1.75, 5.0)
        center = rng.uniform(0.02 + amp + 0.01, 0.305 - amp - 0.01)
        t_switch = rng.uniform(2.0, 3.5)
        hold = ("value", "center", "random")[k % 3]
        out.append((PLANTS[k % 2], center, amp, freq, t_switch, hold, rng.uniform(0.04, 0.28)))
    return out


@pytest.mark.parametrize(
    ("plant", "center", "amp", "freq", "t_switch", "hold", "z_random"), _recovery_cases()
)
def test_recovery_from_an_infeasible_sine_to_a_hold(
    plant, center, amp, freq, t_switch, hold, z_random
):
    n = 6000
    ref = sine(n, center, amp, freq)
    k = int(round(t_switch / TS))
    z_hold = {"value": ref[k, 0], "center": center, "random": z_random}[hold]
    sc = load_scenario(plant)
    # a hold that pam_traj_check accepts (the controller's model)
    lim = KinematicLimits(0.15, 0.5, 5.0)
    assert check_move(sc.controller_params(), plan_move(z_hold, z_hold, lim)).verdict == FITS
    ref[k:] = [z_hold, 0.0, 0.0, 0.0]
    sc, res = _run(plant, ref, ref[0, 0])
    z, status = res.col("z_m"), res.col("status").astype(int)
    assert np.mean(status[k - 500 : k] & BIT != 0) > 0.5  # the sine was governed
    assert not np.any(status & sg.SUPERVISION_MASK)  # no false alarm under the governor
    e = np.abs(z[k + 1000 :] - z_hold)
    assert np.all(e <= 0.5e-3), e.max()


@pytest.mark.parametrize("name", ["fig5", "fig6", "realistic", "fig5_retarget"])
def test_planned_moves_are_never_limited(name):
    """No cost to feasible moves: the governor passes them (bit for bit: test_governor.py)."""
    from pamgen.sim.simulate import run_c

    sc = load_scenario(name)
    if sc.truth.get("model") == "independent":
        _, runner, rig = _loop(name)
        res = runner.run(rig, pressure_noise(runner.n_steps, 200.0, 1))
    else:
        res = run_c(sc)
    status = res.col("status").astype(int)
    assert not np.any(status & BIT)
    assert not np.any(status & sg.SUPERVISION_MASK)
