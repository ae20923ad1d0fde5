"""The golden-vector runner of ``pamgen vectors`` (``verify/golden_runner.c.in``) on the host.

This is the one C runner: the same exported files run on the Cortex-M4F under QEMU
(``tests/firmware/test_pil.py``) and on a user's own target.  Here it is built with the host
compiler and the strict flags in both precisions: it passes every record of the reference rig,
and fails exactly the records that are wrong (a wrong expected value, a wrong status word, an
edited constant in the generated code), naming them.  The header itself is read back through
the C compiler to show that it carries every value exactly.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess

import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c
from pamgen.verify.golden import GoldenVectors
from pamgen.verify.vectors_c import parse_runner_output, runner_sources, write_vectors
from tests.support.cli_support import run_pamgen
from tests.support.golden import reference_oracle
from tests.support.sil_support import GENERATED, PRECISIONS

#: one worker: the Python reference is built once
pytestmark = pytest.mark.xdist_group("golden_runner")


@pytest.fixture(scope="module")
def v() -> GoldenVectors:
    """The golden vectors of the reference rig."""
    return reference_oracle().golden


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("golden")


@pytest.fixture(scope="module")
def exported(work):
    """``pamgen vectors`` run once, in-process: the files a user gets."""
    vdir = work / "vectors"
    res = run_pamgen("vectors", "--generated", GENERATED, "--out", vdir)
    assert res.returncode == 0, res.stderr
    return vdir


def _run(vdir, exe, precision, gen=GENERATED):
    """Build the exported runner (hosted main) against ``gen`` and run it."""
    exe = compile_c(
        runner_sources(vdir, gen),
        exe,
        precision,
        shared=False,
        include=[gen, vdir],
        extra=["-DPAM_GOLDEN_HOSTED"],
    )
    return subprocess.run([str(exe)], capture_output=True, text=True, check=False)


def _with(v: GoldenVectors, field: str, index: tuple[int, ...], value: float) -> GoldenVectors:
    """``v`` with one expected value changed."""
    a = np.array(getattr(v, field))
    a[index] = value
    return dataclasses.replace(v, **{field: a})


@pytest.mark.parametrize("precision", PRECISIONS)
def test_golden_runner_passes(v, work, exported, precision):
    res = _run(exported, work / f"runner_{precision}", precision)
    assert res.returncode == 0, res.stdout
    out = parse_runner_output(res.stdout)
    assert out is not None, res.stdout
    # every record: the init, 1500 steps, the non-finite cases and the init cases
    assert (out.passed, out.failed) == (v.n_records, 0), res.stdout
    assert out.precision == precision
    assert res.stdout.splitlines()[-1] == f"{v.n_records} passed, 0 failed"


@pytest.mark.parametrize("precision", PRECISIONS)
def test_golden_runner_detects_a_wrong_vector(v, work, precision):
    bad = _with(v, "steps_out", (700, 0), v.steps_out[700, 0] + 0.5)  # valve voltage +0.5 V
    vdir = work / f"wrong_vector_{precision}"
    write_vectors(bad, vdir)
    res = _run(vdir, vdir / "runner", precision)
    assert res.returncode == 1, res.stdout
    out = parse_runner_output(res.stdout)
    assert (out.passed, out.failed) == (v.n_records - 1, 1), res.stdout
    assert "golden: step 700: valve_V = " in res.stdout


@pytest.mark.parametrize("precision", PRECISIONS)
def test_golden_runner_detects_a_wrong_status_word(v, work, precision):
    """The single-step cases are checked too: a fault case expected without its status bits."""
    k = int(np.flatnonzero(v.case_status != 0)[0])
    bad = _with(v, "case_status", (k,), 0)
    vdir = work / f"wrong_status_{precision}"
    write_vectors(bad, vdir)
    res = _run(vdir, vdir / "runner", precision)
    assert res.returncode == 1, res.stdout
    assert parse_runner_output(res.stdout).failed == 1, res.stdout
    assert f"golden: case {k}: status {v.case_status[k]}, expected 0" in res.stdout


def test_exported_runner_catches_an_edited_gain(v, work):
    vdir = work / "vectors_edit"
    write_vectors(v, vdir, "pam")
    gen = work / "runner_edit"
    shutil.copytree(GENERATED, gen)
    src = gen / "pam_gains.c"
    text = src.read_text()
    m = re.compile(r"(-?\d+\.\d+(?:e[-+]?\d+)?)").search(text, text.index("pam_default_gains"))
    src.write_text(text[: m.start()] + repr(float(m.group(1)) * 1.01) + text[m.end() :])
    res = _run(vdir, work / "runner_edit_exe", "double", gen=gen)
    assert res.returncode == 1
    out = parse_runner_output(res.stdout)
    assert out is not None and out.failed > 0, res.stdout


#: arrays of the header, in the order the dump program prints them
_DOUBLE_ARRAYS = (
    "tol_abs_double",
    "tol_abs_float",
    "steps_valve_tol_float",
    "init_in",
    "init_state",
    "steps_in",
    "steps_out",
    "case_state",
    "case_in",
    "case_out",
    "case_tol_double",
    "case_tol_float",
    "init_case_in",
    "init_case_state",
    "init_case_tol_double",
    "init_case_tol_float",
)
_STATUS_ARRAYS = ("steps_status", "case_status")


def test_header_carries_every_value_exactly(v, work, exported):
    """Compiled and printed in hexadecimal (C's %a), the header gives back the Python values
    bit for bit, NaN and infinities included."""
    lines = ["#include <stdio.h>", '#include "pam_golden_vectors.h"', "int main(void)", "{"]
    lines.append("    size_t i;")
    lines.append('    printf("%a\\n", pam_gv_tol_rel_double);')
    for name in _DOUBLE_ARRAYS:
        arr = f"pam_gv_{name}"
        lines.append(f"    for (i = 0; i < sizeof {arr} / sizeof(double); ++i) {{")
        lines.append(f'        printf("%a\\n", ((const double *){arr})[i]);')
        lines.append("    }")
    for name in _STATUS_ARRAYS:
        lines.append(f"    for (i = 0; i < sizeof pam_gv_{name} / sizeof(unsigned int); ++i) {{")
        lines.append(f'        printf("%u\\n", pam_gv_{name}[i]);')
        lines.append("    }")
    lines += ["    return 0;", "}", ""]
    main = work / "dump.c"
    main.write_text("\n".join(lines))
    exe = compile_c([main], work / "dump", "double", shared=False, include=[exported])
    got = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()

    def flat(name):
        a = np.asarray(getattr(v, name), float)
        if name.startswith("init_case_tol"):  # the header pads the valve column of the inits
            a = np.hstack([np.zeros((len(a), 1)), a])
        return a.ravel()

    want = np.concatenate([[v.tol_rel_double], *(flat(n) for n in _DOUBLE_ARRAYS)])
    n = len(want)
    have = np.array([float.fromhex(x) for x in got[:n]])
    assert len(got) == n + len(v.steps_status) + len(v.case_status)
    assert np.array_equal(have, want, equal_nan=True)
    num = ~np.isnan(want)
    assert np.array_equal(np.signbit(have[num]), np.signbit(want[num]))  # -0.0 stays -0.0
    assert np.isnan(want).sum() > 0 and np.isinf(want).sum() > 0  # the format is exercised
    status = np.array([int(x) for x in got[n:]])
    assert np.array_equal(status, np.concatenate([v.steps_status, v.case_status]))
