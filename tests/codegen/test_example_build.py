"""Drop-in C: a copy of generated/ builds with its CMakeLists.txt and with pam_sources.mk, in
double and float under the strict warning set, and the example loop runs and converges.

The builds here test the build files, so they compile without optimisation (the planner's
6,000 lines take 2.4 s at -O2, 0.7 s at -O0); the strict -O2 builds of every generated file, in
both precisions, are in tests/codegen/test_c_contract.py.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from pamgen.codegen.cflags import WARNING_FLAGS
from pamgen.codegen.example import DEMO, REACTIONS
from pamgen.codegen.outputs import files_of
from pamgen.model.signals import STATUS_BITS
from pamgen.model.startup_signals import STATUS_BITS as STARTUP_STATUS_BITS
from tests.support.sil_support import GENERATED


def _need(tool: str) -> str:
    found = shutil.which(tool)
    if found is None:
        if os.environ.get("PAMGEN_REQUIRE_CMAKE") == "1":
            pytest.fail(f"{tool} is required (PAMGEN_REQUIRE_CMAKE=1) but not on PATH")
        pytest.skip(f"{tool} not installed")
    return found


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    res = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stdout}\n{res.stderr}"
    return res.stdout


def _check_example_output(out: str) -> None:
    assert out.strip().splitlines()[-1] == "converged", out
    m = re.search(r"final error ([0-9.]+) um", out)
    assert m and float(m.group(1)) * 1e-6 < DEMO["final_tol_m"], out
    assert "samples with a fault 0," in out, out
    # the start-up hands over at rest on the example's board (the model-consistent plant): at
    # the equilibrium pressure of the hand-over position, within 10 s
    hand = re.search(
        r"hand-over after ([0-9.]+) s at z = [0-9.]+ m, p = ([0-9]+) Pa "
        r"\(equilibrium pressure ([0-9]+) Pa\)",
        out,
    )
    assert hand and float(hand.group(1)) <= 10.0, out
    assert abs(float(hand.group(2)) - float(hand.group(3))) < 1e-3 * float(hand.group(3)), out


@pytest.fixture
def vendor(tmp_path: Path) -> Path:
    """generated/ copied into someone else's source tree."""
    dest = tmp_path / "third_party" / "pamctl"
    shutil.copytree(GENERATED, dest)
    return dest


def test_cmake_standalone_double_strict(vendor: Path, tmp_path: Path):
    cmake = _need("cmake")
    build = tmp_path / "build"
    _run(
        [cmake, "-S", str(vendor), "-B", str(build), "-DPAM_STRICT_WARNINGS=ON"]
        + ["-DCMAKE_EXPORT_COMPILE_COMMANDS=ON"]
    )
    _run([cmake, "--build", str(build), "-j", "2"])
    commands = json.loads((build / "compile_commands.json").read_text())
    compiled = {Path(c["file"]).relative_to(vendor).as_posix() for c in commands}
    assert compiled == set(
        files_of("library", "pam") + files_of("plant", "pam") + ["examples/main.c"]
    )
    for c in commands:
        for flag in (*WARNING_FLAGS, "-std=c99"):
            assert flag in c["command"].split(), (c["file"], flag)
        assert "-DPAM_USE_FLOAT" not in c["command"]
    _check_example_output(_run([str(build / "pam_example")]))


def test_cmake_add_subdirectory_float_strict(vendor: Path, tmp_path: Path):
    """A user's project includes the directory and links pam::controller, in float."""
    cmake = _need("cmake")
    app = tmp_path / "app"
    app.mkdir()
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\n"
        "project(user_app C)\n"
        "add_subdirectory(../third_party/pamctl pamctl)\n"
        "add_executable(user_app main.c)\n"
        "target_link_libraries(user_app PRIVATE pam::controller)\n"
    )
    (app / "main.c").write_text(
        '#include "pam_controller.h"\n'
        "int main(void)\n{\n"
        "    pam_state_t st;\n    pam_output_t out;\n"
        "    pam_meas_t y = {PAM_R(0.15), PAM_R(0.0)};\n"
        "    pam_ref_t r = {PAM_R(0.15), PAM_R(0.0), PAM_R(0.0), PAM_R(0.0)};\n"
        "    y.p_Pa = pam_equilibrium_pressure(&pam_default_params, y.z_m,"
        " pam_default_params.load_mass_kg);\n"
        "    (void)pam_ctrl_init(&pam_default_params, &pam_default_gains, &y, &r, 0u, &st);\n"
        "    return (sizeof(pam_real) == sizeof(float)\n"
        "            && pam_ctrl_step(&pam_default_params, &pam_default_gains, &st, &y, &r, &out)"
        " == 0u) ? 0 : 1;\n}\n"
    )
    build = tmp_path / "build"
    _run(
        [cmake, "-S", str(app), "-B", str(build), "-DPAM_USE_FLOAT=ON"]
        + ["-DPAM_STRICT_WARNINGS=ON", "-DPAM_BUILD_EXAMPLE=ON"]
    )
    _run([cmake, "--build", str(build), "-j", "2"])
    _run([str(build / "user_app")])
    _check_example_output(_run([str(build / "pamctl" / "pam_example")]))
    cache = (build / "CMakeCache.txt").read_text()
    assert "PAM_USE_FLOAT:BOOL=ON" in cache


