"""``make docs-check`` (tools/docs_check.py): the docs' numbers and figures' data re-made by
commands; a changed number or a changed figure's data fails it."""

from __future__ import annotations

import json
import shutil

import pytest

from tools import docs_bench_sources as bsrc
from tools import docs_check as dc
from tools import docs_registry as reg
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


@pytest.mark.parametrize(
    "line",
    [
        "fixed in issue 25",
        "as Issues #31 said",
        "as the issue asks",
        "see [it](x.md#inputs-issue-13)",
        "| when filed | now |",
        "before (main)",
    ],
)
def test_history_in_a_user_doc_fails(fake, tmp_path, line):
    dc.run(True, root=fake, work=tmp_path / "w")
    assert dc.static_problems(fake) == []
    page = fake / "docs" / "page.md"
    page.write_text(page.read_text() + f"\n{line}\n")
    problems = dc.static_problems(fake)
    assert len(problems) == 1 and problems[0].startswith("docs/page.md:3: ")
    assert "belongs in CHANGELOG.md" in problems[0]


def test_the_committed_docs_agree_with_their_numbers():
    """The repository's own docs: every marker is its number, no history, every figure has its
    data and its source (the measurements themselves: make docs-check, run by CI)."""
    assert dc.static_problems() == []


def test_a_wall_clock_number_agrees_within_its_factor(fake, tmp_path, monkeypatch):
    """A factor is a noise both ways: x1.4 and /1.4 agree with a factor of 1.5, x1.6 does not."""
    wall = src.Number("fake.wall_s", "fake", "err_m", 1.0, "{:.2g}", 0.0, 0.0, 1.5)
    monkeypatch.setattr(src, "NUMBERS", (*src.NUMBERS, wall))
    dc.run(True, root=fake, work=tmp_path / "w")
    path = fake / "docs" / "numbers.json"
    nums = json.loads(path.read_text())
    assert nums["fake.wall_s"]["noise"] == {"rel": 0.0, "abs": 0.0, "factor": 1.5}
    assert nums["fake.err_mm"]["noise"] == {"rel": 1e-6, "abs": 0.0}  # no factor: as before
    for scale, ok in ((1.4, True), (1 / 1.4, True), (1.6, False), (1 / 1.6, False)):
        nums["fake.wall_s"]["value"] = 1.234e-4 * scale
        path.write_text(json.dumps(nums))
        problems = dc.run(False, root=fake, work=tmp_path / "w").problems
        assert (problems == []) == ok, (scale, problems)
    assert "noise factor 1.5 + 0" in problems[0]


def test_agrees():
    assert dc.agrees(1.0, 1.0, 0.0, 0.0)
    assert not dc.agrees(1.001, 1.0, 1e-6, 0.0)
    assert dc.agrees(1.001, 1.0, 1e-6, 0.002)
    assert dc.agrees(2.9, 2.0, 0.0, 0.0, 1.5) and not dc.agrees(3.1, 2.0, 0.0, 0.0, 1.5)
    assert dc.agrees(-2.9, -2.0, 0.0, 0.0, 1.5)  # the factor either side of a negative value
    assert dc.agrees(float("nan"), float("nan"), 0.0, 0.0)


def test_a_slow_source_is_measured_with_slow_only(fake, tmp_path, monkeypatch):
    """make docs / docs-check leave a slow source's numbers at their committed values."""
    slow = src.Source("slow --out DIR", ("-c", FAKE, "{out}"), src._json("m.json"), slow=True)
    monkeypatch.setattr(src, "SOURCES", {**src.SOURCES, "slow": slow})
    monkeypatch.setattr(
        src, "NUMBERS", (*src.NUMBERS, src.Number("slow.n", "slow", "runs/0/n", 1.0, "{:.0f}"))
    )
    page = fake / "docs" / "page.md"
    page.write_text(page.read_text() + "slow: <!--n:slow.n-->?<!--/n-->\n")
    with pytest.raises(dc.DocsCheckError, match="marker slow.n: no such number"):
        dc.run(True, root=fake, work=tmp_path / "w")  # never measured: nothing to write
    dc.run(True, root=fake, work=tmp_path / "w", slow=True)
    assert "slow: <!--n:slow.n-->7<!--/n-->" in page.read_text()
    path = fake / "docs" / "numbers.json"
    nums = json.loads(path.read_text())
    nums["slow.n"]["value"] = 8.0
    path.write_text(json.dumps(nums))
    assert dc.run(False, root=fake, work=tmp_path / "w").problems == []  # not measured
    dc.run(True, root=fake, work=tmp_path / "w")
    assert json.loads(path.read_text())["slow.n"]["value"] == 8.0  # kept by a plain write
    problems = dc.run(False, root=fake, work=tmp_path / "w", slow=True).problems
    assert len(problems) == 1 and problems[0].startswith("slow.n: measured 7")


