"""Selects a guarded block can take: one branch instead of a select after the block.

Used by :mod:`pamgen.codegen.printer` once :mod:`pamgen.codegen.printer_regions` has found the
guarded regions (see :func:`fold_selects`).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, Analysis, operands
from pamgen.codegen.printer_regions import Region, walk


def fold_selects(
    an: Analysis, regions: Sequence[Region], in_region: set[int], free: set[int]
) -> tuple[dict[int, tuple[int | None, int | None, Region]], set[int], set[int]]:
    """Selects a top-level region's block can take instead of a select after it.

    ``d ? x : y`` (or ``if_else_zero``) with ``d`` the region's condition ``c`` or its negation:
    the value when ``c`` holds (*inner*) is a region value, a constant or a value that exists
    before the block, and the other (*outer*) exists before the block.  The variable is
    declared with the outer value before the block and assigned the inner one in it: one branch
    instead of a select, the same value either way.  Returns ``{select instruction: (inner,
    outer, region)}`` (``None``: zero), the region values read outside only by such selects
    (no longer declared before the block: a local of the block) and the instructions only such
    selects read (no longer needed).
    """
    n = len(an.ops)
    producer = {an.outs[k][0]: k for k in range(n) if an.ops[k] != ca.OP_OUTPUT}
    negation = {an.outs[k][0]: an.args[k][0] for k in range(n) if an.ops[k] == ca.OP_NOT}

    def before(w: int | None, r: Region) -> bool:
        if w is None or w in an.const or w in free:
            return True
        pw = producer.get(w)
        return pw is not None and pw <= r.after and pw not in in_region

    folded: dict[int, tuple[int | None, int | None, Region]] = {}
    for k in range(n):
        w = an.outs[k][0]
        if k in in_region or an.ops[k] == ca.OP_OUTPUT or w not in an.live:
            continue
        if an.kind.get(w) == BOOL:
            continue
        if w in an.select:
            d, x, y = an.select[w]
        elif an.ops[k] == ca.OP_IF_ELSE_ZERO:
            d, x, y = an.args[k][0], an.args[k][1], None
        else:
            continue
        for r in regions:
            if k <= r.after:  # the select comes before the block: nothing to fold into
                continue
            if d == r.cond:
                same = True
            elif negation.get(d) == r.cond:
                same = False
            else:
                continue
            # the operand the block's branch takes (the true one of a select on the block's
            # condition, the false one for a negated block)
            inner, outer = (x, y) if same != r.negated else (y, x)
            if before(outer, r) and (inner in r.exports or before(inner, r)):
                folded[k] = (inner, outer, r)
                break

    emitted = [
        k
        for k in range(n)
        if k not in folded
        and an.ops[k] not in (ca.OP_INPUT, ca.OP_CONST)
        and (an.ops[k] == ca.OP_OUTPUT or an.outs[k][0] in an.live)
    ]
    reads: dict[int, int] = {}  # slot -> reads outside every region, folded selects aside
    outside: dict[int, int] = {}
    for k in emitted:
        for x in operands(an, k):
            reads[x] = reads.get(x, 0) + 1
            if k not in in_region:
                outside[x] = outside.get(x, 0) + 1
    for inner, outer, _r in folded.values():
        for x in (inner, outer):
            if x is not None:
                reads[x] = reads.get(x, 0) + 1
    for r in walk(regions):  # the blocks' conditions
        reads[r.cond] = reads.get(r.cond, 0) + 1
    unexported = {
        x for x, _, r in folded.values() if x is not None and x in r.exports and not outside.get(x)
    }
    # a nested region's exports are the host's: keep them declared
    for r in walk(regions):
        for kid in r.children:
            unexported -= set(kid.exports)
    # what only folded selects read (a negated condition): no longer computed
    dead: set[int] = set()
    changed = True
    while changed:
        changed = False
        for k in emitted:
            if k in dead or k in in_region or an.ops[k] == ca.OP_OUTPUT:
                continue
            if not reads.get(an.outs[k][0]):
                dead.add(k)
                changed = True
                for x in operands(an, k):
                    reads[x] -= 1
    return folded, unexported, dead
