"""``pam_traj_replan`` on the Cortex-M4F over its documented input domain (target report).

The cases are :func:`pamgen.model.traj_domain.domain_cases` (seeded: uniform over the
documented ranges, log-uniform limits, rig moves, every corner), written as float32 records for
``plans.elf`` (``port/cortex_m4/plans.c``), which times each case with SysTick under
``-icount shift=0``.  Two passes keep it quick and exact where it matters: every case with 4
repetitions (each count within 10 instructions), then the cases whose upper bound reaches the
largest lower bound again with 40 repetitions (exact); the worst of those is the worst case.
Its inputs are replayed under QEMU's exec trace: the exact count (the check) and its cycles
from the documented Cortex-M4 cycle counts (:mod:`cycles`).

The target's float plans are checked on the way: every entry finite, the largest magnitude,
and the validity flag against the double planner (the CasADi function the C is printed from).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools.cycles import trace_cycles
from pamgen.firmware_c.tools.exec_trace import calls, exec_trace
from pamgen.firmware_c.tools.fwtools import Function, run_qemu
from pamgen.model import trajectory as tj
from pamgen.model.traj_domain import CLASSES, domain_cases

#: seed of the report's cases
SEED = 31
#: repetitions of the two passes (40: one SysTick count = 40 instructions, so exact)
REPS_SCAN, REPS_EXACT = 4, 40


def _write_cases(rows: np.ndarray, path: Path) -> Path:
    path.write_bytes(np.asarray(rows, "<f4").tobytes())
    return path


def _run(elf: Path, cases: Path, reps: int, plans: Path | None) -> tuple[dict, np.ndarray]:
    args = (str(cases), str(reps), *((str(plans),) if plans else ()))
    res = run_qemu(elf, args, timeout=900)
    if res.returncode != 0:
        raise RuntimeError(f"plans failed ({res.returncode}):\n{res.stdout[-3000:]}{res.stderr}")
    lines = res.stdout.splitlines()
    head = next(ln for ln in lines if ln.startswith("plans "))
    hdr = {k: int(v) for k, v in (kv.split("=") for kv in head.split()[1:])}
    counts = np.array([int(ln.split()[2]) for ln in lines if ln.startswith("c ")])
    return hdr, counts


def _instructions(hdr: dict, counts: np.ndarray, body_empty: int) -> np.ndarray:
    reps, ipc = hdr["reps"], hdr["instr_per_count"]
    return (counts - hdr["empty_counts"] * reps / hdr["empty_reps"]) * ipc / reps + body_empty


def double_plans(rows: np.ndarray) -> np.ndarray:
    """The double planner (CasADi, the function the C is printed from) on every row."""
    n = len(rows)
    now = np.vstack([rows[:, 0], rows[:, 1], rows[:, 2], np.zeros(n)])
    f = tj.build_traj_replan().map(n)
    return np.asarray(f(now, *(rows[:, i][None, :] for i in range(3, 7)))).T


def measure_plans(
    elf: Path,
    funcs: dict[str, Function],
    trace: bool,
    seed: int = SEED,
    counts: dict[str, int] | None = None,
) -> dict:
    """The planner's figures over the domain cases (see the module docstring).

    ``counts``: rows per drawn class instead of :data:`pamgen.model.traj_domain.DEFAULT_COUNTS`.
    """
    rows, labels = domain_cases(seed, counts)
    rows32 = rows.astype("<f4").astype(float)
    body = len(funcs["empty_replan"].insns)
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        hdr, counts = _run(elf, _write_cases(rows, t / "cases.bin"), REPS_SCAN, t / "plans.bin")
        plans = np.frombuffer((t / "plans.bin").read_bytes(), "<f4").reshape(len(rows), -1)
        scan = _instructions(hdr, counts, body)
        half = hdr["instr_per_count"] / REPS_SCAN  # a count is within one count either way
        cand = np.nonzero(scan + half >= (scan - half).max())[0]
        hdr2, counts2 = _run(elf, _write_cases(rows[cand], t / "worst.bin"), REPS_EXACT, None)
        exact = _instructions(hdr2, counts2, body)
        w = int(cand[int(np.argmax(exact))])
        worst = {"case": w, "class": str(labels[w]), "inputs": rows32[w].tolist(),
                 "instructions": float(exact.max())}  # fmt: skip
        if trace:
            pcs = exec_trace(
                elf, ("--trace", str(_write_cases(rows[w : w + 1], t / "one.bin")), "1")
            )
            (call,) = calls(pcs, funcs, "pam_traj_replan")
            worst["exact"] = len(call)
            worst["cycles"] = trace_cycles(call, funcs)
    scan[cand] = exact  # the candidates' exact figures replace their scan
    ref = double_plans(rows)
    finite = np.isfinite(plans).all(axis=1)
    by_class = {}
    for c in CLASSES:
        m = labels == c
        by_class[c] = {
            "cases": int(m.sum()),
            "median": float(np.median(scan[m])),
            "max": float(scan[m].max()),
            "valid": int((plans[m, -1] == 1.0).sum()),
        }
    return {
        "seed": seed,
        "cases": int(len(rows)),
        "reps_scan": REPS_SCAN,
        "reps_exact": REPS_EXACT,
        "exact_candidates": int(len(cand)),
        "median": float(np.median(scan)),
        "p99": float(np.percentile(scan, 99)),
        "max": worst["instructions"],
        "worst": worst,
        "by_class": by_class,
        "float_plans_finite": int(finite.sum()),
        "float_plan_max_abs": float(np.abs(plans[finite]).max()),
        "valid_float": int((plans[:, -1] == 1.0).sum()),
        "valid_double": int((ref[:, -1] == 1.0).sum()),
        "valid_disagree": int((plans[:, -1] != ref[:, -1]).sum()),
    }