@pytest.mark.parametrize("use_float", [0, 1], ids=["double", "float"])
def test_make_fragment_strict(vendor: Path, tmp_path: Path, use_float: int):
    make = _need("make")
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "Makefile").write_text(
        "include ../third_party/pamctl/pam_sources.mk\n"
        "CFLAGS += $(PAM_STRICT_CFLAGS) -O0\n"
        "CPPFLAGS += $(PAM_CPPFLAGS)\n"
        "example: $(PAM_EXAMPLE_SRC) $(PAM_CONTROLLER_SRC) $(PAM_PLANT_SRC)\n"
        "\t$(CC) $(CPPFLAGS) $(CFLAGS) $^ -o $@ $(PAM_LDLIBS)\n"
        "print-%:\n\t@echo $($*)\n"
    )
    flag = f"PAM_USE_FLOAT={use_float}"
    srcs = _run([make, "-s", "-C", str(proj), flag, "print-PAM_CONTROLLER_SRC"]).split()
    assert [Path(s).name for s in srcs] == files_of("library", "pam")
    assert all((proj / s).is_file() for s in srcs)  # paths relative to the including Makefile
    cppflags = _run([make, "-s", "-C", str(proj), flag, "print-PAM_CPPFLAGS"])
    assert ("-DPAM_USE_FLOAT" in cppflags) == bool(use_float)
    _run([make, "-s", "-C", str(proj), flag, "example"])
    _check_example_output(_run([str(proj / "example")]))


def test_every_status_bit_has_a_reaction_in_the_example():
    """A new status bit needs a decision of what an application does (pamgen.codegen.example)."""
    assert [r.bit for r in REACTIONS] == [name for name, _, _ in STATUS_BITS]
    text = (GENERATED / "examples" / "main.c").read_text()
    for name, _, _ in STATUS_BITS:
        assert f"case PAM_STATUS_{name}:" in text, name
    assert "pam_startup_step(" in text and "pam_startup_default_config(" in text
    assert "pam_traj_plan(" in text and "pam_ctrl_step(" in text
    for name, _, _ in STARTUP_STATUS_BITS:  # every fault of the start-up stops the example
        assert not name.startswith("FAULT_") or f"PAM_STARTUP_{name}" in text, name


def test_readme_make_recipe_keeps_objects_out_of_the_generated_directory(vendor, tmp_path):
    """The recipe of README builds into PAM_OBJ_DIR; `pamgen generate` then replaces the
    directory again (objects inside it would make it refuse)."""
    from pamgen.codegen.generate import generate
    from tests.support.sil_support import PARAMS_FILE

    make = _need("make")
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "Makefile").write_text(
        "include ../third_party/pamctl/pam_sources.mk\n"
        "CPPFLAGS += $(PAM_CPPFLAGS)\n"
        "CFLAGS += -O0\n"
        "example: $(PAM_EXAMPLE_OBJ) $(PAM_CONTROLLER_OBJ) $(PAM_PLANT_OBJ)\n"
        "\t$(CC) $^ -o $@ $(PAM_LDLIBS)\n"
    )
    _run([make, "-s", "-C", str(proj), "example", "-j", "2"])
    _check_example_output(_run([str(proj / "example")]))
    assert not list(vendor.rglob("*.o"))
    objs = sorted(p.relative_to(proj / "build" / "pam").as_posix() for p in proj.rglob("*.o"))
    assert objs == sorted(
        [f.replace(".c", ".o") for f in files_of("library", "pam") + files_of("plant", "pam")]
        + ["examples/main.o"]
    )
    generate(PARAMS_FILE, vendor)  # the generated directory is still pamgen's to replace


@pytest.mark.parametrize("use_float", ["OFF", "ON"], ids=["double", "float"])
def test_installed_package_is_found_by_find_package(vendor: Path, tmp_path: Path, use_float):
    """`cmake --install` of the generated directory, then find_package(pam_controller) in
    another project: the example builds against the installed targets and runs."""
    cmake = _need("cmake")
    build, prefix = tmp_path / "build", tmp_path / "prefix"
    flags = [f"-DPAM_USE_FLOAT={use_float}", "-DPAM_BUILD_EXAMPLE=OFF"]
    _run([cmake, "-S", str(vendor), "-B", str(build), *flags])
    _run([cmake, "--build", str(build), "-j", "2"])
    _run([cmake, "--install", str(build), "--prefix", str(prefix)])
    assert (prefix / "include" / "pam" / "pam_controller.h").is_file()
    app = tmp_path / "app"
    app.mkdir()
    shutil.copy(vendor / "examples" / "main.c", app / "main.c")
    version = json.loads((vendor / "MANIFEST.json").read_text())["api_version"]
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\n"
        "project(app LANGUAGES C)\n"
        f"find_package(pam_controller {version} REQUIRED)\n"
        "add_executable(app main.c)\n"
        "target_link_libraries(app PRIVATE pam::plant pam::controller)\n"
    )
    app_build = tmp_path / "app-build"
    _run([cmake, "-S", str(app), "-B", str(app_build), f"-DCMAKE_PREFIX_PATH={prefix}"])
    _run([cmake, "--build", str(app_build)])
    _check_example_output(_run([str(app_build / "app")]))
    # the float build's definition travels with the target: the app was built in float too
    flags_file = next(app_build.rglob("flags.make")).read_text()
    assert ("PAM_USE_FLOAT" in flags_file) == (use_float == "ON")
    # a newer major version is not accepted
    major = int(version.split(".")[0])
    (app / "CMakeLists.txt").write_text(
        (app / "CMakeLists.txt").read_text().replace(version, f"{major + 1}.0")
    )
    res = subprocess.run(
        [cmake, "-S", str(app), "-B", str(tmp_path / "b2"), f"-DCMAKE_PREFIX_PATH={prefix}"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode != 0 and "pam_controller" in res.stderr
