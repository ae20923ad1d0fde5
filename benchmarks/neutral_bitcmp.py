"""Compare two generated controllers bit for bit on a fixed input sequence (issue 16).

Usage: ``.venv/bin/python -m benchmarks.neutral_bitcmp OLD_GENERATED_DIR [NEW_GENERATED_DIR]``
(``NEW`` defaults to ``generated/``); e.g. ``OLD`` from ``git worktree add /tmp/old main``.
Builds ``benchmarks/bench_neutral_bitcmp.c`` against both in double and in float and prints
whether the outputs (20,000 samples, hex floats) are identical.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCES = ("pam_params.c", "pam_gains.c", "pam_controller.c", "pam_envelope.c", "pam_traj.c")


def outputs(gen: Path, flags: list[str], tmp: Path) -> bytes:
    """stdout of the driver built against ``gen``."""
    exe = tmp / f"drv{abs(hash((str(gen), *flags)))}"
    cmd = ["cc", "-std=c99", "-O2", *flags, f"-I{gen}", str(HERE / "bench_neutral_bitcmp.c")]
    subprocess.run([*cmd, *(str(gen / s) for s in SOURCES), "-lm", "-o", str(exe)], check=True)
    return subprocess.run([str(exe)], check=True, capture_output=True).stdout


def main() -> int:
    """Print the comparison; exit 1 if a build's outputs differ."""
    old = Path(sys.argv[1])
    new = Path(sys.argv[2]) if len(sys.argv) > 2 else HERE.parent / "generated"
    bad = 0
    with tempfile.TemporaryDirectory() as t:
        for name, flags in (("double", []), ("float", ["-DPAM_USE_FLOAT"])):
            a, b = outputs(old, flags, Path(t)), outputs(new, flags, Path(t))
            same = a == b
            bad += not same
            n = len(a.splitlines())
            print(f"{name}: {n} samples, " + ("identical" if same else "DIFFERENT"))
    return int(bad > 0)


if __name__ == "__main__":
    raise SystemExit(main())
