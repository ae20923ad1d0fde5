"""The margins at the model level (NumPy/SciPy), the noise loop and the tracking bandwidth.

* the margins of :mod:`pamgen.model.loop_margins` equal python-control's ``stability_margins``
  on seeded random pole sets of the reference rig (moving and at rest);
* the Schur frequency response equals a direct solve of (zI - A) x = B;
* the noise loop's state matrix is the closed loop's, with and without the delay;
* the tracking bandwidth is the hand-computed -3 dB frequency;
* the worst case and the broken bounds of hand-made points.
"""

from __future__ import annotations

import math

import control as ct  # the analyze extra is part of the dev extra: the independent reference
import numpy as np
import pytest

from pamgen.model.loop_bounds import BOUNDS, within_bounds, worst_case
from pamgen.model.loop_linear import Linearizer, LoopSettings
from pamgen.model.loop_margins import frequency_response, loop_margins, omega_grid
from pamgen.model.loop_noise import tracking_bandwidth
from tests.support.sil_support import reference_params

#: seeded random pole sets: (seed, operating point)
DRAWS = [(s, pt) for s in (1, 2, 3) for pt in ((0.1, 0.05), (0.25, -0.15), (0.2, 0.0))]


def _random_design(seed: int):
    rng = np.random.default_rng(seed)
    a = rng.uniform(8.0, 30.0)
    b = rng.uniform(2.5, 5.0) * a
    c = rng.uniform(200.0, 900.0)
    return reference_params().replace(
        controller__tracking_poles_per_s=(-a, -1.3 * a, -1.7 * a),
        controller__observer_poles_per_s=(-b, -1.2 * b),
        controller__velocity_observer_pole_per_s=-c,
    )


@pytest.fixture(scope="module")
def base():
    return Linearizer(reference_params())


@pytest.mark.parametrize(("seed", "point"), DRAWS, ids=lambda x: str(x))
def test_margins_equal_python_control_on_random_designs(base, seed, point):
    loop = base.retuned(_random_design(seed)).linearize(*point)
    ours = loop_margins(loop)
    A, B, C, D = loop.open_loop()
    sys = ct.ss(A, B, C, D, loop.sample_period_s)
    gm, pm, _, _, wgc, _ = ct.stability_margins(sys, returnall=True, method="frd")
    gm, pm, wgc = np.atleast_1d(gm), np.atleast_1d(pm), np.atleast_1d(wgc)
    assert ours.closed_loop_stable == bool(np.all(np.abs(ct.feedback(sys, 1).poles()) < 1.0))
    assert ours.gain_margin_dB == pytest.approx(20 * np.log10(gm[gm > 1].min()), abs=0.05)
    assert ours.phase_margin_deg == pytest.approx(np.min(pm), abs=0.1)
    assert ours.gain_crossover_rad_per_s == pytest.approx(wgc[np.argmin(pm)], rel=5e-3)


@pytest.mark.parametrize("seed", [1, 2])
def test_schur_response_equals_a_direct_solve(base, seed):
    loop = base.retuned(_random_design(seed)).linearize(0.15, 0.05)
    A, B, C, D = loop.open_loop()
    w = omega_grid(loop.sample_period_s)[::37]
    z = np.exp(1j * w * loop.sample_period_s)
    direct = np.array([(C @ np.linalg.solve(zk * np.eye(len(A)) - A, B))[0, 0] for zk in z])
    got = frequency_response((A, B, C, D), loop.sample_period_s, w)
    # the loop has an integrator (z = 1) and the velocity estimator's triple pole (a defective
    # eigenvalue): the Schur form's back-substitution loses digits, most below 1 rad/s.  The
    # grid only brackets the crossings (the refinement solves directly), for which 1e-5 is
    # far more than enough
    hi = w > 10.0
    np.testing.assert_allclose(got[hi], direct[hi], rtol=1e-5)
    np.testing.assert_allclose(got, direct, rtol=1e-4)


@pytest.mark.parametrize("delay", [0, 1])
def test_noise_loop_is_the_closed_loop(delay):
    lin = Linearizer(reference_params(), LoopSettings(delay_samples=delay))
    loop = lin.linearize(0.15, 0.05)
    A, Bw, Cu, Du = loop.measurement_noise_loop()
    np.testing.assert_allclose(A, loop.closed_loop_matrix(), atol=1e-12)
    assert Bw.shape == (A.shape[0], 2) and Cu.shape == (1, A.shape[0]) and Du.shape == (1, 2)


def test_tracking_bandwidth_is_the_hand_calculation():
    assert tracking_bandwidth([-7.0]) == pytest.approx(7.0, rel=1e-10)
    # a triple pole p: (1 + (w/p)^2)^3 = 2
    assert tracking_bandwidth([-20.0] * 3) == pytest.approx(20.0 * math.sqrt(2 ** (1 / 3) - 1))
    # two poles far apart: the slow one sets it
    assert tracking_bandwidth([-1.0, -1000.0]) == pytest.approx(1.0, rel=1e-5)


def test_worst_case_and_broken_bounds_of_hand_made_points():
    pts = [
        {
            "z_m": 0.1,
            "zdot_m_per_s": 0.05,
            "gain_margin_dB": 12.0,
            "phase_crossover_rad_per_s": 400.0,
            "phase_margin_deg": 29.0,
            "gain_crossover_rad_per_s": 130.0,
            "delay_margin_s": 0.004,
            "gain_reduction_margin_dB": None,
            "reduction_crossover_rad_per_s": None,
            "closed_loop_stable": True,
        },
        {
            "z_m": 0.2,
            "zdot_m_per_s": 0.0,
            "gain_margin_dB": 5.0,
            "phase_crossover_rad_per_s": 420.0,
            "phase_margin_deg": 40.0,
            "gain_crossover_rad_per_s": 150.0,
            "delay_margin_s": 0.005,
            "gain_reduction_margin_dB": -10.0,
            "reduction_crossover_rad_per_s": 10.0,
            "closed_loop_stable": False,
        },
        {"z_m": 0.3, "zdot_m_per_s": 0.15, "skipped": "outside the rig's envelope"},
    ]
    w = worst_case(pts)
    assert w["phase_margin_deg"]["value"] == 29.0 and w["phase_margin_deg"]["z_m"] == 0.1
    assert w["gain_margin_dB"]["value"] == 5.0 and w["gain_margin_dB"]["zdot_m_per_s"] == 0.0
    assert w["gain_reduction_margin_dB"]["value"] == -10.0
    broken = within_bounds(w)
    assert broken == [
        f"gain_margin_dB 5.00 < {BOUNDS['gain_margin_dB']:g} at z = 200 mm, v = +0 mm/s",
        f"phase_margin_deg 29.00 < {BOUNDS['phase_margin_deg']:g} at z = 100 mm, v = +50 mm/s",
        "closed loop unstable at 1 point(s)",
    ]
    assert within_bounds(worst_case(pts[:1]), {"phase_margin_deg": 28.0}) == []
