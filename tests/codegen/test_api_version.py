"""The generated C API's version: one source, printed everywhere, bumped when the API changes."""

from __future__ import annotations

import difflib
import json
import re

from pamgen.codegen.api_surface import api_surface, header_surface
from pamgen.codegen.api_version import API_VERSION, api_version_string
from tests.support.sil_support import GENERATED, ROOT

SURFACE = ROOT / "tests" / "codegen" / "api_surface.txt"
UPDATE = "python -m pamgen.codegen.api_surface generated > tests/codegen/api_surface.txt"


def test_version_is_printed_from_the_one_source():
    major, minor = API_VERSION
    types = (GENERATED / "pam_types.h").read_text()
    assert f"#define PAM_API_VERSION_MAJOR {major}\n" in types
    assert f"#define PAM_API_VERSION_MINOR {minor}\n" in types
    assert f'#define PAM_API_VERSION "{major}.{minor}"\n' in types
    assert (
        json.loads((GENERATED / "MANIFEST.json").read_text())["api_version"] == f"{major}.{minor}"
    )
    cmake = (GENERATED / "CMakeLists.txt").read_text()
    assert f"project(pam_controller VERSION {major}.{minor} LANGUAGES C)" in cmake
    assert f"PAM_API_VERSION := {major}.{minor}\n" in (GENERATED / "pam_sources.mk").read_text()


def test_changelog_states_the_rule_and_names_the_current_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    # the rule stands before the first version entry (under "The generated C API")
    head = re.split(r"^## \d+\.\d+\b", text, maxsplit=1, flags=re.M)[0]
    assert "**minor**" in head and "**major**" in head
    versions = re.findall(r"^## (\d+)\.(\d+)\b", text, re.M)
    assert versions, "no version entry"
    assert tuple(int(x) for x in versions[0]) == API_VERSION, "newest entry is not API_VERSION"
    nums = [tuple(int(x) for x in v) for v in versions]
    assert nums == sorted(nums, reverse=True) and len(set(nums)) == len(nums)


def test_generated_api_matches_the_recorded_surface_of_this_version():
    """A changed declaration needs a version bump and a CHANGELOG entry (see CHANGELOG.md)."""
    recorded = SURFACE.read_text().splitlines()
    now = api_surface(GENERATED)
    if recorded == now:
        return
    diff = "\n".join(difflib.unified_diff(recorded, now, "recorded", "generated", lineterm=""))
    if recorded[0] == f"api_version {api_version_string()}":
        hint = (
            f"the generated C API changed but API_VERSION is still {api_version_string()}: bump "
            "codegen/api_version.py (minor: additions, major: breaking), add the CHANGELOG.md "
            f"entry, make generate, then {UPDATE}"
        )
    else:
        hint = f"API_VERSION was bumped: record the new surface with {UPDATE}"
    raise AssertionError(f"{hint}\n{diff}")


def test_surface_sees_what_callers_depend_on():
    h = (
        "#define PAM_X_H\n#define PAM_STATUS_A 1u /**< a */\n#define PAM_N 3\n"
        "typedef struct {\n    pam_real a; /**< x */\n    pam_real b[4];\n} pam_s_t;\n"
        "void pam_f(const pam_s_t *s, pam_real v[3]);\nextern const pam_s_t pam_d;\n"
    )
    lines = header_surface(h, "x.h")
    assert lines == [
        "x.h: macro PAM_STATUS_A = 1u",
        "x.h: macro PAM_N",
        "x.h: struct pam_s_t {pam_real a; pam_real b[];}",
        "x.h: function void pam_f(const pam_s_t *s, pam_real v[]);",
        "x.h: object extern const pam_s_t pam_d;",
    ]
    # a reordered struct, a changed bit value or a changed signature all change the surface
    for old, new in (
        ("pam_real a; /**< x */\n    pam_real b[4];", "pam_real b[4];\n    pam_real a;"),
        ("PAM_STATUS_A 1u", "PAM_STATUS_A 2u"),
        ("pam_real v[3]);", "float v[3]);"),
    ):
        assert header_surface(h.replace(old, new), "x.h") != lines
    # numbers that follow from the parameters do not
    assert header_surface(h.replace("PAM_N 3", "PAM_N 48"), "x.h") == lines
