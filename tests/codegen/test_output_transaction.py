"""Transactional output (pamgen.codegen.outdir, ``pamgen generate``): never lose a file, one atomic
switch.

The end-to-end cases run ``pamgen.cli.main.main`` in-process (a crash is simulated by a
``BaseException`` raised from the step hook of :func:`pamgen.codegen.outdir.publish`, and once for
real by ``os._exit`` in a subprocess); the unit cases drive :func:`pamgen.codegen.outdir.publish` on
small fake outputs, which takes milliseconds instead of a generation.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pamgen.cli.main import main
from pamgen.codegen import outdir
from tests.support.sil_support import PARAMS_FILE, ROOT

GEN = ("pamgen generate",)


class SimulatedCrash(BaseException):
    """Stands for the process dying at a step (finally blocks still run: the harder case)."""


def digests(d: Path) -> dict[str, str]:
    return {
        p.relative_to(d).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file()
    }


def fake_output(d: Path, files: dict[str, str], generator: str = "pamgen generate") -> Path:
    """A directory as a generator writes it: the files and a MANIFEST.json with their digests."""
    d.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text)
    man = {
        "generator": generator,
        "files": {n: hashlib.sha256(t.encode()).hexdigest() for n, t in files.items()},
    }
    (d / "MANIFEST.json").write_text(json.dumps(man))
    return d


def staged(out: Path, files: dict[str, str]) -> Path:
    tmp = outdir.staging_dir(out, "pamgen generate")
    fake_output(tmp, files)
    return tmp


def leftovers(parent: Path, out: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{out.name}."))


def generate(out: Path, capsys) -> tuple[int, str]:
    code = main(["generate", "--params", str(PARAMS_FILE), "--out", str(out)])
    return code, capsys.readouterr().err


_RENDERED: dict[tuple, dict[str, str]] = {}


@pytest.fixture(autouse=True)
def cached_rendering(monkeypatch):
    """Render the reference sources once per worker: these tests are about the file system."""
    import pamgen.codegen.emit

    real = pamgen.codegen.emit.render_sources

    def cached(params, name, prefix="pam", *args, **kwargs):
        key = (repr(params), name, prefix)
        if key not in _RENDERED:
            _RENDERED[key] = real(params, name, prefix, *args, **kwargs)
        return dict(_RENDERED[key])

    monkeypatch.setattr(pamgen.codegen.emit, "render_sources", cached)


@pytest.fixture
def hook(monkeypatch):
    """Set the step hook of publish: ``hook(step, action)``."""

    def install(step: str, action) -> None:
        monkeypatch.setattr(outdir, "_step_hook", lambda s: action() if s == step else None)

    return install


@pytest.fixture(params=["exchange", "fallback"])
def mode(request, monkeypatch):
    """Run a test with RENAME_EXCHANGE and with the documented two-rename fallback."""
    if request.param == "fallback":
        monkeypatch.setattr(outdir, "exchange", lambda a, b: False)
    return request.param


def test_rename_exchange_is_used_on_this_system(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    (b / "x").write_text("b")
    if not outdir.exchange(a, b):
        pytest.skip("renameat2(RENAME_EXCHANGE) not supported here: the fallback is tested")
    assert (a / "x").read_text() == "b" and (b / "x").read_text() == "a"


# ------------------------------------------------------------------- end to end (generate)
def test_file_created_while_generate_renders_is_kept(tmp_path, capsys, monkeypatch):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    import pamgen.codegen.emit

    real = pamgen.codegen.emit.render_sources

    def render_and_meddle(*a, **k):
        (out / "notes.txt").write_text("mine")  # the user writes while pamgen renders
        return real(*a, **k)

    monkeypatch.setattr(pamgen.codegen.emit, "render_sources", render_and_meddle)
    code, err = generate(out, capsys)
    assert code == 2 and "notes.txt" in err and "Traceback" not in err
    assert (out / "notes.txt").read_text() == "mine"
    assert {k: v for k, v in digests(out).items() if k != "notes.txt"} == before
    assert leftovers(tmp_path, out) == []


def test_file_created_just_before_the_switch_is_kept(tmp_path, capsys, hook, mode):
    """After the last check, before the rename: the file lands in the old output; undone."""
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    hook("unmarked", lambda: (out / "late.txt").write_text("mine"))
    code, err = generate(out, capsys)
    assert code == 2 and "appeared" in err and "late.txt" in err, err
    assert (out / "late.txt").read_text() == "mine"
    assert {k: v for k, v in digests(out).items() if k != "late.txt"} == before
    assert leftovers(tmp_path, out) == []


def test_crash_between_renames_is_recovered(tmp_path, capsys, hook, monkeypatch):
    """Fallback path: a crash after NAME -> .NAME.old-* leaves no NAME; the next run restores."""
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    monkeypatch.setattr(outdir, "exchange", lambda a, b: False)

    def crash():
        raise SimulatedCrash

    hook("renamed-old", crash)
    with pytest.raises(SimulatedCrash):
        generate(out, capsys)
    assert not out.exists()
    assert any(n.startswith(".gen.old-") for n in leftovers(tmp_path, out))
    # the next run (hook gone) first renames the old output back, then replaces it
    monkeypatch.setattr(outdir, "_step_hook", lambda s: None)
    files = {p.name for p in tmp_path.iterdir()}
    res = outdir.recover_stale(out, GEN)
    assert any("recovered" in n for n in res), res
    assert digests(out) == before
    assert leftovers(tmp_path, out) == []
    assert {p.name for p in tmp_path.iterdir()} <= files | {"gen"}


@pytest.mark.parametrize("step", ["checked-stale", "unmarked", "exchanged"])
def test_crash_at_any_step_leaves_an_output_and_is_cleaned(
    tmp_path, capsys, hook, monkeypatch, step
):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0

    def crash():
        raise SimulatedCrash

    hook(step, crash)
    with pytest.raises(SimulatedCrash):
        generate(out, capsys)
    assert (out / "MANIFEST.json").is_file()  # old or new, complete
    assert not outdir.foreign_entries(out, outdir.read_manifest(out, GEN))
    monkeypatch.setattr(outdir, "_step_hook", lambda s: None)
    code, err = generate(out, capsys)
    assert code == 0, err
    assert leftovers(tmp_path, out) == []


def test_real_crash_in_a_subprocess_is_recovered(tmp_path, capsys):
    """os._exit between the two renames of the fallback: no finally, no cleanup at all."""
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    script = textwrap.dedent(
        f"""
        import os, sys
        from pamgen.codegen import outdir
        from pamgen.codegen.generate import generate
        outdir.exchange = lambda a, b: False
        outdir._step_hook = lambda s: os._exit(70) if s == "renamed-old" else None
        generate({str(PARAMS_FILE)!r}, {str(out)!r})
        """
    )
    res = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 70, res.stderr
    assert not out.exists()
    assert len(leftovers(tmp_path, out)) == 2  # .gen.old-* and the unpublished .gen.new-*
    code, err = generate(out, capsys)
    assert code == 0, err
    assert "recovered" in err
    assert digests(out).keys() == before.keys()
    assert leftovers(tmp_path, out) == []


# ------------------------------------------------------------------------ permissions
def test_read_only_output_is_refused_even_for_root(tmp_path, capsys):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    out.chmod(0o555)
    try:
        code, err = generate(out, capsys)
        assert code == 2 and "read-only" in err and "555" in err
        assert stat.S_IMODE(out.stat().st_mode) == 0o555
        assert digests(out) == before
    finally:
        out.chmod(0o755)


def test_read_only_file_is_refused(tmp_path, capsys):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    (out / "pam_gains.h").chmod(0o444)
    code, err = generate(out, capsys)
    assert code == 2 and "pam_gains.h (mode 444)" in err


def test_modes_are_preserved(tmp_path, capsys):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    out.chmod(0o750)
    (out / "pam_gains.c").chmod(0o640)
    assert generate(out, capsys)[0] == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o750
    assert stat.S_IMODE((out / "pam_gains.c").stat().st_mode) == 0o640


def test_edited_generated_file_is_refused(tmp_path, capsys):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    with open(out / "pam_gains.c", "a") as f:
        f.write("/* my fix */\n")
    code, err = generate(out, capsys)
    assert code == 2 and "pam_gains.c (modified since pamgen wrote it)" in err
    assert (out / "pam_gains.c").read_text().endswith("/* my fix */\n")


# ------------------------------------------------------------------------- OS errors
@pytest.mark.parametrize(
    "target,reason",
    [
        ("/proc/pamgen-x", "No such file or directory"),
        ("/sys/pamgen-x", "Operation not permitted"),
        ("LONG", "File name too long"),
    ],
)
def test_os_errors_exit_2(tmp_path, capsys, target, reason):
    out = tmp_path / ("a" * 300) if target == "LONG" else Path(target)
    code, err = generate(out, capsys)
    assert code == 2, err
    assert err.startswith("error: --out ") and reason in err and "Traceback" not in err


def test_read_only_parent_exit_2(tmp_path, capsys, monkeypatch):
    parent = tmp_path / "ro"
    parent.mkdir()
    if os.geteuid() != 0:  # a real read-only directory (root writes it anyway)
        parent.chmod(0o555)
    else:

        def refuse(*a, **k):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(parent))

        monkeypatch.setattr(outdir.tempfile, "mkdtemp", refuse)
    try:
        code, err = generate(parent / "gen", capsys)
    finally:
        parent.chmod(0o755)
    assert code == 2 and "--out" in err and "Traceback" not in err
    assert os.strerror(errno.EROFS) in err or os.strerror(errno.EACCES) in err
    assert list(parent.iterdir()) == []


def test_no_space_left_exit_2_and_nothing_changes(tmp_path, capsys, monkeypatch):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    real = Path.write_text
    calls = {"n": 0}

    def full_disk(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:  # some files are written, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full_disk)
    code, err = generate(out, capsys)
    assert code == 2 and "No space left on device" in err, err
    assert digests(out) == before
    assert leftovers(tmp_path, out) == []


# ----------------------------------------------------------- publish on fake outputs
def test_stale_staging_of_a_dead_process_is_removed(tmp_path):
    out = fake_output(tmp_path / "gen", {"a.c": "a"})
    dead = tmp_path / ".gen.new-999999999-x"
    dead.mkdir()
    (dead / outdir.STAGING_MARK).write_text("{}")
    (dead / "half.c").write_text("int")
    new = staged(out, {"a.c": "b"})
    notes = outdir.publish(new, out, GEN, "test")
    assert any(".gen.new-999999999-x" in n for n in notes)
    assert (out / "a.c").read_text() == "b"
    assert leftovers(tmp_path, out) == []


def test_stale_staging_of_a_live_process_is_left_alone(tmp_path):
    out = tmp_path / "gen"
    live = tmp_path / f".gen.new-{os.getppid()}-x"
    live.mkdir()
    (live / outdir.STAGING_MARK).write_text("{}")
    outdir.publish(staged(out, {"a.c": "a"}), out, GEN, "test")
    assert live.is_dir() and (live / outdir.STAGING_MARK).exists()


def test_stale_old_output_with_a_foreign_file_is_kept(tmp_path):
    out = fake_output(tmp_path / "gen", {"a.c": "a"})
    old = fake_output(tmp_path / ".gen.old-999999999", {"a.c": "old"})
    (old / "mine.txt").write_text("mine")
    with pytest.warns(outdir.OutputWarning, match="mine.txt"):
        outdir.publish(staged(out, {"a.c": "b"}), out, GEN, "test")
    assert (old / "mine.txt").read_text() == "mine"
    assert not (old / "a.c").exists()  # pamgen's own file went, the foreign one stayed


def test_file_created_during_removal_survives(tmp_path, hook):
    """Between the verification and the removal of the old output: rmdir refuses, kept."""
    out = fake_output(tmp_path / "gen", {"a.c": "a", "b.c": "b"})
    new = staged(out, {"a.c": "new"})
    real = outdir.remove_owned

    def meddle(d, files, verify=True, leftovers=False):
        (d / "late.txt").write_text("mine")
        return real(d, files, verify, leftovers)

    hook("exchanged", lambda: None)
    outdir.remove_owned = meddle
    try:
        with pytest.warns(outdir.OutputWarning, match="late.txt"):
            outdir.publish(new, out, GEN, "test")
    finally:
        outdir.remove_owned = real
    kept = [p for p in tmp_path.iterdir() if (p / "late.txt").exists()]
    assert len(kept) == 1 and (kept[0] / "late.txt").read_text() == "mine"
    assert (out / "a.c").read_text() == "new"


def test_symlink_and_fifo_in_output_are_foreign(tmp_path):
    out = fake_output(tmp_path / "gen", {"a.c": "a"})
    os.symlink("/etc/passwd", out / "link")
    os.mkfifo(out / "pipe")
    with pytest.raises(outdir.OutputError, match="link.*pipe|pipe.*link"):
        outdir.publish(staged(out, {"a.c": "b"}), out, GEN, "test")
    assert (out / "a.c").read_text() == "a" and (out / "link").is_symlink()


def test_output_of_another_generator_is_refused(tmp_path):
    out = fake_output(tmp_path / "gen", {"a.c": "a"}, generator="pamgen reidentify")
    with pytest.raises(outdir.OutputError, match="not written by"):
        outdir.publish(staged(out, {"a.c": "b"}), out, GEN, "test")


def test_nested_outputs_are_removed_by_digest(tmp_path):
    files = {"generated/a.c": "a", "report/r.md": "r", "summary.md": "s"}
    out = fake_output(tmp_path / "re", files, generator="pamgen reidentify")
    new = outdir.staging_dir(out, "pamgen reidentify")
    fake_output(new, {"generated/a.c": "b"}, generator="pamgen reidentify")
    outdir.publish(new, out, ("pamgen reidentify",), "test")
    assert digests(out).keys() == {"generated/a.c", "MANIFEST.json"}
    assert leftovers(tmp_path, out) == []


def test_force_replaces_edited_files_but_never_foreign_ones(tmp_path, capsys):
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    with open(out / "pam_gains.c", "a") as f:
        f.write("/* merged by git */\n")
    args = ["generate", "--params", str(PARAMS_FILE), "--out", str(out), "--force"]
    assert main(args) == 0
    assert not (out / "pam_gains.c").read_text().endswith("/* merged by git */\n")
    (out / "mine.txt").write_text("mine")
    assert main(args) == 2
    assert "mine.txt" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "mine"


def test_build_leftovers_are_named_and_replaced_with_force(tmp_path, capsys):
    """Objects and analyser dumps of the generated files (a build in place): refused, named,
    with the command that clears them; --force replaces them; a foreign file is still refused."""
    out = tmp_path / "gen"
    assert generate(out, capsys)[0] == 0
    before = digests(out)
    made = ["pam_controller.o", "pam_gains.d", "examples/main.o", "pam_traj.c.dump"]
    for name in made:
        (out / name).write_bytes(b"\x7fELF build product")
    code, err = generate(out, capsys)
    assert code == 2 and "build leftovers" in err and "Traceback" not in err
    assert all(name in err for name in made) and "rm -f" in err and "--force" in err
    assert digests(out) == {**before, **{n: digests(out)[n] for n in made}}  # nothing touched
    res = main(["generate", "--params", str(PARAMS_FILE), "--out", str(out), "--force", "-q"])
    assert res == 0
    assert digests(out) == before and leftovers(tmp_path, out) == []
    (out / "pam_controller.o").write_bytes(b"object")
    (out / "notes.o").write_text("mine: no generated notes.c")  # not a product of a listed file
    capsys.readouterr()
    assert main(["generate", "--params", str(PARAMS_FILE), "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "notes.o" in err and (out / "notes.o").read_text().startswith("mine")


def test_build_leftover_recognition():
    files = {"pam_controller.c": "x", "examples/main.c": "y", "pam_types.h": "z"}
    yes = ["pam_controller.o", "examples/main.o", "pam_controller.su", "pam_types.h.dump"]
    no = ["pam_other.o", "main.o", "pam_controller.c.bak", "pam_types.o", "notes.txt"]
    assert all(outdir.is_build_leftover(f, files) for f in yes)
    assert not any(outdir.is_build_leftover(f, files) for f in no)
