"""Measurement primitives of the target report (``target_report.py``) on the Cortex-M4F.

Object and image sizes (``arm-none-eabi-size``), the raw counts of ``bench.elf`` and the
instructions per call derived from them, the exact profile from QEMU's exec trace, and static
counts over the disassembly.  :mod:`target_report` combines them and re-exports them.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools.fwtools import run_qemu, tool_output

#: controller objects (generated); pam_plant is the simulated rig, not part of the controller
CONTROLLER_OBJS = ("pam_controller", "pam_params", "pam_gains", "pam_traj")
SIM_OBJS = ("pam_plant",)
#: what the step reads besides code: the valve table and the default instances passed to it
STEP_DATA = ("pam_valve_table_V", "pam_default_params", "pam_default_gains")
#: library calls whose cost the report breaks out
LIB_CALLS = ("tanhf", "fminf", "fmaxf", "floorf", "sqrtf")


def object_sizes(obj_dir: Path, names: tuple[str, ...]) -> list[dict[str, int | str]]:
    """``arm-none-eabi-size`` (Berkeley: text incl. rodata, data, bss) of generated objects."""
    paths = [obj_dir / "generated" / f"{n}.o" for n in names]
    out = tool_output("arm-none-eabi-size", *map(str, paths)).splitlines()[1:]
    rows = []
    for line in out:
        text, data, bss, _dec, _hex, fname = line.split()
        rows.append(
            {"object": Path(fname).stem, "text": int(text), "data": int(data), "bss": int(bss)}
        )
    return rows


def image_size(elf: Path) -> dict[str, int]:
    """text/data/bss of a linked image."""
    line = tool_output("arm-none-eabi-size", str(elf)).splitlines()[1].split()
    return {"text": int(line[0]), "data": int(line[1]), "bss": int(line[2])}


def parse_bench(text: str) -> dict[str, object]:
    """Raw counts of ``bench.elf`` output."""
    lines = text.splitlines()
    head = next(ln for ln in lines if ln.startswith("bench "))
    hdr = {k: int(v) for k, v in (kv.split("=") for kv in head.split()[1:])}
    sizes_line = next(ln for ln in lines if ln.startswith("sizes "))
    sizes = {k: int(v) for k, v in (kv.split("=") for kv in sizes_line.split()[1:])}
    micro = {}
    for ln in lines:
        if ln.startswith("micro "):
            parts = ln.split()
            kv = dict(x.split("=") for x in parts[2:])
            micro[parts[1]] = (int(kv["reps"]), int(kv["counts"]))
    plans = {}
    for ln in lines:
        if ln.startswith("plan ") or ln.startswith("plan_empty "):
            parts = ln.split()
            name = "<empty>" if parts[0] == "plan_empty" else parts[1]
            kv = dict(x.split("=") for x in parts[1 if name == "<empty>" else 2 :])
            plans[name] = (int(kv["reps"]), int(kv["counts"]))
    paths = {}
    for ln in lines:
        if ln.startswith("path "):
            parts = ln.split()
            kv = dict(x.split("=") for x in parts[2:])
            paths[parts[1]] = (int(kv["reps"]), int(kv["counts"]), int(kv["status"]))
    ticks = np.array([[int(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("tick ")])
    summary = next(ln for ln in lines if ln.startswith("summary "))
    return {
        "hdr": hdr,
        "sizes": sizes,
        "micro": micro,
        "plans": plans,
        "paths": paths,
        "ticks": ticks,
        "summary": summary,
    }


def plan_instructions(bench: dict, body_empty: int) -> dict[str, float]:
    """Instructions per ``pam_traj_replan`` call for each bench case."""
    ipc = bench["hdr"]["instr_per_count"]
    er, ec = bench["plans"]["<empty>"]
    return {
        k: (c - ec * r / er) * ipc / r + body_empty
        for k, (r, c) in bench["plans"].items()
        if k != "<empty>"
    }


def instructions(bench: dict, body_step: int, body_traj: int) -> tuple[np.ndarray, np.ndarray]:
    """Instructions per call of pam_ctrl_step and pam_traj_eval at every sample."""
    h = bench["hdr"]
    reps, ipc, er = h["reps"], h["instr_per_count"], h["empty_reps"]
    t = bench["ticks"]
    step = (t[:, 1] - h["empty_counts"] * reps / er) * ipc / reps + body_step
    traj = (t[:, 2] - h["empty_traj_counts"] * reps / er) * ipc / reps + body_traj
    return step, traj


def path_instructions(bench: dict, body_step: int) -> dict[str, float]:
    """Instructions of pam_ctrl_step on each bench path (``path`` lines), as for the samples."""
    h = bench["hdr"]
    ipc, er = h["instr_per_count"], h["empty_reps"]
    return {
        name: (counts - h["empty_counts"] * reps / er) * ipc / reps + body_step
        for name, (reps, counts, _status) in bench["paths"].items()
    }


_TRACE = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
_REWOUND = re.compile(r"rewound execution of TB to ([0-9a-f]+)")


def trace_profile(elf: Path, funcs: dict, root: str, n_ticks: int) -> list[dict]:
    """Exact profile of every call of ``root`` in the first ``n_ticks`` samples.

    From QEMU's per-instruction exec trace (``-singlestep -d exec,nochain``): total
    instructions, the instructions executed in each function and the number of entries into
    each function.
    """
    next_addr: dict[int, int] = {}
    for f in funcs.values():
        for (a, _, _), (b, _, _) in zip(f.insns, f.insns[1:], strict=False):
            next_addr[a] = b
    starts = sorted((f.addr, f.name, f.insns[-1][0] if f.insns else f.addr) for f in funcs.values())
    addrs = np.array([x[0] for x in starts])

    def owner(pc: int) -> str:
        i = int(np.searchsorted(addrs, pc, side="right")) - 1
        return starts[i][1] if i >= 0 and pc <= starts[i][2] else "?"

    entry = funcs[root].addr
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        res = run_qemu(
            elf,
            ("--trace", str(n_ticks)),
            timeout=120,
            extra=("-singlestep", "-d", "exec,nochain", "-D", str(log)),
        )
        if res.returncode != 0:
            raise RuntimeError(f"trace run failed ({res.returncode}):\n{res.stdout}{res.stderr}")
        pcs: list[int] = []
        with log.open() as fh:
            for line in fh:
                m = _TRACE.match(line)
                if m:
                    pcs.append(int(m.group(1), 16))
                    continue
                m = _REWOUND.search(line)
                if m and pcs and pcs[-1] == int(m.group(1), 16):
                    pcs.pop()  # the TB was restarted: its first attempt did not execute
    entries = {f.addr: f.name for f in funcs.values()}
    calls = []
    i = 0
    while i < len(pcs):
        if pcs[i] == entry and i > 0:
            ret = next_addr.get(pcs[i - 1])
            j = i
            by_fn: dict[str, int] = {}
            n_in: dict[str, int] = {}
            while j < len(pcs) and pcs[j] != ret:
                o = owner(pcs[j])
                by_fn[o] = by_fn.get(o, 0) + 1
                if pcs[j] in entries:
                    n_in[entries[pcs[j]]] = n_in.get(entries[pcs[j]], 0) + 1
                j += 1
            calls.append({"total": j - i, "by_function": by_fn, "entries": n_in})
            i = j
        i += 1
    return calls


def lib_call_sites(funcs: dict, names: list[str]) -> dict[str, int]:
    """Static number of direct calls to each library function in ``names``' code."""
    sites = {c: 0 for c in LIB_CALLS}
    for n in names:
        for _, mnem, ops in funcs[n].insns:
            if mnem.startswith("b"):
                for c in LIB_CALLS:
                    if f"<{c}>" in ops:
                        sites[c] += 1
    return sites


def count_mnemonics(funcs: dict, names: list[str], prefixes: tuple[str, ...]) -> int:
    """Static count of instructions starting with any of ``prefixes`` in ``names``."""
    return sum(1 for n in names for _, m, _ in funcs[n].insns if m.startswith(prefixes))
