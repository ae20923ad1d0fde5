"""The CI job of the docs (docs/ci/pamgen-verify.yml) works as written.

Its ``run:`` steps are executed, unchanged, by ``bash`` in a copy of a firmware repository
(``generated/`` and ``rig.toml``) with the job's environment, in a fresh virtual environment:
``$PAMGEN`` is a wheel built from this repository and ``$PAMGEN_CONSTRAINTS`` its
constraints.txt.  Offline: pip takes the dependencies from the dev environment (``PIP_NO_INDEX``,
``PIP_NO_DEPS``; tests/support/wheel.py), where the job on a CI runner downloads them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET

import pytest
import yaml

from tests.support.sil_support import GENERATED, PARAMS_FILE, ROOT
from tests.support.wheel import build_wheel, fresh_cache_sharing_objects, make_venv

pytestmark = pytest.mark.xdist_group("wheel")
JOB_FILE = ROOT / "docs" / "ci" / "pamgen-verify.yml"


def _job() -> dict:
    (job,) = yaml.safe_load(JOB_FILE.read_text())["jobs"].values()
    return job


def test_the_documented_job_passes_on_a_copy_of_generated(tmp_path):
    job = _job()
    runs = [step["run"] for step in job["steps"] if "run" in step]
    assert any("pip install" in r for r in runs) and any("pamgen verify" in r for r in runs)
    repo = tmp_path / "firmware"
    shutil.copytree(GENERATED, repo / "generated")
    shutil.copy(PARAMS_FILE, repo / "rig.toml")
    wheel = build_wheel(tmp_path / "wheel")
    (repo / job["env"]["PAMGEN"]).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(wheel, repo / job["env"]["PAMGEN"])
    shutil.copy(ROOT / "constraints.txt", repo / job["env"]["PAMGEN_CONSTRAINTS"])
    venv = make_venv(tmp_path / "venv", with_pip=True)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PAMGEN_", "VIRTUAL_ENV"))}
    env.update(job["env"])
    env.update(
        PATH=f"{venv / 'bin'}{os.pathsep}{env['PATH']}",
        HOME=str(tmp_path / "home"),
        PAMGEN_CACHE_DIR=str(fresh_cache_sharing_objects(tmp_path / "cache")),
        PIP_NO_INDEX="1",
        PIP_NO_DEPS="1",
        PIP_DISABLE_PIP_VERSION_CHECK="1",
    )
    for script in runs:
        res = subprocess.run(
            ["bash", "-e", "-c", script],
            cwd=repo,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert res.returncode == 0, f"{script}\n{res.stdout}\n{res.stderr}"
    root = ET.parse(repo / "verify.xml").getroot()
    assert root.get("failures") == "0" and int(root.get("tests")) > 10
    assert 'name="regeneration"' in (repo / "verify.xml").read_text()  # staleness ran
    installed = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import pamgen; print(pamgen.__file__)"],
        cwd=repo,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert str(venv) in installed  # the job's pamgen was the wheel, not the repository
