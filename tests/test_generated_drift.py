"""generated/ must be exactly what `make generate` produces from the checked-in sources."""

from __future__ import annotations

import difflib

from pamgen.cmd_generate import generate
from tests.sil_support import GENERATED, PARAMS_FILE

UPDATE_CMD = "make generate   (pamgen generate --params params/reference_rig.toml --out generated)"


def test_generated_matches_regeneration(tmp_path):
    out = tmp_path / "generated"
    generate(PARAMS_FILE, out)
    fresh = {p.name: p.read_bytes() for p in out.iterdir()}
    committed = {p.name: p.read_bytes() for p in GENERATED.iterdir() if p.is_file()}
    problems = []
    for name in sorted(set(fresh) | set(committed)):
        if name not in committed:
            problems.append(f"{name}: missing from generated/")
        elif name not in fresh:
            problems.append(f"{name}: in generated/ but no longer generated")
        elif fresh[name] != committed[name]:
            diff = difflib.unified_diff(
                committed[name].decode(errors="replace").splitlines(),
                fresh[name].decode(errors="replace").splitlines(),
                f"generated/{name}",
                f"regenerated/{name}",
                lineterm="",
                n=2,
            )
            problems.append("\n".join(list(diff)[:60]))
    assert not problems, (
        "generated/ is stale:\n" + "\n".join(problems) + f"\nupdate it with: {UPDATE_CMD}"
    )


def test_regeneration_is_byte_identical(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    da = generate(PARAMS_FILE, a)
    db = generate(PARAMS_FILE, b)
    assert da == db
    for p in a.iterdir():
        assert p.read_bytes() == (b / p.name).read_bytes()


def test_banner_and_no_timestamp():
    for p in GENERATED.glob("*.[ch]"):
        text = p.read_text()
        assert (
            "Generated — do not edit" in text.splitlines()[5]
            or "Generated — do not edit" in text[:400]
        ), p.name
        assert "params/reference_rig.toml" in text[:400]
        for word in ("2026", "2025", "UTC", "date"):
            assert word not in text[:400], (p.name, word)
