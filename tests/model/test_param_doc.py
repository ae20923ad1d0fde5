"""docs/parameter-file.md and docs/reference-parameters.md against the schema and the rules."""

from __future__ import annotations

import re
from pathlib import Path

from pamgen.model import param_checks
from pamgen.model.parameters import SECTIONS

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "parameter-file.md"


def test_parameter_doc_lists_every_field_with_its_unit():
    doc = DOC.read_text(encoding="utf-8")
    for sec, cls in SECTIONS.items():
        assert f"[{sec}]" in doc
        for f in cls.__dataclass_fields__.values():
            row = next((ln for ln in doc.splitlines() if ln.startswith(f"| `{f.name}` |")), None)
            assert row is not None, f"{sec}.{f.name} missing from {DOC.name}"
            assert f"| {f.metadata['unit']} |" in row, f"unit of {sec}.{f.name}"


def test_parameter_doc_generated_block_is_current():
    doc = DOC.read_text(encoding="utf-8")
    m = re.search(r"<!-- BEGIN GENERATED[^\n]*-->\n(.*?)<!-- END GENERATED -->", doc, re.S)
    assert m, "generated block markers missing"
    assert m.group(1).strip() == param_checks.schema_markdown().strip(), (
        "docs/parameter-file.md is stale: regenerate with `python -m pamgen.model.param_checks`"
    )


def test_reference_doc_mentions_every_key():
    doc = (REPO / "docs" / "reference-parameters.md").read_text(encoding="utf-8")
    for sec, cls in SECTIONS.items():
        for name in cls.__dataclass_fields__:
            assert f"`{name}`" in doc, f"{sec}.{name} has no rationale in reference-parameters.md"
