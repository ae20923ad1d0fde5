"""``pamgen gains``, ``--help`` and ``--version``: in-process through ``pamgen.cli.main.main``, plus
real subprocess runs of the console script (start-up, lazy imports)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from pamgen.model.gains import GAIN_FIELDS
from tests.support.cli_support import run_pamgen

REPO = Path(__file__).resolve().parents[2]
REFERENCE = REPO / "params" / "reference_rig.toml"
#: what registering the subcommands must not import (``pamgen --help`` stays fast)
HEAVY = ("casadi", "sympy", "scipy", "numpy", "matplotlib", "jinja2", "tqdm")


def run_cli(*args: str):
    return run_pamgen(*args, cwd=REPO)


@pytest.fixture(scope="module")
def gains_json() -> dict:
    res = run_cli("gains", "--params", str(REFERENCE), "--json")
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    return json.loads(res.stdout)  # the whole of stdout is one JSON document


@pytest.fixture(scope="module")
def reference() -> dict:
    return tomllib.loads(REFERENCE.read_text(encoding="utf-8"))


def test_json_is_one_object_with_the_documented_keys(gains_json):
    assert isinstance(gains_json, dict)
    expected = {"K": 3, "V": 4, "H": 2, "poles": 3, "observer_poles": 2}
    for key, n in expected.items():
        assert key in gains_json, key
        assert len(gains_json[key]) == n, key
    for key in ("obs_phi", "obs_gamma"):
        assert np.shape(gains_json[key]) == (2, 2), key
    # every gain of the C struct is printed (none as null)
    for field in GAIN_FIELDS:
        assert gains_json[field.name] is not None, field.name
        assert np.size(gains_json[field.name]) == field.length, field.name


def test_text_output_prints_every_gain(tmp_path):
    res = run_pamgen("gains")
    assert res.returncode == 0 and "null" not in res.stdout
    for field in GAIN_FIELDS:
        assert any(line.startswith(f"{field.name} ") for line in res.stdout.splitlines())


def _numbers(x: object) -> list[float]:
    if isinstance(x, list):
        return [v for item in x for v in _numbers(item)]
    if isinstance(x, dict):
        return [v for item in x.values() for v in _numbers(item)]
    assert isinstance(x, int | float) and not isinstance(x, bool), x
    return [float(x)]


def test_json_values_are_finite(gains_json):
    for key, value in gains_json.items():
        assert all(math.isfinite(v) for v in _numbers(value)), key


def test_K2_equals_V0_eq37(gains_json):
    """The feed-forward numerator matches the denominator: V0 = K2 (eq. 37)."""
    K1, K2, K3 = gains_json["K"]
    V0 = gains_json["V"][0]
    assert V0 == pytest.approx(K2, rel=1e-12)


def test_V3_is_m_over_Kp_eq37(gains_json, reference):
    m = reference["load"]["mass_kg"]
    Kp = reference["controller"]["force_loop_gain_per_s"]
    assert gains_json["V"][3] == pytest.approx(m / Kp, rel=1e-12)


def test_poles_are_the_design_values(gains_json, reference):
    c = reference["controller"]
    assert gains_json["poles"] == c["tracking_poles_per_s"]
    assert gains_json["observer_poles"] == c["observer_poles_per_s"]


def test_discrete_observer_eigenvalues(gains_json, reference):
    """obs_phi = exp(F Ts) has eigenvalues exp(O_j Ts)."""
    ts = reference["controller"]["sample_period_s"]
    eig = np.sort(np.linalg.eigvals(np.array(gains_json["obs_phi"])).real)
    want = np.sort(np.exp(np.array(reference["controller"]["observer_poles_per_s"]) * ts))
    np.testing.assert_allclose(eig, want, rtol=1e-12)


def test_text_output_lists_the_gains():
    res = run_cli("gains", "--params", str(REFERENCE))
    assert res.returncode == 0, res.stderr
    names = [ln.split()[0] for ln in res.stdout.splitlines() if ln.strip()]
    for name in ("K", "V", "H", "obs_phi", "obs_gamma", "poles"):
        assert name in names, res.stdout


def test_pamgen_help_explains_itself():
    res = run_cli("--help")
    assert res.returncode == 0
    out = " ".join(res.stdout.split())  # independent of the terminal width
    assert out.startswith("usage: pamgen")
    assert "gains" in out and "print the analytically derived gains" in out
    assert "parameter file" in out


def test_gains_help_explains_itself():
    res = run_cli("gains", "--help")
    assert res.returncode == 0
    out = " ".join(res.stdout.split())
    assert out.startswith("usage: pamgen gains")
    for text in ("--params FILE", "rig parameter file (TOML", "--json", "JSON", "eq. 27"):
        assert text in out, text


def test_gains_without_params_uses_the_bundled_reference_rig(tmp_path, gains_json):
    res = run_pamgen("gains", "--json", cwd=tmp_path)  # not the repository: the bundled file
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout) == gains_json


def test_every_params_option_defaults_to_the_bundled_file():
    from pamgen.core.resources import reference_params_file

    for cmd, opt in (
        ("gains", "--params"),
        ("generate", "--params"),
        ("identify", "--base"),
        ("reidentify", "--base"),
    ):
        out = " ".join(run_cli(cmd, "--help").stdout.split())
        assert f"{opt} " in out and "default: the bundled params/reference_rig.toml" in out, cmd
    assert reference_params_file().samefile(REFERENCE)


def test_version():
    res = run_cli("--version")
    assert res.returncode == 0
    from pamgen.codegen.api_version import api_version_string

    assert res.stdout.strip() == (
        f"pamgen {metadata.version('pamgen')} (generated C API {api_version_string()})"
    )


def test_no_command_is_a_usage_error():
    res = run_cli()
    assert res.returncode == 2 and "COMMAND" in res.stderr


def test_every_subcommand_is_listed():
    out = run_cli("--help").stdout
    for cmd in ("gains", "generate", "simulate", "identify", "reidentify"):
        assert re.search(rf"^    {cmd}\s", out, re.M), cmd


def _console_script() -> Path:
    exe = Path(sys.executable).with_name("pamgen")
    if not exe.exists():
        pytest.skip("pamgen console script not installed next to this interpreter")
    return exe


def test_console_script_runs():
    res = subprocess.run(
        [str(_console_script()), "--help"], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0 and res.stdout.startswith("usage: pamgen")


def test_registering_the_subcommands_imports_nothing_heavy():
    """``pamgen --help`` must not pay for CasADi/SymPy/SciPy/NumPy/Matplotlib (<= 0.3 s)."""
    code = (
        "import sys\n"
        "from pamgen.cli.main import build_parser\n"
        "p = build_parser()\n"
        "for a in (['--help'], ['generate', '--help'], ['reidentify', '--help']):\n"
        "    try:\n"
        "        p.parse_args(a)\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r}))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1] == "[]"
