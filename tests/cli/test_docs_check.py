"""``make docs-check`` (tools/docs_check.py): the docs' numbers and figures' data re-made by
commands; a changed number or a changed figure's data fails it."""

from __future__ import annotations

import json
import shutil

import pytest

from tools import docs_check as dc
from tools import docs_sources as src

#: a command that "measures": writes metrics.json and a figure with its data
FAKE = """
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
(out / "m.json").write_text(json.dumps({"err_m": 1.234e-4, "runs": [{"n": 7}]}))
(out / "f.png").write_bytes(b"png")
(out / "f.csv").write_text("t,y\\n0,1\\n1,2.5\\n2,4\\n")
"""


@pytest.fixture
def fake(tmp_path, monkeypatch):
    root = tmp_path / "repo"
    (root / "docs" / "img").mkdir(parents=True)
    (root / "README.md").write_text("error <!--n:fake.err_mm-->?<!--/n--> mm\n")
    (root / "docs" / "page.md").write_text("runs: <!--n:fake.n-->?<!--/n-->\n")
    source = src.Source("fake --out DIR", ("-c", FAKE, "{out}"), src._json("m.json"))
    monkeypatch.setattr(src, "SOURCES", {"fake": source})
    monkeypatch.setattr(
        src,
        "NUMBERS",
        (
            src.Number("fake.err_mm", "fake", "err_m", 1e3, "{:.3g}", 1e-6),
            src.Number("fake.n", "fake", "runs/0/n", 1.0, "{:.0f}", 0.0),
        ),
    )
    fig = src.Figure("fig", "fake", "f.png", src._columns("f.csv", ("t", "y")))
    monkeypatch.setattr(src, "FIGURES", {"fig": fig})
    return root


def test_write_then_check_agrees(fake, tmp_path):
    assert dc.run(True, root=fake, work=tmp_path / "w").problems == []
    assert (fake / "README.md").read_text() == "error <!--n:fake.err_mm-->0.123<!--/n--> mm\n"
    assert "<!--n:fake.n-->7<!--/n-->" in (fake / "docs" / "page.md").read_text()
    nums = json.loads((fake / "docs" / "numbers.json").read_text())
    assert nums["fake.err_mm"]["value"] == 1.234e-4 and nums["fake.err_mm"]["command"]
    assert (fake / "docs" / "img" / "fig.png").is_file()
    assert dc.run(False, root=fake, work=tmp_path / "w").problems == []


def test_a_changed_number_fails(fake, tmp_path):
    dc.run(True, root=fake, work=tmp_path / "w")
    path = fake / "docs" / "numbers.json"
    nums = json.loads(path.read_text())
    nums["fake.err_mm"]["value"] *= 1.001  # beyond its noise (1e-6 relative)
    path.write_text(json.dumps(nums))
    problems = dc.run(False, root=fake, work=tmp_path / "w").problems
    assert len(problems) == 1 and problems[0].startswith("fake.err_mm: measured 0.0001234")


def test_a_changed_marker_text_fails(fake, tmp_path):
    dc.run(True, root=fake, work=tmp_path / "w")
    readme = fake / "README.md"
    readme.write_text(readme.read_text().replace("0.123", "0.12"))
    problems = dc.static_problems(fake)
    assert problems == [
        "README.md: fake.err_mm reads '0.12', docs/numbers.json '0.123' "
        "(python -m tools.docs_check --write)"
    ]


def test_changed_figure_data_fails(fake, tmp_path):
    dc.run(True, root=fake, work=tmp_path / "w")
    csv = fake / "docs" / "img" / "fig.csv"
    csv.write_text(csv.read_text().replace("2.5", "2.6"))
    problems = dc.run(False, root=fake, work=tmp_path / "w").problems
    assert (
        len(problems) == 1
        and "docs/img/fig.csv y: 1 of 3 values off, first at row 1" in (problems[0])
    )


def test_a_figure_without_source_or_data_fails(fake, tmp_path):
    dc.run(True, root=fake, work=tmp_path / "w")
    shutil.copy(fake / "docs" / "img" / "fig.png", fake / "docs" / "img" / "other.png")
    (fake / "docs" / "img" / "fig.csv").unlink()
    problems = dc.static_problems(fake)
    assert "docs/img/other.png: no source makes it (tools/docs_sources.py)" in problems
    assert "docs/img/fig.png: its data fig.csv is missing" in problems
