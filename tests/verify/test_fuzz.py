"""Fuzzing in the project (issue 13): sanitizer stress and libFuzzer runs of the generated C.

* ``firmware_c/test/fuzz_driver.c`` built with ASan + UBSan (``-fno-sanitize-recover``) in
  double and float: 1,000,000 controller steps per precision (600,000 in a closed loop with the
  generated truth plant and glitches, 400,000 on hostile inputs), 100,000 random parameter sets
  through ``pam_gains_compute`` and 100,000 random plans (``pam_traj_plan`` and
  ``pam_traj_replan``).  Seeded: the same inputs every run.
* ``firmware_c/test/fuzz_target.c`` as a libFuzzer target (clang), a fixed number of
  executions (``-runs``) from a fixed seed, both precisions.
* mutants (``-DFZ_MUTANT``) that break the code under test on purpose show that every check
  can fail.

The invariants are listed in ``firmware_c/test/fuzz_common.h``.  With ``PAMGEN_REQUIRE_FUZZ=1``
(``.ci/run``) a missing clang or libFuzzer fails instead of skipping.  Figures (steps,
executions, time, findings) are printed; run with ``-s`` to see them.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from pamgen.codegen.cbuild import STRICT_FLAGS
from pamgen.codegen.objcache import CompileError, cached_object
from pamgen.core.resources import firmware_dir
from tests.support.sil_support import GENERATED, PRECISIONS

TEST_C = firmware_dir() / "test"
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
ENV = {
    **os.environ,
    "ASAN_OPTIONS": "abort_on_error=1:detect_leaks=1",
    "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
}
#: libFuzzer's link flags, and those of the generated objects both fuzz builds link (the
#: stress driver too, where the compiler has libFuzzer: one sanitizer build of the generated
#: sources per precision instead of two; the coverage hooks change no value)
FUZZ_LINK = ("-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all")
FUZZ_LIB = (
    "-fsanitize=fuzzer-no-link,address,undefined",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
)
#: counts of the stress driver, per precision: closed-loop steps, random steps, gain sets, plans
STRESS = (600_000, 400_000, 100_000, 100_000)
#: libFuzzer executions per precision
FUZZ_RUNS = 100_000
REQUIRE = os.environ.get("PAMGEN_REQUIRE_FUZZ") == "1"


def _need(what: str) -> None:
    if REQUIRE:
        pytest.fail(f"{what} (PAMGEN_REQUIRE_FUZZ=1)")
    pytest.skip(what)


@functools.cache
def links_with(cc: str, flags: tuple[str, ...]) -> bool:
    """Whether ``cc`` compiles and links a program with ``flags`` (its runtime is installed).

    clang without its compiler-rt package (Debian: libclang-rt-14-dev) compiles with
    ``-fsanitize=...`` but cannot link: the probe finds that before a test depends on it.
    """
    if not shutil.which(cc):
        return False
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "probe.c"
        fuzzer = any("fuzzer" in f for f in flags)  # libFuzzer brings main(): a target instead
        src.write_text(
            "#include <stddef.h>\n#include <stdint.h>\n"
            "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { return (int)(n + !d) * 0; }\n"
            if fuzzer
            else "int main(void) { return 0; }\n"
        )
        res = subprocess.run(
            [cc, *flags, str(src), "-o", str(Path(d) / "probe")],
            capture_output=True,
            text=True,
            check=False,
        )
        return res.returncode == 0


def _compiler(
    flags: tuple[str, ...] = SANITIZE,
    candidates: tuple[str, ...] = ("clang", "clang-14", "gcc", "cc"),
) -> str:
    """The first compiler that links with ``flags``; skip (or fail, PAMGEN_REQUIRE_FUZZ) if none."""
    for cc in candidates:
        if links_with(cc, flags):
            return cc
    found = [cc for cc in candidates if shutil.which(cc)]
    _need(
        f"no C compiler links with {' '.join(flags)} (found {', '.join(found) or 'none'}; "
        "clang needs its runtime: Debian's libclang-rt-14-dev)"
    )
    raise AssertionError  # unreachable


def _build(
    out: Path,
    main: str,
    precision: str,
    flags: tuple[str, ...],
    cc: str,
    lib_flags: tuple[str, ...] | None = None,
) -> Path:
    """Link ``main`` with the generated sources; those go through the object cache.

    ``lib_flags`` are the flags of the generated objects (default: ``flags``); the driver is
    compiled with ``flags`` (a mutant's ``-D`` changes only the driver).
    """
    prec = ("-DPAM_USE_FLOAT",) if precision == "float" else ()
    common = (*STRICT_FLAGS, "-O1", "-g", *prec)
    try:
        objs = [
            cached_object(cc, (*common, *(flags if lib_flags is None else lib_flags)), src)
            for src in sorted(GENERATED.glob("*.c"))
        ]
    except CompileError as exc:
        if "-fsanitize=fuzzer" in " ".join(flags):
            _need(f"libFuzzer build failed: {str(exc)[-300:]}")
        raise
    cmd = [
        cc,
        *common,
        *flags,
        f"-I{GENERATED}",
        f"-I{TEST_C}",
        str(TEST_C / main),
        *map(str, objs),
        "-o",
        str(out),
        "-lm",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0 and "-fsanitize=fuzzer" in " ".join(flags):
        _need(f"libFuzzer build failed: {res.stderr[-300:]}")
    assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stderr}"
    return out


def _figures(stdout: str) -> dict[str, int]:
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", stdout)}


@pytest.mark.parametrize("precision", PRECISIONS)
def test_sanitizer_stress(tmp_path, precision):
    cc = _compiler()
    lib = FUZZ_LIB if links_with(cc, FUZZ_LINK) else SANITIZE
    exe = _build(tmp_path / f"fuzz_{precision}", "fuzz_driver.c", precision, SANITIZE, cc, lib)
    t0 = time.perf_counter()
    res = subprocess.run(
        [str(exe), "20260513", *map(str, STRESS)],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=120,
        check=False,
    )
    wall = time.perf_counter() - t0
    print(f"\nsanitizer stress ({precision}, {wall:.1f} s): {res.stdout.strip()}")
    assert "runtime error" not in res.stderr and "AddressSanitizer" not in res.stderr, res.stderr
    assert res.returncode == 0, res.stdout + res.stderr[-3000:]
    fig = _figures(res.stdout)
    assert fig["steps"] >= 1_000_000
    assert fig["violations"] == 0
    assert fig["gain_sets"] == STRESS[2] and 0 < fig["gains_bad"] < fig["gain_sets"]
    assert 0 < fig["faults"] < fig["steps"]  # both regimes were exercised
    assert 0 < fig["plans_valid"] < fig["plans"]


@pytest.mark.parametrize("precision", PRECISIONS)
def test_libfuzzer(tmp_path, precision):
    cc = _compiler(FUZZ_LINK, ("clang", "clang-14"))
    exe = _build(
        tmp_path / f"libfuzzer_{precision}", "fuzz_target.c", precision, FUZZ_LINK, cc, FUZZ_LIB
    )
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    t0 = time.perf_counter()
    res = subprocess.run(
        [
            str(exe),
            f"-runs={FUZZ_RUNS}",
            "-seed=1",
            "-max_len=512",
            "-print_final_stats=1",
            str(corpus),
        ],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=tmp_path,
        timeout=180,
        check=False,
    )
    wall = time.perf_counter() - t0
    done = re.search(r"Done (\d+) runs", res.stderr)
    cov = re.findall(r"cov: (\d+) ft: (\d+)", res.stderr)
    print(
        f"\nlibFuzzer ({precision}, {wall:.1f} s): {done.group(0) if done else '?'}, "
        f"corpus {len(list(corpus.iterdir()))} inputs, coverage (cov, ft) {cov[-1] if cov else '?'}"
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert done and int(done.group(1)) == FUZZ_RUNS
    assert not list(tmp_path.glob("crash-*")) and not list(tmp_path.glob("leak-*"))


@pytest.mark.parametrize(
    "mutant,check",
    [(1, "I1"), (2, "I3"), (3, "I4"), (4, "I6"), (5, "I7"), (6, "I8")],
    ids=["valve", "bit", "state", "gains", "plan", "diag"],
)
def test_every_check_can_fail(tmp_path, mutant, check):
    cc = _compiler(())
    exe = _build(tmp_path / "mutant", "fuzz_driver.c", "double", (f"-DFZ_MUTANT={mutant}",), cc, ())
    res = subprocess.run(
        [str(exe), "5", "20000", "20000", "2000", "2000"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 1, res.stdout
    assert _figures(res.stdout)[check] > 0, res.stdout


def test_a_compiler_without_its_sanitizer_runtime_is_passed_over(tmp_path, monkeypatch):
    """clang without libclang-rt compiles -fsanitize=... but cannot link: skip it, never fail."""
    fake = tmp_path / "clang-no-rt"
    fake.write_text(
        '#!/bin/sh\ncase "$*" in *-fsanitize*-o*) echo "cannot find libclang_rt.asan" >&2;'
        ' exit 1;; esac\nexec gcc "$@"\n'
    )
    fake.chmod(0o755)
    assert not links_with(str(fake), SANITIZE)
    assert links_with(str(fake), ())  # a plain program links
    if links_with("gcc", SANITIZE):
        assert _compiler(SANITIZE, (str(fake), "gcc")) == "gcc"
    monkeypatch.setattr(__import__(__name__), "REQUIRE", False)
    with pytest.raises(pytest.skip.Exception, match="libclang-rt"):
        _compiler(SANITIZE, (str(fake),))
