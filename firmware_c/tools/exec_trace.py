"""Exact executed-instruction traces of a Cortex-M4F image under QEMU (target report).

QEMU's ``-singlestep -d exec,nochain`` logs one line per executed instruction (every
translation block is one instruction and none is chained to the next, so each execution is
logged).  :func:`exec_trace` returns the executed program counters in order; a block that
QEMU restarted (``rewound execution of TB``, icount) is dropped, its first attempt did not
execute.  :func:`calls` cuts the trace into the calls of one function (entry to the return
address), :func:`profile` counts a call's instructions per function.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools.fwtools import Function, run_qemu

_TRACE = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
_REWOUND = re.compile(r"rewound execution of TB to ([0-9a-f]+)")


def exec_trace(elf: Path, args: tuple[str, ...], timeout: float = 120.0) -> list[int]:
    """Program counters of every instruction the image executes with ``args``, in order."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        res = run_qemu(
            elf,
            args,
            timeout=timeout,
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
    return pcs


def next_addresses(funcs: dict[str, Function]) -> dict[int, int]:
    """Address of the instruction after each instruction (fall-through), from the listing."""
    nxt: dict[int, int] = {}
    for f in funcs.values():
        for (a, _, _), (b, _, _) in zip(f.insns, f.insns[1:], strict=False):
            nxt[a] = b
        if f.insns:
            nxt[f.insns[-1][0]] = f.addr + f.size if f.size else f.insns[-1][0] + 2
    return nxt


def calls(pcs: list[int], funcs: dict[str, Function], root: str) -> list[list[int]]:
    """The executed program counters of each call of ``root``: from its entry to the return.

    A call is entered from the instruction before it in the trace (a ``bl``/``blx``); it ends
    where execution reaches that instruction's fall-through address.
    """
    nxt = next_addresses(funcs)
    entry = funcs[root].addr
    out: list[list[int]] = []
    i = 0
    while i < len(pcs):
        if pcs[i] == entry and i > 0:
            ret = nxt.get(pcs[i - 1])
            j = i
            while j < len(pcs) and pcs[j] != ret:
                j += 1
            out.append(pcs[i:j])
            i = j
        i += 1
    return out


def profile(call: list[int], funcs: dict[str, Function]) -> dict:
    """Instructions of one call in total and per function, and the entries into each function."""
    starts = sorted((f.addr, f.name, f.insns[-1][0] if f.insns else f.addr) for f in funcs.values())
    addrs = np.array([x[0] for x in starts])
    entries = {f.addr: f.name for f in funcs.values()}

    def owner(pc: int) -> str:
        i = int(np.searchsorted(addrs, pc, side="right")) - 1
        return starts[i][1] if i >= 0 and pc <= starts[i][2] else "?"

    by_fn: dict[str, int] = {}
    n_in: dict[str, int] = {}
    for pc in call:
        o = owner(pc)
        by_fn[o] = by_fn.get(o, 0) + 1
        if pc in entries:
            n_in[entries[pc]] = n_in.get(entries[pc], 0) + 1
    return {"total": len(call), "by_function": by_fn, "entries": n_in}


def trace_profile(elf: Path, funcs: dict, root: str, n_ticks: int) -> list[dict]:
    """Exact profile of every call of ``root`` in ``bench.elf --trace n_ticks``."""
    pcs = exec_trace(elf, ("--trace", str(n_ticks)))
    return [profile(c, funcs) for c in calls(pcs, funcs, root)]
