"""``pamgen verify --static`` on a copy of generated/ and firmware_c: no unlisted MISRA finding.

The smaller generated files and the control-path firmware are analysed here (seconds); the
whole set, with ``pam_traj.c`` and ``pam_controller.c`` (minutes of cppcheck's value-flow
analysis), is ``make misra``. cppcheck comes with the ``dev`` extra (PyPI ``cppcheck-py``);
with ``PAMGEN_REQUIRE_MISRA=1`` (CI, .ci/run) a missing cppcheck fails instead of skipping.
"""

from __future__ import annotations

import os
import shutil

import pytest

from pamgen.core.resources import firmware_dir
from pamgen.verify.static import (
    FIRMWARE_FOLDERS,
    check_static,
    cppcheck_exe,
    default_deviations,
    read_deviations,
)
from tests.support.sil_support import GENERATED

#: small generated files (a few seconds each); the large ones are analysed by ``make misra``
GENERATED_FILES = ("pam_params.c", "pam_envelope.c", "pam_plant.c", "pam_gains.c")
#: every firmware source the static check analyses (each small: seconds)
FIRMWARE_FILES = tuple(
    f"{folder}/{p.name}"
    for folder in FIRMWARE_FOLDERS
    for p in sorted((firmware_dir() / folder).glob("*.c"))
)

pytestmark = pytest.mark.xdist_group("misra")


def _require_cppcheck() -> None:
    if cppcheck_exe() is None:
        if os.environ.get("PAMGEN_REQUIRE_MISRA") == "1":
            pytest.fail("PAMGEN_REQUIRE_MISRA=1 but no cppcheck (pip install cppcheck-py)")
        pytest.skip("cppcheck not installed (the dev extra installs the PyPI cppcheck-py)")


def test_generated_copy_and_firmware_have_no_unlisted_findings(tmp_path):
    """Every finding on a copy of generated/ (the small files) and on every firmware source
    (loop, HAL, ports, harnesses) is listed in pamgen's deviations file, and the report names
    version and rules."""
    _require_cppcheck()
    gen = tmp_path / "generated"
    shutil.copytree(GENERATED, gen)
    fw = firmware_dir()
    files = [(gen / f, f"generated/{f}") for f in GENERATED_FILES]
    files += [(fw / f, f"firmware_c/{f}") for f in FIRMWARE_FILES]
    res = check_static(gen, build_dir=tmp_path / "cpp", files=files)
    head, groups = res[0], res[1:]
    assert head.name == "static.cppcheck" and "Cppcheck 2.22" in head.message, head.message
    rules = str(head.properties["rules_checked"]).split()
    # the rules the generator was fixed for are among those checked
    assert {"10.1", "10.4", "10.8", "12.1", "14.4", "15.5"} <= set(rules)
    assert [g.name for g in groups] == ["static.generated", "static.firmware_c"]
    for g in groups:
        assert g.passed, g.details
    # the copy is what was analysed: cppcheck's dump files went to the build dir
    assert not list(gen.glob("*.dump"))


def test_deviation_rows_name_a_rule_a_file_and_a_reason():
    """Each row of pamgen's own deviations file has a rule number, a generated/ or firmware_c/
    glob and a reason of some words."""
    devs = read_deviations(default_deviations())
    assert devs
    for d in devs:
        assert d.where.startswith(("generated/", "firmware_c/")), d
        assert len(d.reason.split()) >= 5, d


def test_only_the_planner_is_analysed_with_reduced_value_flow():
    """The planner (any prefix) gets the reduced check level; every other file the normal one,
    and the report names the reduced files."""
    from pamgen.verify.static import reduced_value_flow

    assert reduced_value_flow("generated/pam_traj.c")
    assert reduced_value_flow("generated/rig2_traj.c")
    for other in GENERATED_FILES:
        assert not reduced_value_flow(f"generated/{other}")
    assert not reduced_value_flow("firmware_c/app/loop.c")
