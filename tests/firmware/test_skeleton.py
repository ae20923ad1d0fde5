"""``pamgen firmware``: the skeleton's files, what it refuses to overwrite, its builds.

The wheel test (tests/cli/test_wheel.py) builds the skeleton from a fresh virtual environment
with Make, host and Cortex-M4F; here: the files and the prefix, the overwrite rules, a
controller with another prefix, and the CMake builds (host, and the Cortex-M4F toolchain file
with a run on QEMU).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from pamgen.firmware_c.skeleton import FILES, MANIFEST, write_firmware
from pamgen.firmware_c.tools.fwtools import cross_toolchain_missing
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import GENERATED, PARAMS_FILE

pytestmark = pytest.mark.xdist_group("firmware_skeleton")


def _run(cmd: list[str], cwd: Path | None = None, timeout: float = 300) -> str:
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}\n{res.stdout}\n{res.stderr}"
    return res.stdout


def _handover(out: str) -> float:
    m = re.search(r"^startup handover_s=([0-9.]+) status=(\d+)", out, re.M)
    assert m and int(m.group(2)) & 1, out  # PAM_STARTUP_DONE
    return float(m.group(1))


def test_the_skeleton_is_the_listed_files_and_a_manifest(tmp_path):
    out = tmp_path / "fw"
    res = run_pamgen("firmware", "--out", out)
    assert res.returncode == 0, res.stderr
    written = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert written == {f.path for f in FILES} | {MANIFEST}
    man = json.loads((out / MANIFEST).read_text())
    assert man["generator"] == "pamgen firmware" and set(man["files"]) == {f.path for f in FILES}
    hal = (out / "hal" / "hal.h").read_text()
    assert "void hal_brake_write(int engage);" in hal and "hal_valve_write" in hal
    assert "pam_startup_step" in (out / "app" / "loop.c").read_text()
    assert "include $(CONTROLLER)/pam_sources.mk" in (out / "Makefile").read_text()


def test_what_is_in_the_way_is_refused_and_the_controller_never_touched(tmp_path):
    out = tmp_path / "fw"
    write_firmware(out)
    (out / "controller").mkdir()
    (out / "controller" / "mine.c").write_text("int x;\n")
    (out / "notes.txt").write_text("mine\n")
    write_firmware(out)  # pristine: a second run is fine
    loop = out / "app" / "loop.c"
    loop.write_text(loop.read_text() + "/* edited */\n")
    res = run_pamgen("firmware", "--out", out)
    assert res.returncode == 2
    assert "app/loop.c" in res.stderr and "--force" in res.stderr
    assert loop.read_text().endswith("/* edited */\n")  # nothing was written
    res = run_pamgen("firmware", "--out", out, "--force")
    assert res.returncode == 0, res.stderr
    assert not loop.read_text().endswith("/* edited */\n")
    assert (out / "controller" / "mine.c").read_text() == "int x;\n"
    assert (out / "notes.txt").read_text() == "mine\n"
    # a file the user put where the skeleton's goes is refused too
    fresh = tmp_path / "fresh"
    (fresh / "hal").mkdir(parents=True)
    (fresh / "hal" / "hal.h").write_text("/* my HAL */\n")
    res = run_pamgen("firmware", "--out", fresh)
    assert res.returncode == 2 and "hal/hal.h" in res.stderr
    assert not (fresh / MANIFEST).exists()
    f = tmp_path / "a-file"
    f.write_text("x")
    res = run_pamgen("firmware", "--out", f)
    assert res.returncode == 2 and "not a directory" in res.stderr
    res = run_pamgen("firmware", "--out", tmp_path / "x", "--controller", "hal")
    assert res.returncode == 2 and "--controller hal" in res.stderr
    res = run_pamgen("firmware", "--out", tmp_path / "y", "--prefix", "Bad")
    assert res.returncode == 2 and "--prefix" in res.stderr


def test_a_controller_of_another_prefix_builds_and_runs_from_power_on(tmp_path):
    out = tmp_path / "fw"
    assert run_pamgen("firmware", "--out", out, "--prefix", "rig").returncode == 0
    res = run_pamgen(
        "generate", "--params", PARAMS_FILE, "--out", out / "controller", "--prefix", "rig"
    )
    assert res.returncode == 0, res.stderr
    for f in out.rglob("*.[ch]"):
        if "controller" not in f.parts:
            assert not re.search(r"\bpam_|\bPAM_", f.read_text()), f
    _run(["make", "-s", "-C", str(out), "OPT=-O0", "build/host-float/pamfw"])
    text = _run([str(out / "build" / "host-float" / "pamfw"), "--free-run", "--startup"])
    assert _handover(text) <= 10.0
    assert "faults=0" in text


def test_cmake_builds_host_and_cortex_m4f_and_qemu_runs_it(tmp_path):
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake not installed")
    out = tmp_path / "fw"
    write_firmware(out)
    shutil.copytree(GENERATED, out / "controller")
    fast = "-DCMAKE_BUILD_TYPE=Debug"  # -O0: the test is of the build files, not the code
    _run([cmake, "-S", str(out), "-B", str(out / "b"), fast])
    _run([cmake, "--build", str(out / "b"), "-j", "2"])
    assert _handover(_run([str(out / "b" / "pamfw"), "--free-run", "--startup"])) <= 10.0
    missing = cross_toolchain_missing()
    if missing:
        pytest.skip(missing)
    tc = out / "cmake" / "arm-none-eabi.cmake"
    _run([cmake, "-S", str(out), "-B", str(out / "m4"), f"-DCMAKE_TOOLCHAIN_FILE={tc}", fast])
    _run([cmake, "--build", str(out / "m4"), "-j", "2"])
    semi = "enable=on,target=native,arg=pamfw,arg=--free-run,arg=--startup"
    qemu = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-icount", "shift=0,sleep=off"]
    text = _run(
        [
            "timeout",
            "120",
            *qemu,
            "-semihosting-config",
            semi,
            "-kernel",
            str(out / "m4" / "pamfw.elf"),
        ]
    )
    assert "port=cortex-m4 precision=float" in text
    assert _handover(text) <= 10.0
