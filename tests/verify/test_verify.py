"""``pamgen verify`` on a copy of generated/ (issue 17).

The Python reference (:class:`pamgen.verify.golden.Oracle`) is built once per module; the
kernel checks run on 300 seeded points each here (10 000 in ``pamgen verify``).  The files of
``pamgen vectors`` and their runner are tested in ``test_golden_runner.py`` (host) and
``tests/firmware/test_pil.py`` (``--pil``: the Cortex-M4F under QEMU).
"""

from __future__ import annotations

import contextlib
import hashlib
import re
import shlex
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from pamgen.model import signals as sg
from pamgen.verify import steps
from pamgen.verify.golden import Oracle
from pamgen.verify.kernels import KERNEL_CHECKS
from pamgen.verify.report import VerifyInputError, write_junit
from pamgen.verify.run import VerifyOptions, verify
from pamgen.verify.staleness import check_staleness, read_generated
from pamgen.verify.static import cppcheck_exe
from pamgen.verify.toolchain import (
    build_sil,
    resolve_toolchain,
    subnormals_work,
    value_changing_flags,
)
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import GENERATED, PARAMS_FILE, reference_params

pytestmark = pytest.mark.xdist_group("verify_oracle")


@pytest.fixture(scope="module")
def oracle():
    return Oracle(reference_params())


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("verify")


def _copy(work, name):
    dst = work / name
    shutil.copytree(GENERATED, dst)
    return dst


def _edit_default_gain(path):
    """Change the first constant of the baked default gains by 1 % (a hand edit)."""
    src = path / "pam_gains.c"
    text = src.read_text()
    start = text.index("pam_default_gains")
    m = re.compile(r"(-?\d+\.\d+(?:e[-+]?\d+)?)").search(text, start)
    new = repr(float(m.group(1)) * 1.01)
    src.write_text(text[: m.start()] + new + text[m.end() :])
    return m.group(1), new


@pytest.fixture(scope="module")
def clean_run(oracle, work):
    gen = _copy(work, "clean")
    opts = VerifyOptions(generated=gen, points=300, oracle=oracle, build_dir=work / "build")
    return verify(opts, report=lambda r: None)


def test_clean_copy_passes(clean_run):
    bad = [f"{r.name}: {r.message}" for r in clean_run if r.status != "PASS"]
    assert not bad, bad
    names = {r.name for r in clean_run}
    for precision in ("double", "float"):
        for fn in KERNEL_CHECKS:
            assert f"sil.{precision}.{fn.__name__.removeprefix('check_')}" in names
        for check in ("build", "step_trajectory", "step_nonfinite"):
            assert f"sil.{precision}.{check}" in names
        assert f"closed_loop.{precision}" in names
    assert "staleness.regeneration" in names
    # double C is the reference's arithmetic: the trajectory agrees to rounding, and the
    # non-finite cases really drive the fault/reset paths
    traj = next(r for r in clean_run if r.name == "sil.double.step_trajectory")
    assert traj.properties["samples"] == 1500
    assert traj.properties["steps.max_err_over_tol"] <= 1.0
    nonfinite = next(r for r in clean_run if r.name == "sil.double.step_nonfinite")
    assert nonfinite.properties["fault_cases"] > 10
    assert nonfinite.properties["state_reset_cases"] >= len(sg.CONTROLLER_STATE)


def test_junit_file_parses(clean_run, work):
    path = write_junit(clean_run, work / "junit.xml")
    root = ET.parse(path).getroot()
    cases = root.findall("./testsuite/testcase")
    assert len(cases) == len(clean_run) == int(root.get("tests"))
    assert root.get("failures") == "0"
    by_name = {f"{c.get('classname')}.{c.get('name')}": c for c in cases}
    upd = by_name["pamgen.verify.sil.float.ctrl_update"]
    props = {p.get("name"): p.get("value") for p in upd.findall("./properties/property")}
    assert float(props["outputs.max_err_over_tol"]) <= 1.0
    assert int(props["outputs.points"]) > 0
    assert "outputs.max_abs_err" in upd.find("system-out").text


def test_hand_edited_constant_is_caught(work):
    gen = _copy(work, "edited")
    old, new = _edit_default_gain(gen)
    junit = work / "edited.xml"
    res = run_pamgen("verify", "--generated", gen, "--no-sil", "--junit", junit)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "pam_gains.c: differs from the regeneration" in res.stdout
    assert "pamgen generate --params" in res.stdout
    fail = ET.parse(junit).getroot().find("./testsuite/testcase/failure")
    assert "-" in fail.text and new in fail.text and old in fail.text  # the diff
    # the hint is a command that works: an edited file needs --force
    cmd = shlex.split(res.stdout.split("regenerate with: ")[1].splitlines()[0].split("  [")[0])
    assert cmd[0] == "pamgen" and "--force" in cmd
    assert run_pamgen(*cmd[1:], "-q").returncode == 0
    assert run_pamgen("verify", "--generated", gen, "--no-sil").returncode == 0


