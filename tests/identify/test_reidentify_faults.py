"""``pamgen reidentify`` under resource faults: a clear error naming the user's paths, never a
traceback (issue 27).

The faults are real: a file-size limit (``RLIMIT_FSIZE``) and an address-space limit
(``RLIMIT_AS``) set in the child before it starts, a full disk (a tiny tmpfs in a private mount
namespace, where ``unshare`` allows one).  The race behind the worker's thread traceback (its
sending thread writing into a pipe ``cancel`` closes) is tested directly, many times.
"""

from __future__ import annotations

import os
import re
import resource
import shutil
import subprocess
import sys
import threading
import time

import pytest

from pamgen.core.background import Worker
from tests.support.sil_support import ROOT

DATA = ROOT / "data" / "example_rig"
#: a staging directory's name (pamgen.codegen.outdir.staging_dir)
STAGING = re.compile(r"\.[^/\s]+\.new-\d+-")


def _reidentify(out, preexec=None, wrap=None, timeout=600):
    cmd = [
        sys.executable,
        "-m",
        "pamgen.cli.main",
        "reidentify",
        str(DATA),
        "--out",
        str(out),
        "-q",
    ]
    if wrap:
        cmd = wrap(cmd)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run(
        cmd, capture_output=True, text=True, preexec_fn=preexec, timeout=timeout, env=env,
        cwd=ROOT, check=False,
    )  # fmt: skip


def _assert_clean_failure(res, out) -> None:
    assert "Traceback" not in res.stderr, res.stderr
    assert res.returncode in (1, 2), res.stderr
    errs = [ln for ln in res.stderr.splitlines() if ln.startswith("error: ")]
    assert errs, res.stderr
    assert not STAGING.search(res.stderr), res.stderr  # no staging path, the user's
    assert "nothing was overwritten" in res.stderr


def _limit(kind: int, value: int):
    def set_limit() -> None:
        resource.setrlimit(kind, (value, value))

    return set_limit


@pytest.mark.parametrize("limit", [60_000])
def test_file_size_limit(tmp_path, limit):
    """A file-size limit hits the generated sources or the report: an error naming --out."""
    out = tmp_path / "result"
    res = _reidentify(out, _limit(resource.RLIMIT_FSIZE, limit))
    _assert_clean_failure(res, out)
    assert str(out) in res.stderr and "File too large" in res.stderr
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name != "result"]


@pytest.mark.parametrize("mib", [200])
def test_address_space_limit(tmp_path, mib):
    """Below the minimum: refused before anything loads (SciPy's BLAS would never finish)."""
    out = tmp_path / "result"
    res = _reidentify(out, _limit(resource.RLIMIT_AS, mib << 20), timeout=300)
    assert "Traceback" not in res.stderr, res.stderr
    assert res.returncode == 1, res.stderr
    assert "address-space limit" in res.stderr and f"{mib} MiB" in res.stderr


def _unshare_available() -> bool:
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return False
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
        check=False,
    )
    return probe.returncode == 0


@pytest.mark.skipif(not _unshare_available(), reason="no private mount namespace for a tmpfs")
@pytest.mark.parametrize("size", ["1500k"])
def test_full_disk(tmp_path, size):
    """A full disk in the worker's stages (report, loop analysis): an error naming --out."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    out = mnt / "result"

    def wrap(cmd):
        inner = " ".join(f"'{c}'" for c in cmd)
        return [
            "unshare",
            "-m",
            "sh",
            "-c",
            f"mount -t tmpfs -o size={size} tmpfs {mnt} && {inner}",
        ]

    res = _reidentify(out, wrap=wrap)
    _assert_clean_failure(res, out)
    assert str(out) in res.stderr and "No space left on device" in res.stderr


def _slow_prepare() -> None:
    time.sleep(30.0)  # the worker does not read its pipe while it prepares


def test_cancel_while_a_task_is_sent_is_no_thread_traceback():
    """A task larger than the pipe is being sent when the worker is cancelled: no exception
    escapes the sending thread (it used to raise TypeError from the closed handle)."""
    caught: list[BaseException] = []
    old = threading.excepthook
    threading.excepthook = lambda args: caught.append(args.exc_value)
    try:
        for _ in range(6):
            w = Worker(_slow_prepare)
            if not w.forked:
                pytest.skip("no forked worker here (one core or PAMGEN_NO_BACKGROUND)")
            w.submit(len, b"x" * (4 << 20))  # far beyond a pipe's 64 KiB: the write blocks
            time.sleep(0.05)
            w.cancel()
    finally:
        threading.excepthook = old
    assert caught == []


@pytest.mark.parametrize(
    "exc,text",
    [
        (MemoryError("std::bad_alloc"), "out of memory (std::bad_alloc)"),
        (
            ImportError("failed to map segment from shared object", name="scipy"),
            "cannot load scipy",
        ),
    ],
)
def test_memory_and_import_errors_are_errors_not_tracebacks(monkeypatch, capsys, exc, text):
    import pamgen.cli.gains as gains_cli
    from pamgen.cli.main import main

    def boom(args):
        raise exc

    monkeypatch.setattr(gains_cli, "run", boom)
    assert main(["gains"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and text in err and "Traceback" not in err
