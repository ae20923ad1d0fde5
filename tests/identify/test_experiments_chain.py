"""The identification chain end to end on a short schedule (issue 29): a parameter file drawn
10-30 % off the independent plant with the `realistic` effects -> `pamgen experiments` -> the
experiment C on the host driving the plant through the simulated board -> the log ->
`pamgen log2data` -> `pamgen identify` -> `pamgen generate` -> fig5 on the same plant.

The identified values are checked against the plant's true ones within the accuracy
docs/identification.md states; the full schedule over several draws is
benchmarks/bench_experiments.py."""

from __future__ import annotations

import pytest

from pamgen.identify.exp_log import read_log
from pamgen.identify.exp_log_check import check_complete
from pamgen.identify.experiments_chain import run_chain
from pamgen.identify.reidentify_checks import FIG5_BOUNDS
from pamgen.model.experiment_log import EXPERIMENTS
from tests.support.sil_support import PARAMS_FILE, ROOT

SHORT = ROOT / "tests" / "identify" / "experiments_short.toml"
#: the accuracy docs/identification.md states (the effects' aims; the clean data's tolerances)
AIMS = {
    "area_rel": 0.005,
    "volume_rel": 0.005,
    "area_gain_rel": 0.005,
    "zero_shift_V": 0.005,
    "deadzone_halfwidth_V": 0.005,
    "coulomb_rel": 0.10,
    "hysteresis_rel": 0.20,
    "pressure_offset_Pa": 500.0,
    "viscous_Ns_per_m": 2.0,
}
pytestmark = pytest.mark.xdist_group("experiments_chain")  # one chain, one worker


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    return run_chain(tmp_path_factory.mktemp("chain"), PARAMS_FILE, seed=29, experiments_file=SHORT)


def test_the_experiments_ran_through_a_115200_baud_uart(chain):
    s = chain.run.summary
    assert chain.run.returncode == 0, chain.run.output
    assert s["dropped"] == 0 and s["overflow"] == 0 and s["integration_error"] == 0
    assert s["requests"] == 12  # vessel, muscle, 4 clamps, unclamp, 3 + 2 loads
    assert 0.1 <= min(abs(f - 1.0) for f in chain.factors.values())
    assert max(abs(f - 1.0) for f in chain.factors.values()) <= 0.3


def test_the_log_shows_the_stated_order(chain):
    log = read_log(chain.run.log)
    order = [r.experiment for r in log.runs]
    assert [e for i, e in enumerate(order) if i == 0 or order[i - 1] != e] == list(EXPERIMENTS)
    steps = [r.step for r in log.runs]
    assert steps == sorted(steps)  # never a step skipped back or repeated
    assert log.ended and check_complete(log) == []


def test_identified_values_are_within_the_stated_accuracy(chain):
    e = chain.errors
    bad = {k: e[k] for k, lim in AIMS.items() if not abs(e[k]) <= lim}
    assert not bad, f"beyond the stated accuracy: {bad} (all: {e})"
    assert chain.identified["valve.flow_law"] == 1 and abs(e["critical_ratio"]) < 0.02
    # the effects the `realistic` plant has and identify estimates: found, and roughly right
    assert any("the valve leaks" in n for n in chain.notes) and abs(e["leak_rel"]) < 0.2
    assert any("the pressure reading lags" in n for n in chain.notes)
    assert abs(e["sensor_lag_s"]) < 1.0e-3


def test_fig5_of_the_identified_controller_on_the_plant(chain):
    m = chain.fig5
    assert m["max_dynamic_error_m"] <= FIG5_BOUNDS["max_dynamic_error_m"]
    assert m["static_error_m"] <= FIG5_BOUNDS["static_error_m"]
    assert m["fault_steps"] == 0 and m["diverged"] == 0
