"""Processor-in-the-loop on the Cortex-M4F under QEMU (mps2-an386), through
:mod:`pamgen.verify.pil`: the golden vectors of ``pamgen vectors`` and their portable runner on
the emulated target (also as ``pamgen verify --pil``), the fig5 closed loop on the target against
the host, the target build itself, and the target report. Skipped, with the reason, when the
cross toolchain or QEMU is not installed (``make deps-embedded``; ``.ci/run`` installs them)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess

import pytest

from pamgen.codegen.cbuild import STRICT_FLAGS
from pamgen.firmware_c.tools import fwtools
from pamgen.model.parameters import runtime_fields
from pamgen.verify import pil
from pamgen.verify.run import VerifyOptions, verify
from pamgen.verify.staleness import read_generated
from tests.support.golden import reference_oracle
from tests.support.sil_support import GENERATED, ROOT

_MISSING = fwtools.cross_toolchain_missing()
if _MISSING and os.environ.get("PAMGEN_REQUIRE_PIL") == "1":  # .ci/run: PIL is mandatory
    pytest.fail(
        f"PIL required (PAMGEN_REQUIRE_PIL=1) but the Cortex-M4F toolchain/QEMU is {_MISSING}",
        pytrace=False,
    )
if _MISSING:
    pytest.skip(f"PIL skipped: Cortex-M4F toolchain/QEMU {_MISSING}", allow_module_level=True)

M4 = fwtools.M4_DIR
#: one worker: the Python reference, the golden run and the firmware builds are made once
pytestmark = pytest.mark.xdist_group("pil")


@pytest.fixture(scope="module")
def built():
    fwtools.make("firmware-m4", "firmware-host", "firmware-host-ulp")


@pytest.fixture(scope="module")
def vectors():
    """The golden vectors of the reference rig."""
    return reference_oracle().golden


@pytest.fixture(scope="module")
def golden(vectors, tmp_path_factory):
    """The reference rig's golden vectors on the emulated M4F (exported runner, float)."""
    return pil.check_pil(read_generated(GENERATED), vectors, tmp_path_factory.mktemp("pil"))


def _compile_words(target: str) -> list[list[str]]:
    """The words of every ``arm-none-eabi-gcc -c *.c`` line that ``make -n -B target`` prints."""
    res = subprocess.run(
        ["make", "-n", "-B", "-C", str(ROOT), target], capture_output=True, text=True, check=True
    )
    return [
        ln.split()
        for ln in res.stdout.splitlines()
        if ln.startswith("arm-none-eabi-gcc")
        and " -c " in ln
        and ln.split(" -c ")[1].split()[0].endswith(".c")
    ]


def _float_hard_fp(elf, roots):
    """Assert the hard-float ABI and no double soft-float reachable from ``roots``."""
    attrs = fwtools.tool_output("arm-none-eabi-readelf", "-A", str(elf))
    assert "Tag_ABI_VFP_args: VFP registers" in attrs
    funcs, symbols = fwtools.read_elf(elf)
    step, _ = fwtools.closure(funcs, symbols, roots)
    soft = [f for f in step if f.startswith(("__aeabi_d", "__aeabi_f2d", "__adddf", "__muldf"))]
    assert not soft, f"double-precision soft-float in the step: {soft}"
    return funcs, step


def test_target_build_is_strict_single_precision_hard_float(built):
    compiles = _compile_words("firmware-m4")
    assert len(compiles) >= 10
    for words in compiles:
        ln = " ".join(words)
        assert all(f in words for f in STRICT_FLAGS), ln
        assert {
            "-DPAM_USE_FLOAT",
            "-mcpu=cortex-m4",
            "-mthumb",
            "-mfpu=fpv4-sp-d16",
            "-mfloat-abi=hard",
        } <= set(words), ln
    funcs, _ = _float_hard_fp(M4 / "pil.elf", ("pam_ctrl_step", "pam_traj_eval"))
    # the kernels inlined into the step (PAM_FLATTEN): its own code does the FPU's work
    mnems = {m for _, m, _ in funcs["pam_ctrl_step"].insns}
    assert {"vmul.f32", "vadd.f32", "vdiv.f32"} <= mnems


