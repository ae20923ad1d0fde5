"""The layout's rules, checked on the import graph computed from the code (tools/import_graph.py).

One rule maps import names to folders (``pamgen.X`` lives in ``X/``); the layers import only
downwards, nothing imports in a circle, no package module imports tests/, tools/ or
benchmarks/, and nothing but the tests' conftest touches ``sys.path``.  The installed package
has one top-level import name, and its folders are never imported under their folder names
(that would work in a checkout and fail in a wheel).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from tools import import_graph as ig


@pytest.fixture(scope="module")
def graph() -> ig.Graph:
    return ig.build_graph()


def test_pyproject_follows_the_one_rule():
    assert ig.rule_violations() == []


def test_no_import_goes_up_or_sideways(graph):
    assert ig.layer_violations(graph) == []


def test_no_cycles(graph):
    assert ig.cycle_violations(graph) == []


def test_no_package_module_imports_development_code(graph):
    assert graph.development == []


def test_sys_path_is_changed_only_by_the_tests_conftest(graph):
    assert graph.sys_path == []


def test_the_checks_catch_what_they_are_for(tmp_path):
    """A copy of the tree with one bad import of each kind: every rule reports it."""
    import shutil

    root = ig.ROOT
    for name in ["pyproject.toml", *ig.package_dirs(root).values()]:
        src = root / name
        if src.is_dir():
            shutil.copytree(src, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, tmp_path / name)
    bad = {
        "core/errors.py": "from pamgen.cli import main\n",  # upward
        "sim/rig/physics.py": "from pamgen.model import muscle\n",  # the plant reads the model
        "model/muscle.py": "from pamgen.model import plant\n",  # plant imports muscle: a cycle
        "verify/report.py": "import tests.support.golden\nimport sys\nsys.path.append('x')\n",
        "sim/report.py": "from pamgen.firmware_c.tools import fwtools\n",  # sideways
    }
    for path, line in bad.items():
        f = tmp_path / path
        f.write_text(f.read_text() + "\n" + line)
    found = "\n".join(ig.all_violations(tmp_path))
    assert "pamgen.core.errors (core) imports pamgen.cli.main (higher)" in found
    assert "the independent plant imports pamgen.model.muscle" in found
    assert "module cycle: " in found and "pamgen.model.muscle" in found
    assert "verify/report.py:" in found and "imports tests.support.golden" in found
    assert "sys.path is changed" in found
    assert "another package of its layer" in found


def test_every_module_imports_under_pamgen(graph):
    names = sorted(graph.modules)
    assert "pamgen.model.controller_step" in names and "pamgen.sim.rig.physics" in names
    folders = sorted(set(ig.package_dirs().values()) - {"pamgen"})
    code = textwrap.dedent(
        f"""
        import importlib, sys
        for n in {names!r}:
            importlib.import_module(n)
        bad = sorted(m for m in sys.modules if m.split('.')[0] in {folders!r})
        print(bad)
        sys.exit(1 if bad else 0)
        """
    )
    # a fresh interpreter outside the repository: nothing but the installed package is importable
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd="/", check=False
    )
    assert res.returncode == 0, res.stdout + res.stderr


def test_templates_and_data_load_through_the_package():
    from pamgen.codegen.emit import _env
    from pamgen.core.resources import folder, logical_name, reference_params_file

    assert "controller.c.jinja" in _env().list_templates()
    assert reference_params_file().is_file()
    assert (folder("sim/csim") / "sim_loop.c").is_file()
    assert logical_name(reference_params_file()) == "params/reference_rig.toml"


def test_readme_layout_table_lists_every_folder():
    import re

    text = (ig.ROOT / "README.md").read_text(encoding="utf-8")
    table = text.split("## Layout", 1)[1].split("\n## ", 1)[0]
    listed = set(re.findall(r"`([\w.]+)/`", table.split("|---|---|", 1)[1]))
    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ig.ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    folders = {f.split("/")[0] for f in tracked if "/" in f and not f.startswith(".")}
    assert listed == folders
