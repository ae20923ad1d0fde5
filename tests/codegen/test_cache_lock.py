"""Parallel runs that miss the same cache entry compute it once (pamgen.core.cache_lock).

Several processes are started at once on one empty cache, each asking for the same derivation
(:func:`pamgen.model.derivation_cache.cached`) or the same object
(:func:`pamgen.codegen.objcache.cached_object`, with a stand-in compiler that logs its calls).
The processes wait for each other after their imports and then ask at the same moment; every
build is slow enough (1 s) for the others to miss the entry while it runs.  In one process:
threads wait for each other too, a child forked inside a locked block does not keep the lock,
and a lock that cannot be had (refused by the file system, or held too long by a stopped
process) lets the block run without it.  With the
lock the build runs once and every process gets its result; with the lock replaced by a no-op
(the control) every process builds, so the test can tell the two apart.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from pamgen.core import cache_lock
from pamgen.core.cache_lock import entry_lock
from tests.support.sil_support import ROOT

N_PROCESSES = 3

BARRIER = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    _gate = Path(os.environ["LOCK_TEST_GATE"])
    (_gate / f"ready-{os.getpid()}").touch()
    while len(list(_gate.iterdir())) < int(os.environ["LOCK_TEST_N"]):
        time.sleep(0.005)
    """
)

DERIVE = textwrap.dedent(
    """
    import contextlib, os, sys, time
    from pathlib import Path
    if sys.argv[2] == "nolock":
        import pamgen.core.cache_lock as cl
        cl.entry_lock = lambda path: contextlib.nullcontext()
    from pamgen.model.derivation_cache import cached
    log = Path(sys.argv[1])

    def build():
        with open(log, "a") as fh:
            fh.write(f"{os.getpid()}\\n")
        time.sleep(1.0)
        return {"value": 42}

    exec(sys.argv[3])  # the barrier: every process asks at the same moment
    print(cached("lock-probe", [], build, packages=())["value"])
    """
)

COMPILE = textwrap.dedent(
    """
    import contextlib, sys
    from pathlib import Path
    if sys.argv[2] == "nolock":
        import pamgen.core.cache_lock as cl
        cl.entry_lock = lambda path: contextlib.nullcontext()
    from pamgen.codegen.objcache import cached_object
    exec(sys.argv[5])  # the barrier
    print(cached_object(sys.argv[3], ["-O2"], Path(sys.argv[4])).read_text())
    """
)

#: a compiler that logs its call, takes 0.5 s and writes the source as the "object"
FAKE_CC = textwrap.dedent(
    """\
    #!/bin/sh
    if [ "$1" = "--version" ]; then echo "fake-cc 1"; exit 0; fi
    echo $$ >> "$FAKE_CC_LOG"
    sleep 1
    while [ $# -gt 0 ]; do
      case "$1" in
        -o) out="$2"; shift ;;
        *.c) src="$1" ;;
      esac
      shift
    done
    cat "$src" > "$out"
    """
)


def _run_parallel(script: str, args: list[str], env: dict[str, str]) -> list[str]:
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script, *args],
            env=env,
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(N_PROCESSES)
    ]
    outs = []
    try:
        for p in procs:
            out, err = p.communicate(timeout=60)
            assert p.returncode == 0, err
            outs.append(out.strip())
    finally:
        for p in procs:
            p.kill()
    return outs


def _env(tmp: Path, **extra: str) -> dict[str, str]:
    gate = tmp / "gate"
    gate.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("PAMGEN_")}
    env.update(
        PAMGEN_CACHE_DIR=str(tmp / "cache"),
        LOCK_TEST_GATE=str(gate),
        LOCK_TEST_N=str(N_PROCESSES),
        **extra,
    )
    return env


@pytest.mark.parametrize("mode", ["lock", "nolock"])
def test_a_derivation_missed_by_parallel_runs_is_derived_once(tmp_path, mode):
    log = tmp_path / "builds.log"
    outs = _run_parallel(DERIVE, [str(log), mode, BARRIER], _env(tmp_path))
    assert outs == ["42"] * N_PROCESSES
    builds = log.read_text().split()
    if mode == "lock":
        assert len(builds) == 1, builds
    else:  # the control: without the lock every process derives
        assert len(builds) == N_PROCESSES, builds


@pytest.mark.parametrize("mode", ["lock", "nolock"])
def test_an_object_missed_by_parallel_runs_is_compiled_once(tmp_path, mode):
    cc = tmp_path / "fake-cc"
    cc.write_text(FAKE_CC)
    cc.chmod(0o755)
    src = tmp_path / "probe.c"
    src.write_text("int pam_probe(void) { return 1; }\n")
    log = tmp_path / "compiles.log"
    env = _env(tmp_path, FAKE_CC_LOG=str(log))
    outs = _run_parallel(COMPILE, ["-", mode, str(cc), str(src), BARRIER], env)
    assert outs == [src.read_text().strip()] * N_PROCESSES
    compiles = log.read_text().split()
    if mode == "lock":
        assert len(compiles) == 1, compiles
    else:
        assert len(compiles) == N_PROCESSES, compiles


def _held_elsewhere(entry: Path) -> bool:
    """Whether another process holds the entry's lock (a child probes it without waiting)."""
    probe = (
        "import fcntl, os, sys\n"
        "fd = os.open(sys.argv[1], os.O_RDONLY)\n"
        "try:\n    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\nexcept BlockingIOError:\n"
        "    sys.exit(1)\n"
    )
    res = subprocess.run([sys.executable, "-c", probe, f"{entry}.lock"], check=False)
    return res.returncode == 1


def test_threads_of_one_process_wait_for_each_other(tmp_path):
    entry, inside, overlap = tmp_path / "entry", [], []

    def work() -> None:
        with entry_lock(entry):
            inside.append(1)
            overlap.append(len(inside))
            time.sleep(0.2)
            inside.pop()

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert overlap == [1, 1, 1]


@pytest.mark.skipif(not hasattr(os, "fork"), reason="fork only")
def test_a_child_forked_inside_the_block_does_not_keep_the_lock(tmp_path):
    entry = tmp_path / "entry"
    with entry_lock(entry):
        assert _held_elsewhere(entry)
        pid = os.fork()
        if pid == 0:  # the child: outlives the parent's block
            time.sleep(3.0)
            os._exit(0)
    try:
        assert not _held_elsewhere(entry)  # released with the block, the child still running
    finally:
        os.waitpid(pid, 0)


def test_a_lock_that_cannot_be_had_lets_the_block_run(tmp_path, monkeypatch):
    entry = tmp_path / "entry"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, os, sys, time\n"
            "fd = os.open(sys.argv[1], os.O_RDONLY | os.O_CREAT)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\nprint('held', flush=True)\ntime.sleep(30)\n",
            f"{entry}.lock",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        t0 = time.monotonic()
        with entry_lock(entry, wait_limit_s=0.3):  # a holder that does not finish
            waited = time.monotonic() - t0
        assert 0.3 <= waited < 5.0
    finally:
        holder.kill()
        holder.wait()

    def refuse(fd: int, op: int) -> None:
        raise OSError(37, "No locks available")

    monkeypatch.setattr(cache_lock.fcntl, "flock", refuse)
    ran = []
    with entry_lock(tmp_path / "other"):  # a file system without locks
        ran.append(1)
    assert ran == [1]
    missing = tmp_path / "no-such-dir" / "entry"  # no lock file can be created (even as root)
    with entry_lock(missing):
        ran.append(2)
    assert ran == [1, 2] and not missing.parent.exists()
