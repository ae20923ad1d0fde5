"""``pamgen reidentify`` under resource faults, repeated: tracebacks and staging paths counted.

Each run is ``pamgen reidentify data/example_rig`` in a child process with one fault set before
it starts: a file-size limit (``RLIMIT_FSIZE``), an address-space limit (``RLIMIT_AS``) or a full
disk (a tmpfs of the given size in a private mount namespace, ``unshare -m``; root only).
Printed per fault: the runs, how many printed a traceback, how many named a staging path
(``.NAME.new-<pid>-...``), and the last error line.

Usage::

    .venv/bin/python -m benchmarks.reidentify_faults [--pythonpath DIR] [--runs N]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STAGING = re.compile(r"\.[^/\s]+\.new-\d+-")
#: a run without an answer by then hangs, s
HANG_S = 300.0
FAULTS = (
    ("fsize", 200_000),
    ("fsize", 60_000),
    ("as", 200 << 20),
    ("as", 400 << 20),
    ("disk", "1500k"),
)


def run(kind: str, value: int | str, pythonpath: str | None) -> tuple[bool, bool, int, str]:
    """(traceback, staging path named, exit code, last line) of one faulted run."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result"
        cmd = [
            sys.executable,
            "-m",
            "pamgen.cli.main",
            "reidentify",
            str(REPO / "data" / "example_rig"),
        ]
        cmd += ["--out", str(out), "-q"]
        if kind == "disk":
            mnt = Path(tmp)
            inner = " ".join(f"'{c}'" for c in cmd)
            cmd = [
                "unshare",
                "-m",
                "sh",
                "-c",
                f"mount -t tmpfs -o size={value} tmpfs {mnt} && {inner}",
            ]

        def limit() -> None:
            if kind == "fsize":
                resource.setrlimit(resource.RLIMIT_FSIZE, (int(value), int(value)))
            elif kind == "as":
                resource.setrlimit(resource.RLIMIT_AS, (int(value), int(value)))

        env = dict(os.environ)
        if pythonpath:
            env["PYTHONPATH"] = pythonpath
        try:
            res = subprocess.run(
                cmd, capture_output=True, text=True, preexec_fn=limit, env=env, cwd=tmp,
                timeout=HANG_S, check=False,
            )  # fmt: skip
        except subprocess.TimeoutExpired:
            return False, False, -1, f"no answer within {HANG_S:g} s (a hang)"
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        last = next(
            (ln for ln in reversed(lines) if ln.startswith("error")), lines[-1] if lines else ""
        )
        return "Traceback" in res.stderr, bool(STAGING.search(res.stderr)), res.returncode, last


def main() -> int:
    """Print one line per fault."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pythonpath", help="a directory with another pamgen (the 'before')")
    ap.add_argument("--runs", type=int, default=4)
    args = ap.parse_args()
    for kind, value in FAULTS:
        n = args.runs if kind == "fsize" else 1  # the other faults fail the same way each time
        rows = [run(kind, value, args.pythonpath) for _ in range(n)]
        tb = sum(r[0] for r in rows)
        st = sum(r[1] for r in rows)
        codes = sorted({r[2] for r in rows})
        print(
            f"{kind} {value}: {len(rows)} runs, {tb} with a traceback, {st} naming a staging "
            f"path, exit {codes}; {rows[-1][3][:220]}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
