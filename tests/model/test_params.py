"""Parameter-file validation through the ``pamgen`` command line.

Every bad file of :mod:`tests.support.param_cases` is run through ``pamgen gains --params FILE``
(in-process, :func:`tests.support.cli_support.run_pamgen`: the same ``pamgen.cli.main.main`` as the
console script, without an interpreter start-up per case); the test asserts exit code 2 and that
stderr names the offending key and the rule.  A questionable file exits 0 with its warning.
"""

from __future__ import annotations

import copy
import functools
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

from pamgen.model.param_io import load_params
from tests.support.cli_support import CliResult, run_pamgen
from tests.support.hostile_params import REFERENCE, reference_data, toml_dumps
from tests.support.param_cases import (
    CASES,
    MULTI,
    MULTI_MUTATION,
    WARN_CASES,
    Case,
    Mutation,
    WarnCase,
)

REPO = Path(__file__).resolve().parents[2]
EXIT_INVALID = 2


def test_toml_writer_round_trips_the_reference():
    data = reference_data()
    assert tomllib.loads(toml_dumps(data)) == data


def write_case(case: Case, tmp: Path) -> Path:
    if case.path == "missing":
        return tmp / "no-such-file.toml"
    if case.path == "directory":
        (tmp / "a-directory.toml").mkdir()
        return tmp / "a-directory.toml"
    f = tmp / "rig.toml"
    if case.mutate is not None:
        data = copy.deepcopy(reference_data())
        case.mutate(data)
        f.write_text(toml_dumps(data), encoding="utf-8")
    elif isinstance(case.text, bytes):
        f.write_bytes(case.text)
    else:
        f.write_text(case.text or "", encoding="utf-8")
    return f


def write_mutation(mutate: Mutation, tmp: Path) -> Path:
    data = copy.deepcopy(reference_data())
    mutate(data)
    f = tmp / "rig.toml"
    f.write_text(toml_dumps(data), encoding="utf-8")
    return f


def run_cli(*args: str) -> CliResult:
    return run_pamgen(*args, cwd=REPO)


# ------------------------------------------------------------------------------- CLI runner
@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Callable[[], CliResult]]:
    """``cli_runs[id]()`` runs ``pamgen gains --params FILE`` on the file of case ``id``."""
    jobs: dict[str, Path] = {}
    for case in CASES:
        jobs[f"bad/{case.id}"] = write_case(case, tmp_path_factory.mktemp(case.id))
    for wc in WARN_CASES:
        jobs[f"warn/{wc.id}"] = write_mutation(wc.mutate, tmp_path_factory.mktemp(wc.id))
    jobs["multi"] = write_mutation(MULTI_MUTATION, tmp_path_factory.mktemp("multi"))
    jobs["reference"] = REFERENCE
    return {
        name: functools.partial(run_cli, "gains", "--params", str(path))
        for name, path in jobs.items()
    }


def assert_names(stderr: str, key: str, rule: str) -> None:
    """stderr has one message line ``- key: ...rule...``."""
    lines = [ln.strip() for ln in stderr.splitlines()]
    hits = [ln for ln in lines if ln.startswith(f"- {key}: ") and rule in ln]
    assert hits, f"no message naming {key!r} with rule {rule!r} in:\n{stderr}"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_file_exits_2_naming_key_and_rule(case: Case, cli_runs):
    res = cli_runs[f"bad/{case.id}"]()
    assert res.returncode == EXIT_INVALID, res.stderr
    assert res.stdout == ""
    # warnings about other keys may come first; then the error header and one line per problem
    lines = [ln for ln in res.stderr.splitlines() if not ln.startswith("warning: ")]
    assert lines[0].startswith("error: invalid parameter file "), res.stderr
    assert all(ln.startswith("  - ") for ln in lines[1:]), res.stderr
    for key, rule in ((case.key, case.rule), *case.extra):
        assert_names(res.stderr, key, rule)


def test_at_least_18_kinds_of_bad_file():
    assert len({c.id for c in CASES}) == len(CASES) >= 18


def test_reference_file_loads_without_warnings(cli_runs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_params(REFERENCE)
    res = cli_runs["reference"]()
    assert res.returncode == 0
    assert res.stderr == ""


@pytest.mark.parametrize("case", WARN_CASES, ids=[c.id for c in WARN_CASES])
def test_warning_only_file_exits_0_and_prints_warning(case: WarnCase, cli_runs):
    res = cli_runs[f"warn/{case.id}"]()
    assert res.returncode == 0, res.stderr
    warn_lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning: ")]
    assert any(ln.startswith(f"warning: {case.key}: ") and case.rule in ln for ln in warn_lines), (
        res.stderr
    )
    assert not [ln for ln in res.stderr.splitlines() if ln.startswith("error")], res.stderr
    assert res.stdout.startswith("K ")  # the gains are printed as usual


def test_several_violations_are_all_reported(cli_runs):
    res = cli_runs["multi"]()
    assert res.returncode == EXIT_INVALID
    assert f"({len(MULTI)} problems)" in res.stderr, res.stderr
    for key, rule in MULTI:
        assert_names(res.stderr, key, rule)
