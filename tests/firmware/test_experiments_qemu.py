"""One identification experiment on the emulated Cortex-M4F (issue 29): the generated
sequencer, the firmware's experiment loop and the simulated board on the independent plant
(`realistic` effects), built strict, single precision, hard float (`make experiments-m4`), run
under QEMU mps2-an386 with semihosting file I/O. Its log is read back, the valve identified
from it, and compared with the same program built for the host (double). Skipped without the
cross toolchain or QEMU (`make deps-embedded`)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from pamgen.firmware_c.tools import fwtools
from pamgen.identify.exp_log import read_log
from pamgen.identify.exp_log_check import check_complete
from pamgen.identify.log2data import log_to_data
from pamgen.identify.reidentify_scenario import two_rig_scenario
from pamgen.identify.valve import identify_valve
from pamgen.model.param_io import load_params
from pamgen.sim.experiments_run import build_host, parse_summary, run_experiments
from pamgen.sim.rig_loop import rig_vector
from tests.support.sil_support import GENERATED, PARAMS_FILE, ROOT

_MISSING = fwtools.cross_toolchain_missing()
if _MISSING and os.environ.get("PAMGEN_REQUIRE_PIL") == "1":  # .ci/run: the target is mandatory
    pytest.fail(f"Cortex-M4F toolchain/QEMU required but {_MISSING}", pytrace=False)
if _MISSING:
    pytest.skip(f"Cortex-M4F toolchain/QEMU {_MISSING}", allow_module_level=True)

pytestmark = pytest.mark.xdist_group("experiments_qemu")  # one build, one emulated run
SCHEDULE = "tests/firmware/experiments_qemu.toml"
EXP_GEN = ROOT / "build" / "experiments-qemu"
M4 = ROOT / "build" / "firmware" / "m4-experiments-qemu"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    fwtools.make(
        "experiments-m4", f"EXP_FILE={SCHEDULE}", f"EXP_GEN={EXP_GEN}", f"M4_DIR={M4}", timeout=600
    )
    d = tmp_path_factory.mktemp("qemu")
    sc = two_rig_scenario("realistic", PARAMS_FILE, PARAMS_FILE)
    rig = rig_vector(sc)
    rig_file = d / "rig.bin"
    np.ascontiguousarray(rig.values, dtype="<f8").tofile(rig_file)
    res = fwtools.run_qemu(
        M4 / "experiments.elf", (str(rig_file), str(d / "target.bin")), timeout=900
    )
    host = run_experiments(build_host(GENERATED, EXP_GEN), rig, d / "host.bin", seed=1)
    return res, d / "target.bin", host, sc


def test_the_valve_experiment_completes_on_the_target(runs):
    res, log, _, _ = runs
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert "pamexp: port=cortex-m4 precision=float" in out
    s = parse_summary(out)
    assert s["result"] == 2 and s["dropped"] == 0 and s["integration_error"] == 0
    assert s["requests"] == 2  # connect the vessel, reconnect the muscle
    assert s["sent"] == log.stat().st_size


def test_its_log_identifies_the_valve(runs):
    _, log, _, sc = runs
    lf = read_log(log)
    assert check_complete(lf) == []
    with pytest.warns(UserWarning, match="no complete area, volume run"):
        log_to_data([log], log.parent / "data", PARAMS_FILE)
    gas = load_params(PARAMS_FILE).gas
    eff = sc.truth["effects"]
    with pytest.warns(UserWarning, match="the valve leaks"):
        fit = identify_valve(
            log.parent / "data" / "valve.csv", gas, eff["pressure_sensor"]["offset_Pa"]
        )
    v = load_params(PARAMS_FILE).valve
    assert fit.flow == "iso6358"
    assert abs(fit.area_gain_m2_per_V / v.area_gain_m2_per_V - 1.0) < 0.005
    assert abs(fit.zero_shift_V - v.zero_shift_V) < 0.005
    assert abs(fit.deadzone_halfwidth_V - v.deadzone_halfwidth_V) < 0.005
    # the leakage is detected (its precision needs longer runs inside the dead zone than this
    # short schedule's 2 s: the chain's and the benchmark's full schedules)
    assert 0.5 < fit.leak_area_m2 / eff["valve"]["leak_area_m2"] < 2.0


def test_target_and_host_run_the_same_program(runs):
    _, log, host, _ = runs
    assert host.returncode == 0
    t, h = read_log(log), read_log(host.log)
    assert [(r.experiment, r.run, r.u_V) for r in t.runs] == [
        (r.experiment, r.run, r.u_V) for r in h.runs
    ]
    for a, b in zip(t.runs, h.runs, strict=True):
        assert abs(a.n_expected - b.n_expected) <= 2, a.describe()