def test_golden_vectors_pass_on_the_cortex_m4f(vectors, golden):
    """Every record (init, 1500 steps, the non-finite cases, the init cases) in float."""
    p, n = golden.properties, vectors.n_records
    assert golden.status == "PASS" and p["qemu_exit"] == 0, golden.details
    assert (p["records_passed"], p["records_failed"]) == (n, 0), golden.details
    assert golden.message == f"Cortex-M4F (QEMU mps2-an386, float, hard FP): {n} passed, 0 failed"
    assert "golden precision: float" in golden.details


def test_golden_image_is_the_firmware_build(golden):
    """The runner is compiled with the flags of ``make firmware-m4``, in float, hard FP, and the
    step it checks reaches no double-precision soft-float."""
    python_flags = {*STRICT_FLAGS, *fwtools.M4_CODEGEN, *fwtools.M4_ARCH, "-DPAM_USE_FLOAT"}
    for words in _compile_words("firmware-m4"):
        assert python_flags <= set(words), " ".join(words)
    _, step = _float_hard_fp(golden.properties["image"], ("pam_ctrl_step", "pam_ctrl_init"))
    assert "pam_kernel_ctrl_init" in step  # init calls its kernel
    # the step calls none of its kernels: they are inlined (PAM_FLATTEN, pam_types.h)
    _, alone = _float_hard_fp(golden.properties["image"], ("pam_ctrl_step",))
    assert alone[0] == "pam_ctrl_step" and not [f for f in alone if f.startswith("pam_kernel_")]


def test_golden_runner_on_the_target_detects_a_wrong_vector(vectors, tmp_path):
    out = vectors.steps_out.copy()
    out[700, 0] += 0.5  # the expected valve voltage of step 700 off by 0.5 V
    bad = dataclasses.replace(vectors, steps_out=out)
    res = pil.check_pil(read_generated(GENERATED), bad, tmp_path)
    p = res.properties
    assert res.status == "FAIL" and p["qemu_exit"] == 1, res.details
    assert (p["records_passed"], p["records_failed"]) == (vectors.n_records - 1, 1)
    assert "golden: step 700: valve_V" in res.details


def test_pamgen_verify_pil_runs_the_same_check(golden, tmp_path):
    """``pamgen verify --pil`` (run.verify) gives the verdict and figures of ``make pil``."""
    oracle = reference_oracle()
    opts = VerifyOptions(GENERATED, pil=True, sil=False, staleness=False, oracle=oracle)
    opts.build_dir = tmp_path
    (res,) = verify(opts, report=lambda r: None)
    assert (res.name, res.status, res.message) == ("pil.m4f.golden", "PASS", golden.message)
    image = str(tmp_path / "pil" / "golden_m4f.elf")
    assert res.properties == {**golden.properties, "image": image}


def test_closed_loop_on_the_target_matches_the_host(built):
    target = fwtools.run_target("--csv")
    host = fwtools.run_host("float", "--free-run", "--csv")
    assert target.returncode == 0, target.text[-2000:]
    assert target.banner == {"port": "cortex-m4", "precision": "float", "mode": "real-time"}
    s = target.summary
    assert s["ticks"] == 6000 and s["faults"] == 0 and s["overruns"] == 0
    assert 0 < s["max_busy_us"] < 1000.0  # SysTick tick incl. the simulated rig
    d = pil.compare(host, target)
    assert not pil.violations(d), d
    print("PIL target vs host: " + pil.fmt_diff(d))


def test_target_counts_an_injected_overrun(built):
    run = fwtools.run_target("--ticks", "200", "--inject-overrun", "50")
    assert run.returncode == 0, run.text
    assert run.summary["ticks"] == 200
    assert run.summary["overruns"] == 1


