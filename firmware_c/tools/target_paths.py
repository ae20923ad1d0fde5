"""Every path of ``pam_ctrl_step`` on the Cortex-M4F: instructions, cycles and painted stack.

``paths.elf`` (``port/cortex_m4/paths.c``) runs the fig5 closed loop once per scenario, each with
one injected fault: at the sensors (NaN, zero, out-of-range, spikes, jumps, a frozen or stuck
reading, a gain) or at the step's inputs (a non-finite position, a reference outside the range,
a corrupted state).  In every sample of a scenario's timing windows it measures the step's
instructions (SysTick under ``-icount shift=0``, exact to 1 instruction) and the stack it
overwrote below a painted stack pointer.

A *path* is a value of the status the step returned: its bits name it (parsed from the
generated header, so the supervision's bits appear as they are added), and the first sample
after ``pam_ctrl_init`` is a path of its own.  For each path's most expensive sample the inputs
are dumped and replayed alone under QEMU's exec trace: its exact instruction count (the check
of the SysTick figure) and its cycles from the documented Cortex-M4 cycle counts
(:mod:`cycles`).  Status bits that no scenario produced are listed.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools.cycles import trace_cycles
from pamgen.firmware_c.tools.exec_trace import calls, exec_trace, profile
from pamgen.firmware_c.tools.fwtools import Function, run_qemu

_STATUS = re.compile(r"#define\s+\w+_STATUS_(\w+)\s+(\d+)u")
#: status bits that do not leave the tracking state (the issue's "normal" path)
TRACKING_BITS = ("VALVE_SATURATED", "PRESSURE_LIMITED")


def status_bits(header: Path) -> dict[str, int]:
    """Single status bits ``name -> value`` of a generated ``<prefix>_controller.h``."""
    bits = {}
    for name, value in _STATUS.findall(header.read_text()):
        v = int(value)
        if not name.endswith("_MASK") and v > 0 and v & (v - 1) == 0:
            bits[name] = v
    return bits


def path_name(status: int, first: bool, bits: dict[str, int], started: bool = True) -> str:
    """The status bits joined by ``+`` (``TRACKING`` for none).

    Prefixed ``first sample:`` for the first sample after ``pam_ctrl_init``, and ``not
    started:`` for a sample after ``pam_ctrl_init`` refused the start.
    """
    names = [n for n, v in bits.items() if status & v]
    label = "+".join(names) if names else "TRACKING"
    if not started:
        return f"not started: {label}"
    return f"first sample: {label}" if first else label


def category(status: int, first: bool, bits: dict[str, int], started: bool = True) -> str:
    """The kind of path.

    Not started, first sample, the supervision's reactions (hold, pressure fault stop, encoder
    fault stop, frozen encoder, a transient pressure fault), fault, re-initialisation, range
    return, implausible sample (replaced by its prediction), governed reference (the reference
    governor acts), normal, or the names of the other bits.
    """
    names = {n for n, v in bits.items() if status & v}
    if not started:
        return "not started"
    if first:
        return "first sample"
    if {"SAFE_STOP", "BRAKE_REQUEST"} <= names:
        return "hold"
    if "SAFE_STOP" in names and "Z_FAULT" in names:
        return "encoder fault stop"
    if "SAFE_STOP" in names:
        return "pressure fault stop"
    if "Z_FROZEN" in names and not any(n.startswith("FAULT") for n in names):
        return "frozen encoder"
    if "P_FAULT" in names:
        return "pressure fault bridged"
    if any(n.startswith("FAULT") for n in names):
        return "fault"
    if "STATE_RESET" in names:
        return "re-initialisation"
    if "RANGE_RETURN" in names:
        return "range return"
    rest = names - set(TRACKING_BITS)
    if rest <= {"Z_IMPLAUSIBLE", "P_IMPLAUSIBLE"} and rest:
        return "implausible sample"
    if "REF_LIMITED" in rest and rest - {"REF_LIMITED"} <= {"Z_IMPLAUSIBLE", "P_IMPLAUSIBLE"}:
        return "governed reference"
    return "normal" if not rest else "+".join(sorted(rest))


def parse_paths(text: str) -> tuple[dict[str, int], dict[int, str], np.ndarray]:
    """Header, scenario names, rows ``(scenario, sample, counts, status, stack, start)``."""
    lines = text.splitlines()
    head = next(ln for ln in lines if ln.startswith("paths "))
    hdr = {k: int(v) for k, v in (kv.split("=") for kv in head.split()[1:])}
    names = {int(ln.split()[1]): ln.split()[2] for ln in lines if ln.startswith("scenario ")}
    rows = np.array([[int(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("t ")])
    return hdr, names, rows


def _instructions(hdr: dict[str, int], counts: np.ndarray, body_empty: int) -> np.ndarray:
    reps, ipc = hdr["reps"], hdr["instr_per_count"]
    return (counts - hdr["empty_counts"] * reps / hdr["empty_reps"]) * ipc / reps + body_empty


def replay_call(elf: Path, funcs: dict[str, Function], scenario: int, sample: int) -> list[int]:
    """Executed program counters of the step on the inputs of ``sample`` of ``scenario``."""
    res = run_qemu(elf, ("--dump", str(scenario), str(sample)), timeout=120)
    line = next((ln for ln in res.stdout.splitlines() if ln.startswith("dump ")), None)
    if res.returncode != 0 or line is None:
        raise RuntimeError(f"paths --dump failed ({res.returncode}):\n{res.stdout}{res.stderr}")
    pcs = exec_trace(elf, ("--replay", line.split()[1]))
    (call,) = calls(pcs, funcs, "pam_ctrl_step")
    return call


def measure_paths(elf: Path, funcs: dict[str, Function], header: Path, trace: bool) -> dict:
    """Run every scenario; per path the figures of the module docstring.

    Returns ``{"paths": [...], "scenarios": {...}, "unforced_bits": [...], "worst": {...}}``;
    each path has its samples, scenarios, instruction min/median/max, painted stack maximum
    and (with ``trace``) the exact count, profile and cycle bounds of its worst sample.
    """
    res = run_qemu(elf, (), timeout=600)
    if res.returncode != 0:
        raise RuntimeError(f"paths failed ({res.returncode}):\n{res.stdout[-3000:]}{res.stderr}")
    hdr, names, rows = parse_paths(res.stdout)
    bits = status_bits(header)
    ins = _instructions(hdr, rows[:, 2], len(funcs["empty_step"].insns))
    started = rows[:, 5] == 0
    labels = [
        path_name(int(st), k == 0, bits, bool(ok))
        for k, st, ok in zip(rows[:, 1], rows[:, 3], started, strict=True)
    ]
    paths = []
    for label in sorted(set(labels), key=lambda x: (x.startswith(("first", "not")), x)):
        idx = np.array([i for i, lab in enumerate(labels) if lab == label])
        w = idx[np.argmax(ins[idx])]
        s, k, st = int(rows[w, 0]), int(rows[w, 1]), int(rows[w, 3])
        entry = {
            "path": label,
            "category": category(st, k == 0, bits, bool(started[w])),
            "status": st,
            "samples": int(len(idx)),
            "scenarios": sorted({names[int(rows[i, 0])] for i in idx}),
            "min": float(ins[idx].min()),
            "median": float(np.median(ins[idx])),
            "max": float(ins[w]),
            "stack_painted_max": int(rows[idx, 4].max()),
            "worst_sample": {"scenario": names[s], "sample": k},
        }
        if trace:
            call = replay_call(elf, funcs, s, k)
            prof = profile(call, funcs)
            entry["exact"] = prof["total"]
            entry["profile"] = prof
            entry["cycles"] = trace_cycles(call, funcs)
        paths.append(entry)
    seen = int(np.bitwise_or.reduce(rows[:, 3])) if len(rows) else 0
    worst = max(paths, key=lambda p: p["max"])
    out = {
        "reps": hdr["reps"],
        "resolution": hdr["instr_per_count"] / hdr["reps"],
        "samples": int(len(rows)),
        "scenarios": names,
        "paths": paths,
        "unforced_bits": [n for n, v in bits.items() if not seen & v],
        "worst": {"path": worst["path"], "instructions": worst["max"]},
        "stack_painted_max": int(rows[:, 4].max()),
    }
    if trace:
        wc = max(paths, key=lambda p: p["cycles"]["max"])
        out["worst_cycles"] = {"path": wc["path"], **wc["cycles"]}
    return out
