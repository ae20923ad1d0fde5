"""Any parameter file gives exit 0 with a usable result, or exit 2 with a message (issue 13).

The property is checked on hostile files: the named catalogue of ``tests/support/hostile_params.py``
(the file-level attacks, the cases of issue 13, wrong types, every real field through extreme
values, edge files inside the documented ranges) and hypothesis' random files (mutations of the
reference rig, values drawn inside the ranges of several fields at once, truncations, byte
flips, deep nesting).  ``pamgen gains --json`` runs in-process (``tests/support/hostile_check.py``):

* exit 2: stderr has ``error:`` and ``- key: rule`` lines, no traceback;
* exit 0: valid JSON (no NaN/Infinity), every gain finite; for a sample also ``generate``
  (exit 0, or exit 2 naming the margin bound the design's loop breaks), both precisions
  compiled with the strict flags and a closed-loop hold on the truth plant.

A FIFO and ``/dev/zero`` run in a subprocess with a timeout and a memory limit, so that a
regression hangs or exhausts nothing but that child.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.support.hostile_check import check_generation, classify, margin_refusal, run_cli
from tests.support.hostile_params import (
    edge_cases,
    file_cases,
    hostile_files,
    issue_cases,
    sweep_cases,
    type_cases,
)
from tests.support.sil_support import ROOT

#: cases that must not run in this process (a hang or a runaway read if the guard regressed)
ISOLATED = ("fifo", "dev-zero")
#: edge files whose generated code is compiled and run in both precisions
COMPILED_EDGES = (
    "poles-fast-ok",
    "load.mass_kg=edge:0.01",
    "valve.area_gain_m2_per_V=edge:1e-09",
    "controller.sample_period_s=edge:1e-05",
)


def outcome(path: Path) -> tuple[str, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return classify(run_cli(["gains", "--json", "--params", str(path)], timeout=60.0))


def assert_property(kind: str, why: str, label: str) -> None:
    assert kind in ("clean", "usable"), f"{label}: {kind}: {why}"


NAMED = [c for c in file_cases() + issue_cases() if c.id not in ISOLATED]


@pytest.mark.parametrize("case", NAMED, ids=[c.id for c in NAMED])
def test_named_case(case, tmp_path):
    kind, why = outcome(case.make(tmp_path))
    assert_property(kind, why, case.id)
    if case.group == "issue":  # every finding of the issue is now a clear error
        assert kind == "clean", why


def test_issue_cases_name_the_field(tmp_path):
    """The messages name the offending key and its rule (a few cases of the issue)."""
    expect = {
        "area-c5-5e-324": "muscle.area_coeffs: must be 0 or a normal single-precision number",
        "volume-all-1e308": "muscle.volume_coeffs: V(z) must be plausible",
        "mass-5e-324": "load.mass_kg: must be plausible",
        "observer-pole-2e6": "controller.observer_poles_per_s: every pole must satisfy |pole| * Ts",
        "sample-period-1e-300": "controller.sample_period_s: must be plausible",
        "coulomb-1e300": "load.coulomb_friction_N: must be plausible",
        "zero-shift-1e-300": "valve.zero_shift_V: must be 0 or a normal single-precision",
    }
    cases = {c.id: c for c in issue_cases()}
    for cid, text in expect.items():
        d = tmp_path / cid
        d.mkdir()
        res = run_cli(["gains", "--json", "--params", str(cases[cid].make(d))])
        assert res.code == 2 and f"  - {text}" in res.stderr, (cid, res.stderr)


@pytest.mark.parametrize("cid", ISOLATED)
def test_non_regular_file_in_a_subprocess(tmp_path, cid):
    case = next(c for c in file_cases() if c.id == cid)
    path = case.make(tmp_path)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    res = subprocess.run(
        [sys.executable, "-m", "pamgen.cli.main", "gains", "--params", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        preexec_fn=limit,
        check=False,
    )
    assert res.returncode == 2, res.stderr
    assert "<file>: cannot be read: is a" in res.stderr and "not a regular file" in res.stderr


CATALOGUE = sweep_cases() + type_cases() + edge_cases() + issue_cases()


@settings(
    max_examples=45,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    st.one_of(
        st.sampled_from(CATALOGUE).map(lambda c: (c.id, c.make)),
        hostile_files().map(lambda t: (t[0], t[1])),
    )
)
def test_any_file_is_usable_or_a_clear_error(item):
    label, content = item
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        if callable(content):
            path = content(d)
        else:
            path = d / "rig.toml"
            path.write_bytes(content)
        kind, why = outcome(path)
        assert_property(kind, why, label)
        if kind == "usable" and _generate_budget():  # generate succeeds for a sample
            res = run_cli(["generate", "--params", str(path), "--out", str(d / "gen")])
            # or refuses a design whose loop breaks a margin bound, cleanly (issue 27)
            ok = res.code == 0 or margin_refusal(res)
            assert ok and not res.exception, (label, res.stderr, res.exception)


_GENERATED = {"n": 0}


def _generate_budget(limit: int = 4) -> bool:
    _GENERATED["n"] += 1
    return _GENERATED["n"] <= limit


@pytest.mark.parametrize("cid", COMPILED_EDGES)
def test_edge_file_generates_and_compiles_in_both_precisions(tmp_path, cid):
    case = next(c for c in edge_cases() if c.id == cid)
    path = case.make(tmp_path)
    kind, why = outcome(path)
    assert kind == "usable", why
    kind, why = check_generation(path, tmp_path)
    assert kind == "usable", why