def test_a_failure_under_value_changing_flags_names_them(work):
    res = run_pamgen(
        "verify",
        "--generated",
        _copy(work, "fastmath-cli"),
        "--precision",
        "double",
        "--points",
        "50",
        "--cflags",
        "-std=c99 -O2 -ffast-math",
    )
    assert res.returncode == 1, res.stdout + res.stderr
    failed = [ln for ln in res.stdout.splitlines() if ln.startswith("FAIL")]
    assert failed and all("likely cause: -ffast-math" in ln for ln in failed), failed
    flags = ["-O2", "-ffp-contract=fast", "-fsingle-precision-constant", "-Wall", "-Ofast"]
    assert value_changing_flags(flags) == flags[1:3] + ["-Ofast"]


def test_parameter_file_changed_is_stale(work):
    gen = read_generated(_copy(work, "stale"))
    params = work / "rig.toml"
    text = PARAMS_FILE.read_text()
    m = re.search(r"^mass_kg\s*=\s*([0-9.]+)", text, re.M)
    params.write_text(text[: m.start(1)] + repr(float(m.group(1)) - 1.0) + text[m.end(1) :])
    assert gen.manifest["params_sha256"] == hashlib.sha256(PARAMS_FILE.read_bytes()).hexdigest()
    res = check_staleness(gen, params)
    assert not res.passed
    assert "the parameter file changed since the code was generated" in res.message
    assert "pam_params.c: differs" in res.details  # the baked mass differs too
    assert res.properties["files_differing"] >= 1


def test_fast_math_build_is_caught(oracle, work):
    """-ffast-math (finite-math-only) folds NaN tests away: the non-finite golden vectors catch
    it. Evidence: cases where the Python reference raises a fault bit and the fast-math C does
    not, every one of them a NaN input or state."""
    tc = resolve_toolchain(None, "-std=c99 -O2 -ffast-math")
    cc = build_sil(tc, GENERATED, work / "fastmath", "double", "pam")
    v = oracle.golden
    got = steps.c_run_golden(cc, v, oracle.prm, oracle.gains)
    res = steps.check_golden_nonfinite(cc, v, "double", got)
    assert not res.passed
    py_fault = (v.case_status & sg.FAULT_MASK) != 0
    c_fault = (got["case_status"].astype(int) & sg.FAULT_MASK) != 0
    missed = np.flatnonzero(py_fault & ~c_fault)
    assert missed.size > 0
    assert all("nan" in v.what[k].lower() for k in missed), [v.what[k] for k in missed]
    assert "status C" in res.details and "= nan" in res.details
    # the library did not switch this process to flush-to-zero (crtfastmath.o not linked)
    assert subnormals_work()


def test_bad_input_exit_2(work):
    res = run_pamgen("verify", "--generated", work / "does-not-exist")
    assert res.returncode == 2 and "not a directory" in res.stderr + res.stdout
    if shutil.which("arm-none-eabi-gcc"):
        with pytest.raises(VerifyInputError, match="cross compiler.*--pil"):
            resolve_toolchain("arm-none-eabi-gcc", None)


def test_staleness_does_not_depend_on_paths(work):
    """The same parameter file elsewhere, checked from another working directory: identical."""
    gen = read_generated(_copy(work, "moved"))
    other = work / "elsewhere" / "my_rig.toml"
    other.parent.mkdir()
    shutil.copy(PARAMS_FILE, other)
    with contextlib.chdir(other.parent):
        res = check_staleness(gen, other)
    assert res.passed, res.details
    assert res.properties["files_compared"] == len(gen.manifest["files"])


@pytest.mark.skipif(
    cppcheck_exe() is None, reason="cppcheck not installed (the dev extra installs cppcheck-py)"
)
def test_static_check_fails_on_unlisted_findings_only(work):
    """A file with two known MISRA C:2012 violations (7.1 octal constant, 15.1 goto): both are
    found; unlisted they fail the check, listed (rule, where, reason) they pass."""
    from pamgen.verify.static import addon_rules, check_static

    src = work / "misra_probe.c"
    src.write_text(
        "int pam_probe(int a);\n"
        "int pam_probe(int a)\n{\n    int x = 010;\n    if (a > 0) {\n        goto out;\n    }\n"
        "    x = x + a;\nout:\n    return x;\n}\n"
    )
    files = [(src, "generated/misra_probe.c")]
    none = work / "none.md"
    none.write_text("# no deviations\n")
    res = check_static(work, none, build_dir=work / "cpp", files=files)
    assert res[0].name == "static.cppcheck" and "Cppcheck" in res[0].message
    assert {"7.1", "15.1"} <= set(addon_rules())
    group = res[1]
    # cppcheck >= 2.11 also finds 8.7 (external linkage, one translation unit)
    assert not group.passed and group.properties["unlisted"] == group.properties["findings"]
    assert "misra-c2012-7.1" in group.details and "misra-c2012-15.1" in group.details
    assert set(re.findall(r"misra-c2012-(\d+\.\d+)", group.details)) <= {"7.1", "8.7", "15.1"}
    listed = work / "listed.md"
    listed.write_text(
        "| rule | where | reason |\n|---|---|---|\n"
        "| 7.1 | generated/misra_probe.c | probe |\n| 15.1 | generated/misra_* | probe |\n"
        "| 8.7 | generated/misra_probe.c | probe |\n"
    )
    res = check_static(work, listed, build_dir=work / "cpp2", files=files)
    assert res[1].passed, res[1].details
    assert (
        res[1].properties["deviated"]
        == res[1].properties["findings"]
        == group.properties["findings"]
    )
