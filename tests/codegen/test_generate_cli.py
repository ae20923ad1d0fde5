"""`pamgen generate`: output set, exit codes, atomic replacement on bad input (in-process CLI)."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from pamgen.codegen.api_version import api_version_string
from pamgen.codegen.outputs import OUTPUT_FILES, help_listing
from tests.support.cli_support import run_pamgen
from tests.support.sil_support import GENERATED, PARAMS_FILE, ROOT

EXPECTED = {
    "pam_types.h",
    "pam_params.h",
    "pam_params.c",
    "pam_gains.h",
    "pam_gains.c",
    "pam_controller.h",
    "pam_controller.c",
    "pam_plant.h",
    "pam_plant.c",
    "pam_traj.h",
    "pam_traj.c",
    "pam_envelope.h",
    "pam_envelope.c",
    "pam_startup.h",
    "pam_startup.c",
    "CMakeLists.txt",
    "pam_sources.mk",
    "examples/main.c",
    "MANIFEST.json",
}


def _pamgen(*args):
    return run_pamgen(*args, cwd=ROOT)


def _files(d):
    """Every file below ``d`` by its relative path."""
    return {p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file()}


def _digest_tree(d):
    return {n: hashlib.sha256((d / n).read_bytes()).hexdigest() for n in sorted(_files(d))}


def test_generated_set_and_manifest():
    assert _files(GENERATED) == EXPECTED
    man = json.loads((GENERATED / "MANIFEST.json").read_text())
    assert set(man["files"]) | {"MANIFEST.json"} == EXPECTED
    assert man["params_sha256"] == hashlib.sha256(PARAMS_FILE.read_bytes()).hexdigest()
    assert man["sample_period_s"] == 1e-3
    for name, digest in man["files"].items():
        assert hashlib.sha256((GENERATED / name).read_bytes()).hexdigest() == digest, name
    assert set(man["versions"]) >= {"casadi", "sympy", "numpy", "jinja2", "pamgen"}
    assert man["api_version"] == api_version_string()


def test_help_lists_every_written_file():
    res = _pamgen("generate", "--help")
    assert res.returncode == 0
    for name in EXPECTED:
        assert f"\n  {name} " in res.stdout, name
    assert help_listing("pam") in res.stdout
    assert {f.path("pam") for f in OUTPUT_FILES} == EXPECTED


def test_params_default_to_the_bundled_reference_rig(tmp_path):
    res = _pamgen("generate", "--out", tmp_path / "g")
    assert res.returncode == 0, res.stderr
    assert _digest_tree(tmp_path / "g") == _digest_tree(GENERATED)


@pytest.mark.parametrize(
    "mutation,key",
    [
        (("mass_kg = 90.0", "mass_kg = -1.0"), "load.mass_kg"),
        (
            ("force_loop_gain_per_s = 150.0", 'force_loop_gain_per_s = "fast"'),
            "controller.force_loop_gain_per_s",
        ),
    ],
)
def test_bad_params_leave_output_untouched(tmp_path, mutation, key):
    out = tmp_path / "generated"
    shutil.copytree(GENERATED, out)
    before = _digest_tree(out)
    bad = tmp_path / "bad.toml"
    text = PARAMS_FILE.read_text()
    assert mutation[0] in text
    bad.write_text(text.replace(mutation[0], mutation[1]))
    res = _pamgen("generate", "--params", str(bad), "--out", str(out))
    assert res.returncode == 2
    assert key in res.stderr
    assert _digest_tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "generated"]


def test_bad_params_create_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gas]\n")
    res = _pamgen("generate", "--params", str(bad), "--out", str(tmp_path / "new"))
    assert res.returncode == 2
    assert not (tmp_path / "new").exists()


def test_generate_replaces_its_own_stale_files(tmp_path):
    out = tmp_path / "gen"
    shutil.copytree(GENERATED, out)
    man = json.loads((out / "MANIFEST.json").read_text())
    old = "int pam_old;\n"  # a file an older pamgen wrote (listed with its digest)
    man["files"]["pam_old_module.c"] = hashlib.sha256(old.encode()).hexdigest()
    (out / "MANIFEST.json").write_text(json.dumps(man))
    (out / "pam_old_module.c").write_text(old)
    res = _pamgen("generate", "--params", str(PARAMS_FILE), "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert _files(out) == EXPECTED


@pytest.mark.parametrize(
    "setup", ["foreign-file", "no-manifest", "regular-file", "foreign-file-in-subdir"]
)
def test_generate_refuses_to_destroy_user_files(tmp_path, setup):
    out = tmp_path / "src"
    if setup == "regular-file":
        out.write_text("not a directory\n")
    elif setup == "no-manifest":
        out.mkdir()
        (out / "main.c").write_text("int main(void) { return 0; }\n")
    elif setup == "foreign-file":
        shutil.copytree(GENERATED, out)
        (out / "main.c").write_text("int main(void) { return 0; }\n")
    else:  # a user's file next to the generated example
        shutil.copytree(GENERATED, out)
        (out / "examples" / "board.c").write_text("int board;\n")
    before = _digest_tree(out) if out.is_dir() else out.read_bytes()
    res = _pamgen("generate", "--params", str(PARAMS_FILE), "--out", str(out))
    assert res.returncode == 2, res.stderr
    assert "--out" in res.stderr and "Traceback" not in res.stderr
    after = _digest_tree(out) if out.is_dir() else out.read_bytes()
    assert after == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["src"]


@pytest.mark.parametrize("prefix", ["X", "1x", "a-b", ""])
def test_bad_prefix_exit_2(tmp_path, prefix):
    res = _pamgen(
        "generate", "--params", str(PARAMS_FILE), "--out", str(tmp_path / "g"), "--prefix", prefix
    )
    assert res.returncode == 2
    assert "--prefix" in res.stderr and "C identifier" in res.stderr
    assert not (tmp_path / "g").exists()


def test_output_mode_follows_umask(tmp_path):
    out = tmp_path / "gen"
    res = _pamgen("generate", "--params", str(PARAMS_FILE), "--out", str(out))
    assert res.returncode == 0
    assert out.stat().st_mode & 0o755 == 0o755


def test_prefix_is_configurable(tmp_path):
    out = tmp_path / "gen"
    res = _pamgen("generate", "--params", str(PARAMS_FILE), "--out", str(out), "--prefix", "rig")
    assert res.returncode == 0, res.stderr
    names = _files(out)
    assert {"rig_controller.c", "rig_sources.mk", "CMakeLists.txt", "examples/main.c"} <= names
    for name in names:
        text = (out / name).read_text()
        assert "pam_" not in text and "PAM_" not in text, name


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "fig5", "--no-plots", "--out", "{f}/x"),
        ("robustness", "fig5", "--n", "1", "--out", "{f}/x"),
        ("vectors", "--generated", str(GENERATED), "--out", "{f}/x"),
    ],
    ids=lambda a: a[0],
)
def test_an_output_path_below_a_file_is_a_named_error_not_a_traceback(tmp_path, args):
    """--out below an existing file: exit 2, one line naming the path, no traceback."""
    f = tmp_path / "a_file"
    f.write_text("user data\n")
    res = run_pamgen(*(a.format(f=f) for a in args))
    assert res.returncode == 2, res.stderr
    assert str(f) in res.stderr and "Traceback" not in res.stderr
    assert f.read_text() == "user data\n"


def test_an_unusable_cache_directory_is_a_named_error(tmp_path, monkeypatch):
    """$PAMGEN_CACHE_DIR below a file: exit 2, the directory and its origin named, no output."""
    f = tmp_path / "a_file"
    f.write_text("user data\n")
    monkeypatch.setenv("PAMGEN_CACHE_DIR", str(f / "cache"))
    out = tmp_path / "gen"
    res = run_pamgen("generate", "--out", out)
    assert res.returncode == 2, res.stderr
    assert str(f / "cache") in res.stderr and "$PAMGEN_CACHE_DIR" in res.stderr
    assert "Traceback" not in res.stderr
    assert not out.exists() and f.read_text() == "user data\n"
