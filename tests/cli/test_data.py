"""``pamgen data``: the bundled inputs copied out, usable from the copy, replaced as a whole."""

from __future__ import annotations

import tomllib

from pamgen.core.resources import folder
from pamgen.sim.scenario import load_scenario
from tests.support.cli_support import run_pamgen


def test_copy_holds_every_bundled_input_and_works_from_there(tmp_path):
    out = tmp_path / "pamgen-data"
    res = run_pamgen("data", "--out", out)
    assert res.returncode == 0, res.stderr
    for name in ("params", "scenarios", "data"):
        src = folder(name)
        want = {
            f.relative_to(src).as_posix()
            for f in src.rglob("*")
            if f.is_file() and f.suffix not in (".py", ".pyc") and "__pycache__" not in f.parts
        }
        got = {f.relative_to(out / name).as_posix() for f in (out / name).rglob("*")}
        assert want <= got and want, name
        for rel in want:
            assert (out / name / rel).read_bytes() == (src / rel).read_bytes(), rel
    # a copied scenario finds the copied parameter file, not the installed one
    sc = load_scenario(out / "scenarios" / "fig5.toml")
    assert sc.params_path == (out / "params" / "reference_rig.toml").resolve()
    assert tomllib.loads((out / "data" / "example_rig" / "true_params.toml").read_text())


def test_rerun_replaces_and_a_foreign_directory_is_refused(tmp_path):
    out = tmp_path / "d"
    assert run_pamgen("data", "--out", out).returncode == 0
    assert run_pamgen("data", "--out", out).returncode == 0  # its own output: replaced
    (out / "params" / "reference_rig.toml").write_text("edited")
    res = run_pamgen("data", "--out", out)
    assert res.returncode == 2 and "reference_rig.toml" in res.stderr
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    res = run_pamgen("data", "--out", mine)
    assert res.returncode == 2 and "refusing" in res.stderr
    assert (mine / "notes.txt").read_text() == "mine"
