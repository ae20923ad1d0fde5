"""Where the printer emits each statement: fewer values live at once than CasADi's order.

CasADi's instruction list computes each output's work when its depth-first walk reaches that
output: a value final early (a diagnostic, a state field's next value) is computed, or stored,
only after the work of every earlier output, and what it reads stays live until then (on the
Cortex-M4F: more values than the FPU has registers, stack slots, loads and stores).  The
printer keeps CasADi's order otherwise and moves work earlier in two ways:

* :func:`early_stores`: an output's store goes right after the statement, or the guarded
  block, that makes its value final;
* :func:`output_work`: the top-level work is cut into pieces at the values it shares with the
  rest (inputs held in locals, guarded blocks, the selects they take, status words); a piece
  whose operands from outside all exist before its first statement runs, whole and in
  CasADi's order, right after the last of them.

Every moved statement is pure (a ``const`` local of its operands) and placed after every
operand, so the printed values are the same; a store into an in-place field still waits for
that field's read (:func:`pamgen.codegen.printer.print_kernel`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence, Set

import casadi as ca

from pamgen.codegen.printer_analysis import Analysis, operands, readers
from pamgen.codegen.printer_regions import Region, all_members


def ready_points(
    an: Analysis,
    regions: Sequence[Region],
    folded: Mapping[int, tuple[int | None, int | None, Region]],
    in_region: Set[int],
    free: Set[int],
) -> dict[int, int]:
    """Slot -> the top-level point after which its value exists (-1: from the start).

    A constant, and an input read from memory at each use (``free``), exist from the start;
    an input held in a local (an in-place input) after its read; a top-level instruction's
    value after it; a guarded region's value, or a select its block takes, after the block
    (emitted after the region's ``after``).
    """
    host = {m: r.after for r in regions for m in all_members(r)}
    point: dict[int, int] = {}
    for k, op in enumerate(an.ops):
        if op == ca.OP_OUTPUT:
            continue
        w = an.outs[k][0]
        if op == ca.OP_CONST or (op == ca.OP_INPUT and w in free):
            point[w] = -1
        elif op == ca.OP_INPUT:
            point[w] = k
        elif k in folded:
            point[w] = folded[k][2].after
        else:
            point[w] = host.get(k, k) if k in in_region else k
    return point


def early_stores(an: Analysis, n_trace: int) -> dict[int, list[int]]:
    """Output stores by the slot they store: each goes right after that slot's value is final.

    The printer emits them after the statement that computes the slot, or after the guarded
    block that assigns it (a region's export, a select the block takes); a store of an input
    or a constant stays where CasADi put it (not in the result).
    """
    fixed = {an.outs[k][0] for k, op in enumerate(an.ops) if op in (ca.OP_INPUT, ca.OP_CONST)}
    stores: dict[int, list[int]] = {}
    for k, op in enumerate(an.ops):
        if op == ca.OP_OUTPUT and an.outs[k][0] >= n_trace and an.args[k][0] not in fixed:
            stores.setdefault(an.args[k][0], []).append(k)
    return stores


def output_work(
    an: Analysis, skipped: Set[int], point: Mapping[int, int], blocks: Set[int] = frozenset()
) -> tuple[dict[int, list[int]], dict[int, int]]:
    """Pieces of the top-level work, each placed whole once what it reads from outside exists.

    The work is every top-level instruction whose readers are all outputs' stores or such
    instructions (what feeds a guarded block, a select it takes or a status word is not); it
    is cut into pieces connected by the values one reads of another.  A piece runs as one,
    so none of its values lives across other work; it moves only to before its first
    statement (where it already stands it stays).

    Parameters
    ----------
    an : Analysis
        The kernel's analysis.
    skipped : set of int
        Instructions not to move (guarded blocks, folded selects, dead work, work placed
        already).
    point : mapping of int to int
        Slot -> the point after which it exists.
    blocks : set of int
        Points after which a guarded block is emitted.

    Returns
    -------
    at : dict of int to list of int
        Point -> the instructions to emit there, in CasADi's order.
    ready : dict of int to int
        Slot -> its new point, for the moved values.
    """
    n = len(an.ops)
    read_by = readers(an)
    movable = {
        k
        for k in range(n)
        if an.ops[k] not in (ca.OP_INPUT, ca.OP_CONST, ca.OP_OUTPUT)
        and k not in skipped
        and an.outs[k][0] in an.live
    }
    # backwards: an instruction joins when every reader is an output's store or a member
    work: set[int] = set()
    for k in sorted(movable, reverse=True):
        rs = read_by.get(an.outs[k][0], [])
        if rs and all(an.ops[r] == ca.OP_OUTPUT or r in work for r in rs):
            work.add(k)
    # the pieces: instructions joined by what one reads of another
    parent = {k: k for k in work}

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    producer = {an.outs[k][0]: k for k in work}
    for k in work:
        for x in operands(an, k):
            if x in producer:
                parent[find(producer[x])] = find(k)
    group_point: dict[int, int] = {}
    for k in work:
        outside = [point.get(x, -1) for x in operands(an, k) if x not in producer]
        g = find(k)
        group_point[g] = max([group_point.get(g, -1), *outside])
    first: dict[int, int] = {}
    for k in sorted(work):
        first.setdefault(find(k), k)

    def printed_apart(m: int, g: int) -> bool:
        """Instruction ``m`` prints something that is not piece ``g``'s."""
        if m in blocks:
            return True
        if an.ops[m] == ca.OP_INPUT:  # a read into a local (one read at each use prints none)
            return point.get(an.outs[m][0], -1) == m
        return m in movable and (m not in work or find(m) != g)

    # a piece moves only past other statements (else its place, and its header, stay)
    moves = {
        g
        for g, k0 in first.items()
        if any(printed_apart(m, g) for m in range(group_point[g] + 1, k0))
    }
    ready: dict[int, int] = {}
    at: dict[int, list[int]] = {}
    for k in sorted(work):  # CasADi's order: operands first
        g = find(k)
        if g not in moves:
            continue
        ready[an.outs[k][0]] = group_point[g]
        at.setdefault(group_point[g], []).append(k)
    return at, ready
