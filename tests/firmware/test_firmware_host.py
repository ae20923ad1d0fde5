"""Host (POSIX) port of the firmware (firmware_c/): strict builds in both precisions, the fig5
closed loop through the loop skeleton and the simulated rig, the real-time loop and its overrun
counter, and the libm sensitivity that the PIL tolerance is based on."""

from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest

from pamgen.codegen.cbuild import STRICT_FLAGS
from pamgen.firmware_c.tools import fwtools
from pamgen.verify import pil
from tests.support.sil_support import PRECISIONS, ROOT, reference_params

#: one worker: each worker's `built` would run make on the same build/firmware binaries, and
#: one rebuilding pamfw while another executes it fails (EACCES) after generated/ changed
pytestmark = pytest.mark.xdist_group("firmware_host")


@pytest.fixture(scope="module")
def built():
    fwtools.make("firmware-host", "firmware-host-ulp")


@pytest.fixture(scope="module")
def fig5_runs(built):
    return {p: fwtools.run_host(p, "--free-run", "--csv") for p in PRECISIONS}


def _dry_run(target: str) -> list[str]:
    res = subprocess.run(
        ["make", "-n", "-B", "-C", str(ROOT), target], capture_output=True, text=True, check=True
    )
    return [ln for ln in res.stdout.splitlines() if " -o " in ln and "pamfw" in ln]


def test_host_firmware_builds_with_the_strict_warning_set_in_both_precisions(built):
    lines = _dry_run("firmware-host")
    assert len(lines) == 2, lines
    for ln in lines:
        assert all(flag in ln.split() for flag in STRICT_FLAGS), ln
        for src in (
            "firmware_c/app/loop.c",
            "firmware_c/hal/hal_sim.c",
            "firmware_c/port/posix/timebase.c",
            "generated/pam_controller.c",
        ):
            assert src in ln
    assert sum("-DPAM_USE_FLOAT" in ln for ln in lines) == 1
    for p in PRECISIONS:
        assert (fwtools.FW_BUILD / f"host-{p}" / "pamfw").exists()


@pytest.mark.parametrize("precision", PRECISIONS)
def test_fig5_closed_loop_on_the_host(fig5_runs, precision):
    run = fig5_runs[precision]
    s = run.summary
    assert run.returncode == 0, run.text[-2000:]
    assert run.banner == {"port": "posix", "precision": precision, "mode": "free-run"}
    assert s["ticks"] == 6000 and s["faults"] == 0 and s["overruns"] == 0
    assert s["max_dyn_err_m"] < 2e-4  # measured 8.7e-5 m (both precisions)
    assert s["static_err_m"] < 1e-5  # measured 4.2e-6 m (float), 2.7e-6 m (double)
    assert abs(s["final_z_meas_m"] - 0.050) < 1e-5
    assert run.csv.shape == (600, 7)
    zr = run.col("z_ref_m")
    assert zr[0] == pytest.approx(0.300, abs=1e-7) and zr[-1] == pytest.approx(0.050, abs=1e-7)
    assert np.all(np.abs(run.col("valve_V")) <= 5.0)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_fig5_from_power_on_through_the_start_up_on_the_host(built, precision):
    """--startup: the simulated rig vented on its brake at 300 mm, pam_startup_step through the
    loop (brake through the HAL) until it hands over, then the move 0.5 s later."""
    run = fwtools.run_host(precision, "--free-run", "--csv", "--startup")
    assert run.returncode == 0, run.text[-2000:]
    line = next(ln for ln in run.text.splitlines() if ln.startswith("startup "))
    kv = dict(item.split("=") for item in line.split()[1:])
    t_ho, z_hold = float(kv["handover_s"]), float(kv["z_hold_m"])
    assert 0.0 < t_ho <= 10.0 and int(kv["status"]) & 1  # PAM_STARTUP_DONE
    p = reference_params().controller
    assert p.z_min_m <= z_hold <= p.z_max_m
    s = run.summary
    assert s["faults"] == 0 and abs(s["final_z_meas_m"] - 0.050) < 1e-5
    t, z = run.col("t_s"), run.col("z_m")
    early = t <= t_ho + 0.5  # the start-up and the hold before the move: slow, never above z_max
    speed = np.abs(np.diff(z[early])) / np.diff(t[early])
    assert np.max(speed) <= p.range_return_speed_m_per_s
    assert np.max(z) <= p.z_max_m


def test_float_and_double_firmware_agree(fig5_runs):
    d = pil.compare(fig5_runs["double"], fig5_runs["float"])
    assert d["z_m"] < 2e-5, d  # measured 6.2e-6 m (the rest position, a few encoder counts)
    assert d["p_Pa"] < 2000.0, d  # measured ~410 Pa


def test_real_time_loop_sleeps_to_absolute_deadlines_and_reports_overruns(built):
    t0 = time.monotonic()
    run = fwtools.run_host("float", "--ticks", "200")
    elapsed = time.monotonic() - t0
    s = run.summary
    assert run.returncode == 0, run.text
    assert run.banner["mode"] == "real-time"
    assert s["ticks"] == 200
    assert elapsed >= 0.195  # 200 periods of 1 ms, slept with clock_nanosleep
    assert 0 <= s["overruns"] <= 200  # a loaded CI machine may overrun; it is counted
    assert s["max_late_us"] >= 0.0
    print(
        f"real time, 200 ticks: {s['overruns']:.0f} overruns, max wake-up latency "
        f"{s['max_late_us']:.0f} us, max response {s['max_busy_us']:.0f} us"
    )


def test_an_injected_overrun_is_counted(built):
    run = fwtools.run_host("float", "--ticks", "100", "--inject-overrun", "50")
    assert run.returncode == 0, run.text
    assert run.summary["overruns"] >= 1
    assert run.summary["max_busy_us"] >= 2500.0


def test_pil_tolerance_admits_a_different_libm(built):
    """Every tanhf/powf off by one ulp (several patterns) stays inside the PIL tolerance."""
    sens = pil.sensitivity()
    for mode, d in sens.items():
        assert not pil.violations(d), (mode, d)
    assert sens["worst"]["rows_differing"] > 0  # the perturbation does reach the loop
    print("1-ulp libm sensitivity, worst: " + pil.fmt_diff(sens["worst"]))
