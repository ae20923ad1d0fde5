"""Per-sample injections of the one C harness, against both plants (sim/csim/harness_loop.h).

Each case runs the realistic move (moving at 1 s, 200 Pa noise) once without and once with a
fault at sample K, on the independent plant (``LoopRunner``) and on the model-consistent truth
(``EventLoop``, following the same reference), and compares the two records: every row before
K and the truth at K are the same bit for bit (an injection only changes what the controller
sees or what the plant receives from K on); the reading at K is what the fault makes of the
plant's own reading; the controller's status shows that it saw it.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.model.truth.plant import equilibrium_state
from pamgen.sim import harness, simulate
from pamgen.sim.events import EventLoop
from pamgen.sim.harness import Injections, LayoutError
from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, record_state, rig_vector
from pamgen.sim.scenario import load_scenario
from tests.support.sil_support import reference_params

N = 1500
K = 1000  # 0.5 s into the move, at speed: the encoder reading changes every sample
TRUTH = ("z_m", "zdot_m_per_s", "p_Pa", "u_spool_V")
REF = ("z_ref_m", "zdot_ref_m_per_s", "zddot_ref_m_per_s2", "zdddot_ref_m_per_s3")
PLANTS = ["independent", "consistent"]


@cache
def _setup(kind: str):
    sc = load_scenario("realistic")
    runner = dataclasses.replace(LoopRunner.for_scenario(sc), n_steps=N)
    rig, noise = rig_vector(sc), pressure_noise(N, 200.0, 1)
    if kind == "independent":
        return lambda inj=None: runner.run(rig, noise, injections=inj)
    ref = np.column_stack([runner.run(rig, noise).col(c) for c in REF])
    P = reference_params()
    loop, x0 = EventLoop(P), equilibrium_state(P, sc.move["z0_m"])
    return lambda inj=None: loop.run(P, x0, ref, p_noise_Pa=noise, injections=inj)


@cache
def _base(kind: str):
    return _setup(kind)()


def _with(kind: str, **faults):
    """The run with the faults, after checking the rows before K and the truth at K."""
    base, got = _base(kind), _setup(kind)(Injections(**faults))
    np.testing.assert_array_equal(got.data[:K], base.data[:K])
    for c in TRUTH:
        assert got.col(c)[K] == base.col(c)[K], c
    return base, got


def _seen(res, bit: str) -> bool:
    return bool(int(res.col("status")[K]) & sg.status_bit(bit))


def _at(n: int, value: float, fill: float = 0.0) -> np.ndarray:
    """``fill`` everywhere, ``value`` at samples K .. K+n-1."""
    a = np.full(N, fill)
    a[K : K + n] = value
    return a


@pytest.mark.parametrize("kind", PLANTS)
def test_neutral_injections_change_nothing(kind):
    neutral = Injections(
        z_offset_m=np.zeros(N),
        z_freeze=np.zeros(N),
        p_gain=np.ones(N),
        p_freeze=np.zeros(N),
        p_override_Pa=np.full(N, np.nan),
        poison_state=np.zeros(N),
        u_inject_V=np.zeros(N),
    )
    np.testing.assert_array_equal(_setup(kind)(neutral).data, _base(kind).data)


def test_readings_are_the_plants_own_without_injections():
    """The harness hands on the sensors as the plants define them: pam_rig_measure (bound on
    its own) for the independent plant, rounding to 1 um plus the noise for the truth."""
    noise = pressure_noise(N, 200.0, 1)
    res = _base("independent")
    cp = CPlant(rig_vector(load_scenario("realistic")))
    for k in (0, 1, K - 1, K, N - 1):
        assert cp.measure(record_state(res, k), noise[k]) == (
            res.col("z_meas_m")[k],
            res.col("p_meas_Pa")[k],
        )
    ev = _base("consistent")
    z = ev.col("z_m")
    np.testing.assert_array_equal(ev.col("z_meas_m"), 1e-6 * np.floor(z / 1e-6 + 0.5))
    np.testing.assert_array_equal(ev.col("p_meas_Pa"), ev.col("p_Pa") + noise)


@pytest.mark.parametrize("kind", PLANTS)
def test_frozen_encoder_reads_the_previous_value(kind):
    base, got = _with(kind, z_freeze=_at(3, 1.0))
    zm = got.col("z_meas_m")
    assert base.col("z_meas_m")[K] != base.col("z_meas_m")[K - 1]  # it would have moved
    np.testing.assert_array_equal(zm[K : K + 3], np.full(3, base.col("z_meas_m")[K - 1]))
    assert zm[K + 3] != zm[K - 1]  # live again
    assert abs(zm[K + 3] - got.col("z_m")[K + 3]) <= 1e-6  # the plant's reading


@pytest.mark.parametrize("kind", PLANTS)
def test_encoder_spike_lasts_one_sample(kind):
    base, got = _with(kind, z_offset_m=_at(1, 5e-3))
    assert got.col("z_meas_m")[K] == base.col("z_meas_m")[K] + 5e-3
    assert _seen(got, "Z_IMPLAUSIBLE") and not _seen(base, "Z_IMPLAUSIBLE")
    assert abs(got.col("z_meas_m")[K + 1] - got.col("z_m")[K + 1]) <= 1e-6


@pytest.mark.parametrize("kind", PLANTS)
def test_pressure_override_replaces_the_reading_the_controller_sees(kind):
    value = float(_base(kind).col("p_meas_Pa")[K] + 3e5)
    base, got = _with(kind, p_override_Pa=_at(1, value, np.nan))
    assert got.col("p_meas_Pa")[K] == value
    assert _seen(got, "P_IMPLAUSIBLE") and not _seen(base, "P_IMPLAUSIBLE")
    assert got.col("p_meas_Pa")[K + 1] != value


@pytest.mark.parametrize("kind", PLANTS)
def test_pressure_gain_scales_the_reading(kind):
    base, got = _with(kind, p_gain=_at(1, 1.5, 1.0))
    assert got.col("p_meas_Pa")[K] == base.col("p_meas_Pa")[K] * 1.5
    assert _seen(got, "P_IMPLAUSIBLE")


@pytest.mark.parametrize("kind", PLANTS)
def test_frozen_pressure_reads_the_previous_value(kind):
    base, got = _with(kind, p_freeze=_at(4, 1.0))
    prev = base.col("p_meas_Pa")[K - 1]
    assert base.col("p_meas_Pa")[K] != prev  # the noise alone changes it
    np.testing.assert_array_equal(got.col("p_meas_Pa")[K : K + 4], np.full(4, prev))


@pytest.mark.parametrize("kind", PLANTS)
def test_an_override_wins_over_gain_and_freeze(kind):
    faults = {"p_gain": _at(2, 2.0, 1.0), "p_freeze": _at(2, 1.0)}
    _, got = _with(kind, p_override_Pa=_at(1, 4e5, np.nan), **faults)
    assert got.col("p_meas_Pa")[K] == 4e5
    assert got.col("p_meas_Pa")[K + 1] == 4e5  # frozen at the override's reading


@pytest.mark.parametrize("kind", PLANTS)
def test_injected_command_reaches_the_plant(kind):
    base, got = _with(kind, u_inject_V=_at(1, 0.3))
    applied = got.col("valve_applied_V")
    assert applied[K] == base.col("valve_applied_V")[K] + 0.3
    assert got.col("p_Pa")[K + 1] != base.col("p_Pa")[K + 1]  # the plant received it
    assert applied[K + 1] != applied[K]


@pytest.mark.parametrize("kind", PLANTS)
def test_poisoned_state_is_reset(kind):
    base, got = _with(kind, poison_state=_at(1, 1.0))
    assert _seen(got, "STATE_RESET") and not _seen(base, "STATE_RESET")


def test_the_library_layout_is_checked(monkeypatch):
    dll = simulate.library(simulate.sim_inputs(load_scenario("fig5")).generated)
    assert harness.bind(dll, "pam_sim_run", ("a",)) == {
        "signals": 21,
        "plant": 24,
        "state": 24 + len(sg.CONTROLLER_STATE),  # the controller state after the plant's columns
    }
    monkeypatch.setattr(harness, "harness_layout", lambda: "t_s,z_m")
    with pytest.raises(LayoutError, match="harness.h spells the record"):
        harness.bind(dll, "pam_sim_run", ())


def test_a_record_width_of_no_layout_is_refused():
    si = simulate.sim_inputs(load_scenario("fig5"))
    bad = harness.Config.from_buffer_copy(si.config)
    bad.n_columns = 22
    with pytest.raises(LayoutError, match="22 columns"):
        dataclasses.replace(si, config=bad).run()