@pytest.fixture(scope="module")
def report(built):
    """``make target-report`` on the first 1500 samples of fig5 and 300 planner cases per drawn
    class (plus the corners), to keep the test short (the report itself measures all of them):
    its printed text and its JSON."""
    res = subprocess.run(
        [
            "make",
            "-s",
            "-C",
            str(ROOT),
            "target-report",
            "REPORT_ARGS=--ticks 1500 --plan-cases 300",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout, json.loads((fwtools.FW_BUILD / "target_report.json").read_text())


def test_target_report_runs_and_its_figures_are_sane(report):
    text, r = report
    for heading in (
        "Flash / RAM",
        "Worst-case stack",
        "Executed instructions per pam_ctrl_step",
        "Every path of pam_ctrl_step",
        "Planner",
        "CPU load at 1000 Hz on a 168 MHz",
    ):
        assert heading in text
    f, st, ins, ld = r["flash"], r["stack"]["pam_ctrl_step"], r["instructions"], r["load"]
    assert 1000 < f["step_total"] < 64 * 1024
    # the step's data in flash: the default instances it is passed, no valve table (the
    # inverse is computed, model.valve_inverse); the parameters one float each
    assert set(f["step_table_objects"]) == {"pam_default_params", "pam_default_gains"}
    assert f["step_table_objects"]["pam_default_params"] == 4 * len(runtime_fields())
    assert f["step_tables"] == sum(f["step_table_objects"].values())
    assert r["ram"]["controller_static_data_bss"] == 0
    assert 0 < st["total"] < 4096 and not st["unbounded"] and not st["unknown"]
    assert st["path"][0][0] == "pam_ctrl_step"
    assert ins["samples"] == 1500
    assert 100 < ins["min"] <= ins["median"] <= ins["max"] < 10000
    exact, systick = ins["validation"]["exact"], ins["validation"]["systick"]
    assert exact and all(
        abs(e - s) <= ins["resolution"] + 1e-9 for e, s in zip(exact, systick, strict=True)
    )
    assert ins["soft_double_calls"] == []
    assert 0 < ld["instr_median"] <= ld["instr_max"] < ld["cycles_worst_low"]
    assert ld["cycles_worst_low"] < ld["cycles_worst_high"] < 0.5


def test_target_report_forces_every_path(report):
    """Every kind of path is forced, each path's SysTick worst equals its exec-trace count,
    its cycles lie above its instructions, and the painted stack stays within the static."""
    p = report[1]
    paths, static = p["paths"], p["stack"]["pam_ctrl_step"]["total"]
    kinds = {e["category"] for e in paths["paths"]}
    assert {"normal", "first sample", "fault", "re-initialisation", "range return",
            "implausible sample", "pressure fault stop", "encoder fault stop", "frozen encoder",
            "hold", "not started", "pressure fault bridged"} <= kinds  # fmt: skip
    assert paths["unforced_bits"] == []
    for e in paths["paths"]:
        assert abs(e["max"] - e["exact"]) <= paths["resolution"] + 1e-9, e["path"]
        c = e["cycles"]
        assert c["instructions"] == e["exact"] < c["min"] < c["max"] < 3 * c["instructions"]
        assert 0 < e["stack_painted_max"] <= static
    assert paths["worst"]["instructions"] == max(e["max"] for e in paths["paths"])
    assert p["instructions"]["every_path_max"] >= paths["worst"]["instructions"]


def test_target_report_bounds_the_planner(report):
    """The measured worst replan is its exec-trace count and below the static bound; the
    target's float plans are finite and valid exactly where the double planner's are."""
    pl = report[1]["replan"]
    assert pl["cases"] == 3 * 300 + 648
    assert abs(pl["worst"]["exact"] - pl["max"]) <= 1.0
    assert pl["median"] <= pl["max"] <= pl["static_bound"]
    assert pl["float_plans_finite"] == pl["cases"] and pl["valid_disagree"] == 0
    assert pl["worst"]["cycles"]["min"] > pl["worst"]["exact"]
