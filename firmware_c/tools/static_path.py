"""Static worst case of a loop-free leaf function: the longest path of its control-flow graph.

For a function that calls nothing and whose control-flow graph has no cycle (the generated
planner: straight-line code and selects, every loop of the model unrolled), the longest path
from its entry to a return bounds the instructions of every call, whatever the inputs: it also
counts paths no input can take, so it is an upper bound, not an estimate.  The graph comes from
the disassembly: a conditional branch (``b<cc>``, ``cbz``/``cbnz``) continues at its target or
the next instruction, ``b`` at its target, a return (``bx``, ``pop {..., pc}``) ends the path;
instructions inside ``IT`` blocks are counted as executed.
"""

from __future__ import annotations

import re

from pamgen.firmware_c.tools.cycles import base_mnemonic
from pamgen.firmware_c.tools.fwtools import Function

_TARGET = re.compile(r"(?:\w+,\s*)?([0-9a-f]+)\b")


class NotBoundableError(ValueError):
    """The function calls another, branches indirectly or has a cycle: no static bound here."""


def _successors(ins: list[tuple[int, str, str]]) -> list[list[int]]:
    index = {a: i for i, (a, _, _) in enumerate(ins)}
    out: list[list[int]] = []
    for i, (_, mnem, ops) in enumerate(ins):
        base, cond = base_mnemonic(mnem)
        nxt = [i + 1] if i + 1 < len(ins) else []
        if base in ("bl", "blx", "tbb", "tbh") or (base == "bx" and "lr" not in ops):
            raise NotBoundableError(f"{mnem} {ops}: a call or an indirect branch")
        if base in ("b", "cbz", "cbnz"):
            m = _TARGET.match(ops)
            if m is None or int(m.group(1), 16) not in index:
                raise NotBoundableError(f"{mnem} {ops}: a branch out of the function")
            t = index[int(m.group(1), 16)]
            out.append([t, *nxt] if cond or base != "b" else [t])
        elif base == "bx" or (base == "pop" and "pc" in ops):
            out.append(nxt if cond else [])
        else:
            out.append(nxt)
    return out


def longest_path(func: Function) -> int:
    """Instructions on the longest entry-to-return path of ``func``.

    Raises
    ------
    NotBoundableError
        If ``func`` calls another function, branches indirectly or its graph has a cycle.
    """
    ins = [(a, m, o) for a, m, o in func.insns if not m.startswith(".")]
    succ = _successors(ins)
    n = len(ins)
    # iterative depth-first order; a grey node met again is a cycle
    colour, order, stack = [0] * n, [], [(0, 0)]
    colour[0] = 1
    while stack:
        node, k = stack.pop()
        if k < len(succ[node]):
            stack.append((node, k + 1))
            nxt = succ[node][k]
            if colour[nxt] == 1:
                raise NotBoundableError(f"{func.name}: a cycle at {ins[nxt][0]:#x}")
            if colour[nxt] == 0:
                colour[nxt] = 1
                stack.append((nxt, 0))
        else:
            colour[node] = 2
            order.append(node)
    longest = [0] * n
    for node in order:  # post-order: every successor first
        longest[node] = 1 + max((longest[s] for s in succ[node]), default=0)
    return longest[0]