HEAD = (
    "Schedule SHA-256 0123456789abcdef; loop rate 1000 Hz; log link 115200 baud = 11520 B/s "
    "(8N1); sample record 16 bytes."
)
PROGRAM_MD = f"""# Identification experiments of rig.toml

{HEAD}

| experiment | runs | log rate (Hz) | B/s | of the link |
|---|---|---|---|---|
| valve | 13 | 200 | 3200 | 28 % |
| volume | 12 | 62.5 | 1000 | 9 % |

| step | experiment | operation | what |
|---|---|---|---|
| 0 | valve | ask | connect the vessel |
"""


def test_the_program_reader_reads_the_rate_table(tmp_path):
    (tmp_path / "program.md").write_text(PROGRAM_MD)
    res = bsrc.read_program(tmp_path, "")
    assert res["valve"] == {"runs": 13, "rate_Hz": 200, "bytes_per_s": 3200, "link_percent": 28}
    assert res["volume"]["rate_Hz"] == 62.5 and "step" not in res
    assert res["link"] == {"bytes_per_s": 11520, "sample_bytes": 16, "full_rate_bytes_per_s": 16000}


def test_markdown_tables():
    tables = reg.markdown_tables(PROGRAM_MD)
    assert [len(t) for t in tables] == [2, 1]
    assert tables[1][0] == {"step": "0", "experiment": "valve", "operation": "ask",
                            "what": "connect the vessel"}  # fmt: skip
    assert reg.markdown_tables("not | a table\n|---|\n") == []  # a header starts with |
    assert reg.markdown_tables("| a | b |\n|---|:-:|\ntext\n") == [[]]  # a table without rows


def test_every_bench_number_has_a_source_and_the_stated_noise():
    """Each number reads a registered source; the wall-clock figures' factor is what
    docs/performance.md states."""
    from tools import docs_bench_numbers as bn

    for num in src.NUMBERS:
        assert num.source in src.SOURCES, num.key
    keys = [n.key for n in src.NUMBERS]
    assert len(keys) == len(set(keys))
    text = " ".join((src.ROOT / "docs" / "performance.md").read_text().split())
    assert f"agree within a factor of {bn.WALL_FACTOR:g} between series" in text
    assert f"need both vCPUs free, within a factor of {bn.PARALLEL_FACTOR:g}" in text
    assert f"agrees within a factor of {bn.RATIO_FACTOR:g}" in text
    factors = (bn.WALL_FACTOR, bn.PARALLEL_FACTOR, bn.RATIO_FACTOR)
    for num in src.NUMBERS:
        if num.factor:  # a time: measured by a slow source (make docs-check-slow), not in CI
            assert num.factor in factors and src.SOURCES[num.source].slow, num.key


def test_a_number_its_source_does_not_give_is_named(fake, tmp_path, monkeypatch):
    """A number whose path is not in its source's output: named; nothing is written."""
    missing = src.Number("fake.gone", "fake", "runs/0/gone", 1.0, "{:.0f}")
    dc.run(True, root=fake, work=tmp_path / "w")
    before = (fake / "docs" / "numbers.json").read_text()
    monkeypatch.setattr(src, "NUMBERS", (*src.NUMBERS, missing))
    with pytest.raises(dc.DocsCheckError, match=r"fake.gone: `fake --out DIR` gave no runs/0/gone"):
        dc.run(True, root=fake, work=tmp_path / "w")
    assert (fake / "docs" / "numbers.json").read_text() == before
    problems = dc.run(False, root=fake, work=tmp_path / "w").problems
    assert len(problems) == 1 and problems[0].startswith("fake.gone: `fake --out DIR` gave no")
