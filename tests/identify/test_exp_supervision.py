"""The friction moves under the controller's start checks and sensor supervision: the generated
experiments on the independent plant, where the operator sets the wrong load (the controller
refuses to start) and where the pressure sensor sticks during a move (the supervision stops it).
Each is an abort of that run, logged with the controller's bits, with the valve at its safe
voltage, and log2data names it."""

from __future__ import annotations

import pytest

from pamgen.codegen.experiments import write_experiments
from pamgen.identify.exp_log import LogError, read_log
from pamgen.identify.exp_log_check import check_complete
from pamgen.model import experiment_log as lg
from pamgen.model.param_io import load_params
from pamgen.model.signals import start_bit, status_bit
from pamgen.sim.experiments_run import build_host, run_experiments
from pamgen.sim.rig.params import build_rig, read_rig_file
from tests.support.sil_support import GENERATED, PARAMS_FILE

FRICTION_ONLY = """
[valve]
enabled = false
[volume]
enabled = false
[area]
enabled = false
[friction]
loads_kg = [60.0]
speeds_m_per_s = [0.05]
"""


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """The friction moves alone, built for the host; a function running them on the plant."""
    d = tmp_path_factory.mktemp("expsup")
    (d / "friction.toml").write_text(FRICTION_ONLY, encoding="utf-8")
    write_experiments(PARAMS_FILE, d / "friction.toml", d / "exp")
    exe = build_host(GENERATED, d / "exp")
    rig = build_rig(
        read_rig_file(PARAMS_FILE), {"spool_tau_s": 0.003, "encoder_resolution_m": 1e-6}
    )

    def run(name: str, **kw):
        return run_experiments(exe, rig, d / f"{name}.bin", seed=5, **kw)

    return run


def _abort(log):
    a = read_log(log).aborted
    assert a is not None
    return a


SAFE_V = load_params(PARAMS_FILE).valve.safe_voltage_V


def test_the_right_load_runs_through(sim):
    res = sim("intact")
    assert res.returncode == 0, res.output
    assert res.summary["p_stuck_tick"] == -1
    check_complete(read_log(res.log))


def test_a_wrong_load_is_refused_at_the_hand_over(sim):
    res = sim("light", load_factor=0.3)  # the operator put 18 kg on, not 60 kg
    assert res.returncode == 1
    assert "aborted: the controller refused to start" in res.output
    assert res.summary["abort"] == lg.ABORTS["start"][0]
    assert res.summary["valve_V"] == pytest.approx(SAFE_V)
    a = _abort(res.log)
    assert a["code"] == lg.ABORTS["start"][0]
    assert int(a["a"]) == start_bit("HOLD_BAND")  # readings valid: the pressure holds 18 kg
    with pytest.raises(
        LogError,
        match=r"\(friction, run 0\): the controller refused to start.*"
        r"refused: HOLD_BAND; pressure reading",
    ):
        check_complete(read_log(res.log))


def test_a_stuck_pressure_sensor_stops_the_move_and_aborts_the_run(sim):
    res = sim("stuck", p_stuck_above_m=0.12)  # in the first move up (0.04 -> 0.254 m)
    assert res.returncode == 1, res.output
    assert res.summary["p_stuck_tick"] > 0
    assert "aborted: the controller's sensor supervision stopped the move" in res.output
    assert res.summary["valve_V"] == pytest.approx(SAFE_V)
    a = _abort(res.log)
    assert a["code"] == lg.ABORTS["supervision"][0]
    bits = int(a["a"])
    assert bits & status_bit("P_FAULT") and bits & status_bit("SAFE_STOP")
    assert a["tick"] >= res.summary["p_stuck_tick"]
    log = read_log(res.log)
    runs = [r for r in log.runs if r.experiment == "friction"]
    assert runs[-1].end_reason == "aborted" and not runs[-1].usable  # the run it stopped
    with pytest.raises(
        LogError,
        match=r"\(friction, run \d\): the controller's sensor "
        r"supervision stopped the move.*P_FAULT.*SAFE_STOP",
    ):
        check_complete(log)
