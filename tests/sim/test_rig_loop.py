"""Independent truth plant in the closed loop: C integrator vs scipy, vs the consistent truth,
delay, scenario schema of [truth]."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.rig.effects import ALL_EFFECTS_ON as ALL_ON
from pamgen.sim.rig.effects import effects_markdown, validate_effects
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.rig.reference import ReferencePlant
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, record_state, rig_vector
from pamgen.sim.scenario import ScenarioError, load_scenario
from pamgen.sim.simulate import run_c
from tests.support.sil_support import ROOT

TS = 1e-3


@cache
def _all_on_run():
    sc = load_scenario("fig5")
    eff = validate_effects({k: v for k, v in ALL_ON.items() if k != "scale"})
    rig = build_rig(read_rig_file(sc.params_path), sc.truth, eff)
    res = LoopRunner.for_scenario(sc).run(rig, pressure_noise(sc.n_steps, 200.0, 1))
    return rig, res


@pytest.mark.parametrize("k0", [0, 700, 1400, 2400, 2700])
def test_c_integrator_matches_scipy_over_the_fig5_closed_loop(k0):
    """Every effect on; segments at rest, accelerating, cruising, braking, settling.

    The C loop's record (state at each sample, command the valve saw) is replayed open loop
    through the Python plant under DOP853 at rtol 1e-12: the C integrator (rtol 1e-9) agrees
    within 2 nm in position and 0.5 Pa in pressure (docs/simulation.md: accuracy).
    """
    rig, res = _all_on_run()
    assert res.plant_status == 0 and len(res.data) == 6000
    n = 40
    ref = ReferencePlant(rig).replay(
        record_state(res, k0),
        res.col("valve_applied_V")[k0 : k0 + n],
        np.full(n, rig.mass),
        TS,
    )
    got = np.array([record_state(res, k) for k in range(k0, k0 + n + 1)])
    assert np.max(np.abs(ref[:, 1] - got[:, 1])) <= 2e-9
    assert np.max(np.abs(ref[:, 0] - got[:, 0])) <= 0.5
    assert np.max(np.abs(ref[:, 5] - got[:, 5])) <= 1e-5


def test_delay_shifts_the_command_by_one_sample():
    _, res = _all_on_run()
    u, seen = res.col("valve_V"), res.col("valve_applied_V")
    assert seen[0] == pytest.approx(0.12)  # the valve's own zero before the first command
    np.testing.assert_array_equal(seen[1:], u[:-1])


def test_effects_off_reproduce_the_consistent_truth_open_loop():
    """Two implementations of eq. 15: the consistent truth (CasADi graph, RK4 0.1 ms) and the
    independent plant with every effect off (hand-written C, DP5(4)) agree on the fig5 command
    sequence within 0.3 um over 6 s of a marginally stable open-loop pneumatic spring."""
    sc = load_scenario("fig5")
    cons = run_c(sc)
    r = rig_vector(sc)
    c = CPlant(r)
    x = RigPhysics(r).rest_state(0.3)
    z = np.empty(len(cons.data))
    p = np.empty(len(cons.data))
    for k, u in enumerate(cons.col("valve_V")):
        z[k], p[k] = x[1], x[0]
        x, rc, _ = c.advance(x, u, r.mass, TS)
        assert rc == 0
    assert np.max(np.abs(z - cons.col("z_m"))) <= 0.3e-6
    assert np.max(np.abs(p - cons.col("p_Pa"))) <= 1.0


def _scenario(tmp_path, truth_text):
    text = (ROOT / "scenarios" / "fig5.toml").read_text()
    head = text[: text.index("[truth]")]
    f = tmp_path / "s.toml"
    f.write_text(head.replace("../params", str(ROOT / "params")) + truth_text)
    return f


BASE_TRUTH = """[truth]
model = "independent"
spool_tau_s = 0.003
encoder_resolution_m = 1.0e-6
pressure_noise_Pa = 200.0
seed = 1
"""


@pytest.mark.parametrize(
    "extra,key",
    [
        ("[truth.hysteresis]\nfraction = 1.5\n", "truth.hysteresis.fraction"),
        ("[truth.hysteresis]\nfractoin = 0.1\n", "truth.hysteresis.fractoin"),
        ('[truth.valve]\nflow = "laminar"\n', "truth.valve.flow"),
        ("[truth.delay]\nsamples = 0.5\n", "truth.delay.samples"),
        ("[truth.wobble]\nx = 1\n", "truth.wobble"),
        (
            '[truth.valve]\nflow = "iso6358"\ncritical_ratio = 0.5\nlaminar_ratio = 0.4\n',
            "truth.valve.laminar_ratio",
        ),
    ],
)
def test_bad_effect_keys_are_named(tmp_path, extra, key):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(_scenario(tmp_path, BASE_TRUTH + extra))
    assert key in str(exc.value)


def test_truth_model_rules(tmp_path):
    bad = BASE_TRUTH.replace('"independent"', '"exact"')
    with pytest.raises(ScenarioError, match="truth.model"):
        load_scenario(_scenario(tmp_path, bad))
    with pytest.raises(ScenarioError, match="truth.substeps"):
        load_scenario(_scenario(tmp_path, BASE_TRUTH + "substeps = 10\n"))
    cons = BASE_TRUTH.replace('"independent"', '"consistent"')
    with pytest.raises(ScenarioError, match="truth.hysteresis"):
        load_scenario(_scenario(tmp_path, cons + "[truth.hysteresis]\nfraction = 0.03\n"))
    sc = load_scenario(_scenario(tmp_path, BASE_TRUTH + "[truth.hysteresis]\nfraction = 0.03\n"))
    assert sc.truth["effects"]["hysteresis"]["fraction"] == 0.03
    assert sc.truth["effects"]["valve"]["flow"] == "saint-venant"  # default


def test_docs_list_every_effect_with_its_default():
    assert effects_markdown() in (ROOT / "docs" / "simulation.md").read_text()


def test_rig_loop_follows_retargets_like_the_consistent_loop():
    sc = load_scenario("fig5_retarget")
    assert sc.move["retarget"]
    cons = run_c(sc)
    ind = LoopRunner.for_scenario(sc).run(rig_vector(sc), pressure_noise(sc.n_steps, 0.0, 1))
    for col in ("z_ref_m", "zdot_ref_m_per_s", "zddot_ref_m_per_s2"):
        np.testing.assert_array_equal(ind.col(col), cons.col(col))
    assert abs(ind.col("z_m")[-1] - sc.move["retarget"][-1][1]) < 20e-6
