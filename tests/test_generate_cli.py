"""`pamgen generate`: output set, exit codes, atomic replacement on bad input."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys

import pytest

from tests.sil_support import GENERATED, PARAMS_FILE, ROOT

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
    "MANIFEST.json",
}


def _pamgen(*args):
    return subprocess.run(
        [sys.executable, "-m", "pamgen.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )


def _digest_tree(d):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.iterdir())}


def test_generated_set_and_manifest():
    assert {p.name for p in GENERATED.iterdir()} >= EXPECTED
    man = json.loads((GENERATED / "MANIFEST.json").read_text())
    assert man["params_sha256"] == hashlib.sha256(PARAMS_FILE.read_bytes()).hexdigest()
    assert man["sample_period_s"] == 1e-3
    for name, digest in man["files"].items():
        assert hashlib.sha256((GENERATED / name).read_bytes()).hexdigest() == digest, name
    assert set(man["versions"]) >= {"casadi", "sympy", "numpy", "jinja2", "pamgen"}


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
    assert {p.name for p in out.iterdir()} == EXPECTED


@pytest.mark.parametrize("setup", ["foreign-file", "no-manifest", "regular-file"])
def test_generate_refuses_to_destroy_user_files(tmp_path, setup):
    out = tmp_path / "src"
    if setup == "regular-file":
        out.write_text("not a directory\n")
    elif setup == "no-manifest":
        out.mkdir()
        (out / "main.c").write_text("int main(void) { return 0; }\n")
    else:
        shutil.copytree(GENERATED, out)
        (out / "main.c").write_text("int main(void) { return 0; }\n")
    before = {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else out.read_bytes()
    res = _pamgen("generate", "--params", str(PARAMS_FILE), "--out", str(out))
    assert res.returncode == 2, res.stderr
    assert "--out" in res.stderr and "Traceback" not in res.stderr
    after = {p.name: p.read_bytes() for p in out.iterdir()} if out.is_dir() else out.read_bytes()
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
    names = {p.name for p in out.iterdir()}
    assert "rig_controller.c" in names
    text = (out / "rig_controller.c").read_text()
    assert "pam_" not in text and "PAM_" not in text
