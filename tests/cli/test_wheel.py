"""A new user's journey on the installed wheel, from a directory outside the repository.

The journey is the README's: install, ``pamgen data`` (the bundled inputs copied out), gains,
generate, the CMake and Make builds of the example, simulate fig5, fig6, fig5_mismatch and
realistic, robustness with a small ``--n``, identify and reidentify on the copied data, verify on
reidentify's output (without ``--params``), vectors, fmu, analyze.  Also: the wheel has one
import name and every file of the layout's folders, and nothing of tests/, tools/, benchmarks/.

The wheel is built from a copy of the working tree (``pip wheel --no-deps --no-build-isolation``:
offline, ~2 s) and installed with ``--no-deps`` into a fresh virtual environment without pip,
whose only other path is the dev environment's site-packages (a plain ``.pth`` line: the
editable install's finder there is not activated), so ``import pamgen`` can only find the wheel
while the dependencies are the pinned ones.  From an empty temporary directory, with ``HOME``
and the cache pointed at temporary directories (their compiled objects are the test session's:
:func:`tests.support.wheel.fresh_cache_sharing_objects`), the wheel's console script runs
``--version`` and ``--help``, and one interpreter of the new environment runs every subcommand
through the installed ``pamgen.cli.main.main`` (sharing the imports between them).  The test
checks the results, that nothing was written next to the installed package and that ``generate``
reproduces the repository's ``generated/`` byte for byte.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from tests.support.sil_support import GENERATED, ROOT
from tests.support.wheel import (
    SOURCES,
    build_wheel,
    fresh_cache_sharing_objects,
    install_wheel,
    make_venv,
)

pytestmark = pytest.mark.xdist_group("wheel")


def _tree(d: Path, skip_pycache: bool = True) -> dict[str, int]:
    return {
        p.relative_to(d).as_posix(): p.stat().st_size
        for p in d.rglob("*")
        if p.is_file() and not (skip_pycache and "__pycache__" in p.parts)
    }


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_wheel(tmp_path_factory.mktemp("wheel"))


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    env_dir = make_venv(tmp_path_factory.mktemp("venv"))
    install_wheel(env_dir, wheel)
    return env_dir


#: runs every subcommand through the installed ``pamgen.cli.main.main`` in one process (the imports
#: and the symbolic derivation are paid once), prints where pamgen came from and the results
DRIVER = """
import contextlib, io, json, sys
import pamgen
from pamgen.cli.main import main
results = {}
for name, args in json.loads(sys.argv[1]).items():
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    results[name] = [code, out.getvalue(), err.getvalue()]
print(json.dumps({"pamgen_file": pamgen.__file__, "results": results}))
"""


@pytest.fixture(scope="module")
def runs(venv: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Every subcommand from one empty working directory; the console script for two of them."""
    cwd = tmp_path_factory.mktemp("user")
    home = tmp_path_factory.mktemp("home")
    # the compiled objects are the session's (content-addressed: the same compiles); the
    # derivations, kernels and libraries are made afresh in these directories
    cache = fresh_cache_sharing_objects(tmp_path_factory.mktemp("cache") / "pamgen")
    build_dir = fresh_cache_sharing_objects(tmp_path_factory.mktemp("build-dir") / "build")
    site = next((venv / "lib").glob("python*/site-packages"))
    before = _tree(site)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PAMGEN_", "XDG_"))}
    env.update(HOME=str(home), PAMGEN_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1")
    # matplotlib's own font cache: the warm one of this process (not pamgen's to write)
    import matplotlib

    env["MPLCONFIGDIR"] = matplotlib.get_cachedir()
    data = "pamgen-data/data/example_rig"  # the copy `pamgen data` makes
    commands = {
        "data": ["data", "--out", "pamgen-data"],
        "gains": ["gains", "--json"],
        "generate": ["generate", "--out", "gen"],
        "simulate": ["simulate", "fig5", "--out", "sim", "--build-dir", str(build_dir)],
        **{
            f"simulate {sc}": ["simulate", sc, "--seeds", "1", "--out", f"sim-{sc}"]
            for sc in ("fig6", "fig5_mismatch", "realistic")
        },
        "identify": ["identify", data, "--out", "rig.toml"],
        "reidentify": ["reidentify", data, "--out", "reid"],
        "verify": ["verify", "--generated", "reid/generated", "--points", "1000"],
        "vectors": ["vectors", "--generated", "gen", "--out", "vec"],
        "robustness": ["robustness", "fig5", "--n", "2", "--workers", "1", "--out", "rob"],
        "fmu": ["fmu", "--out", "ctrl.fmu"],
        "analyze": ["analyze", "--out", "an"],
        "firmware": ["firmware", "--out", "fw"],
        "generate_fw": ["generate", "--out", "fw/controller"],
    }

    def start(args: list[str]) -> subprocess.Popen[str]:
        return subprocess.Popen(
            args, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    exe = str(venv / "bin" / "pamgen")
    script = {"version": start([exe, "--version"]), "help": start([exe, "--help"])}
    driver = start([str(venv / "bin" / "python"), "-c", DRIVER, json.dumps(commands)])
    out, err = driver.communicate(timeout=600)
    assert driver.returncode == 0, out + err
    report = json.loads(out)
    results = {k: tuple(v) for k, v in report["results"].items()}
    for name, p in script.items():
        o, e = p.communicate(timeout=60)
        results[name] = (p.returncode, o, e)
    return {
        "results": results,
        "pamgen_file": Path(report["pamgen_file"]),
        "cwd": cwd,
        "cache": cache,
        "build_dir": build_dir,
        "home": home,
        "site": site,
        "before": before,
        "after": _tree(site),
    }


def test_wheel_has_one_top_level_name_and_the_package_data(wheel: Path):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        tops = {n.split("/")[0] for n in names}
        dist_info = next(t for t in tops if t.endswith(".dist-info"))
        assert tops == {"pamgen", dist_info}
        assert (
            z.read(f"{dist_info}/entry_points.txt").decode().count("pamgen = pamgen.cli.main:main")
        )
    # every file of every folder of the layout's rule is in the wheel, at pamgen/<folder>/...
    for folder in SOURCES[2:]:
        tracked = subprocess.run(
            ["git", "ls-files", folder], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.split()
        assert tracked, folder
        for f in tracked:
            inside = f if folder == "pamgen" else f"pamgen/{f}"
            assert inside in names, inside
    assert not [n for n in names if n.split("/")[1] in ("tests", "tools", "benchmarks", "docs")]
    assert not [n for n in names if n.startswith(("pamgen/tests", "tests/", "generated/"))]


@pytest.mark.parametrize(
    "name",
    [
        "version",
        "help",
        "data",
        "gains",
        "generate",
        "simulate",
        "simulate fig6",
        "simulate fig5_mismatch",
        "simulate realistic",
        "identify",
        "reidentify",
        "verify",
        "vectors",
        "robustness",
        "fmu",
        "analyze",
        "firmware",
        "generate_fw",
    ],
)
def test_every_subcommand_runs_from_the_wheel(runs, name):
    code, out, err = runs["results"][name]
    assert code == 0, f"pamgen {name}: exit {code}\n{out}\n{err}"
    assert "Traceback" not in err


def test_pamgen_came_from_the_wheel(runs):
    assert runs["pamgen_file"].is_relative_to(runs["site"])


def test_outputs_of_each_subcommand(runs):
    r, cwd = runs["results"], runs["cwd"]
    assert r["version"][1].startswith("pamgen 0.1.0 (generated C API ")
    assert set(json.loads(r["gains"][1])) >= {"K", "V", "H", "obs_phi", "obs_gamma"}
    assert (cwd / "sim" / "fig5.png").is_file() and (cwd / "sim" / "metrics.json").is_file()
    assert json.loads((cwd / "sim" / "metrics.json").read_text())["fault_steps"] == 0
    assert "[valve]" in (cwd / "rig.toml").read_text()
    assert (cwd / "reid" / "summary.md").is_file() and (
        cwd / "reid" / "report" / "area.png"
    ).is_file()
    assert (cwd / "reid" / "generated" / "MANIFEST.json").is_file()
    # nothing else was written into the working directory
    assert json.loads((cwd / "rob" / "summary.json").read_text())
    assert (cwd / "ctrl.fmu").is_file() and (cwd / "an" / "margins.json").is_file()
    assert (cwd / "reid" / "analysis" / "margins.json").is_file()
    for sc in ("fig6", "fig5_mismatch", "realistic"):
        m = json.loads((cwd / f"sim-{sc}" / "metrics.json").read_text())
        assert m["scenario"] == sc and m["fault_steps"] == 0, sc
    # reidentify's output verifies without --params (it names its own parameter file)
    assert "0 failed" in r["verify"][1] and "staleness.regeneration" in r["verify"][1]
    assert (cwd / "vec" / "pam_golden_vectors.h").is_file()
    assert (cwd / "vec" / "pam_golden_runner.c").is_file()
    assert {p.name for p in cwd.iterdir()} == {
        "pamgen-data",
        "gen",
        "sim",
        "sim-fig6",
        "sim-fig5_mismatch",
        "sim-realistic",
        "rig.toml",
        "reid",
        "vec",
        "rob",
        "ctrl.fmu",
        "an",
        "fw",
    }


def test_the_example_builds_with_cmake_and_make_as_the_readme_says(runs, tmp_path):
    """The README's two builds of the generated example, in the user's directory."""
    gen = runs["cwd"] / "gen"
    for tool in ("cmake", "make"):
        if shutil.which(tool) is None:
            if os.environ.get("PAMGEN_REQUIRE_CMAKE") == "1":
                pytest.fail(f"{tool} is required (PAMGEN_REQUIRE_CMAKE=1)")
            pytest.skip(f"{tool} not installed")
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(gen), "-B", str(build)], ["cmake", "--build", str(build)]):
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert res.returncode == 0, res.stdout + res.stderr
    out = subprocess.run([str(build / "pam_example")], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip().endswith("converged"), out.stdout
    proj = tmp_path / "fw"
    proj.mkdir()
    (proj / "Makefile").write_text(
        f"include {gen}/pam_sources.mk\n"
        "CPPFLAGS += $(PAM_CPPFLAGS)\n"
        "example: $(PAM_EXAMPLE_OBJ) $(PAM_CONTROLLER_OBJ) $(PAM_PLANT_OBJ)\n"
        "\t$(CC) $^ -o $@ $(PAM_LDLIBS)\n"
    )
    res = subprocess.run(["make", "-s", "-C", str(proj), "example"], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    out = subprocess.run([str(proj / "example")], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip().endswith("converged"), out.stdout
    assert not list(gen.rglob("*.o"))  # the objects went to build/pam, not into gen/


def test_generate_from_the_wheel_is_byte_identical_to_generated(runs):
    gen = runs["cwd"] / "gen"
    fresh = {p.relative_to(gen).as_posix(): p.read_bytes() for p in gen.rglob("*") if p.is_file()}
    repo = {
        p.relative_to(GENERATED).as_posix(): p.read_bytes()
        for p in GENERATED.rglob("*")
        if p.is_file()
    }
    assert sorted(fresh) == sorted(repo)
    differ = [n for n in repo if fresh[n] != repo[n]]
    assert not differ, f"the wheel generates different {differ} (install paths? versions?)"


def test_caches_go_where_they_are_told_never_into_site_packages(runs):
    assert runs["after"] == runs["before"], "files written into the installed package"
    assert any(runs["build_dir"].rglob("*.so")), "--build-dir was not used by simulate"
    assert any(runs["cache"].rglob("*.so")), "$PAMGEN_CACHE_DIR was not used by reidentify"
    assert not any(runs["home"].rglob("*")), "something was written below $HOME"


def _final_z(text: str) -> float:
    """The firmware summary's final encoder reading (as test_firmware_host: within 10 counts)."""
    m = re.search(r"final_z_meas_m=(\S+)", text)
    assert m, text
    return float(m.group(1))


def test_the_firmware_skeleton_from_the_wheel_builds_host_and_m4f_and_runs_the_move(runs):
    """`pamgen firmware --out fw` and `pamgen generate --out fw/controller` from the wheel,
    outside the repository: the host build runs the example from power-on (start-up, then the
    move) and the Cortex-M4F image runs it on QEMU, as `make pil` does in the repository."""
    from pamgen.firmware_c.tools.fwtools import cross_toolchain_missing

    fw = runs["cwd"] / "fw"
    assert (fw / "controller" / "MANIFEST.json").is_file() and (fw / "FIRMWARE.json").is_file()

    def make(*targets: str) -> str:
        res = subprocess.run(
            ["make", "-s", "-j", "2", "-C", str(fw), *targets],
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert res.returncode == 0, res.stdout + res.stderr
        return res.stdout

    make("host")
    for precision in ("double", "float"):
        res = subprocess.run(
            [str(fw / "build" / f"host-{precision}" / "pamfw"), "--free-run", "--startup"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert res.returncode == 0, res.stdout + res.stderr
        assert f"precision={precision}" in res.stdout and "faults=0" in res.stdout
        assert _final_z(res.stdout) == pytest.approx(0.05, abs=1e-5)  # the move's end, 50 mm
        assert "startup handover_s=" in res.stdout
    missing = cross_toolchain_missing()
    if missing:
        pytest.skip(missing)
    out = make("run-m4")
    assert "port=cortex-m4 precision=float" in out and "faults=0" in out
    assert "startup handover_s=" in out and _final_z(out) == pytest.approx(0.05, abs=1e-5)
