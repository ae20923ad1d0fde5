"""Work moved earlier so that a guarded region's block can be placed.

A region's block (:mod:`pamgen.codegen.printer_regions`) goes after every value it reads and
before the first statement outside it that reads one of its values.  In CasADi's instruction
order, which computes each output's work when its depth-first walk reaches that output, a
value the block reads may come only after such a statement: the block of the governor's
tracker reads the count of fitting samples, which CasADi computes for the last state output,
while the governed reference, the first output, already selects the tracker's values.  The
region is then lost, and its work runs in every sample.

:func:`placed_regions` moves such late values (each with the work it needs that comes after
the block's first outside use) to just before that use, in CasADi's order among themselves,
and keeps a move only where the regions placed then guard more work than before.  Every moved
instruction is pure (an operation, a constant, an input's read: the printer keeps each
output's store where it was, and a store into an in-place input still waits for that input's
read), and it still comes after every operand it reads, so the printed values are the same.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import casadi as ca

from pamgen.codegen.printer_analysis import Analysis, operands
from pamgen.codegen.printer_regions import (
    MIN_REGION_OPS,
    Candidates,
    Region,
    all_members,
    find_regions,
    region_candidates,
    region_span,
    walk,
)
from pamgen.model.casadi_graph import arity

#: the most moves tried per kernel (each is kept only if it guards more work)
MAX_HOISTS = 32


def guarded_ops(regions: Sequence[Region], depth: int = 1) -> int:
    """Instructions inside guarded blocks, each counted once per block around it.

    A nested block's work is skipped when its own condition is false as well as its host's:
    a move that nests a block (the tracker's work inside the test off rest) counts.
    """
    return sum(depth * len(r.members) + guarded_ops(r.children, depth + 1) for r in regions)


def late_dependencies(
    an: Analysis,
    producer: dict[int, int],
    users: dict[int, list[tuple[int, int]]],
    c: int,
    members: frozenset[int],
    free: frozenset[int],
) -> tuple[int, list[int]] | None:
    """Why a top-level region's block cannot be placed: its first outside use and the late values.

    Returns ``None`` when the block can be placed (or is placed for another reason, no value
    being read outside it); else the index of the first statement outside the region that
    reads one of its values, and the instructions the block depends on at or after it
    (:func:`pamgen.codegen.printer_regions.region_span`).
    """
    span = region_span(an, producer, users, c, members, free=free)
    if span is None:
        return None
    deps, first_use, exports = span
    late = sorted({d for d in deps if d >= first_use})
    if not exports or not late:
        return None
    return first_use, late


def _reads(an: Analysis, k: int) -> list[int]:
    """Every slot instruction ``k`` depends on: its raw operands and a fused select's parts.

    An input's read and a constant read no slot (their arguments are an input's index and
    nonzero, or nothing).
    """
    if an.ops[k] in (ca.OP_INPUT, ca.OP_CONST):
        return []
    if an.ops[k] == ca.OP_OUTPUT:
        return an.args[k][:1]
    raw = an.args[k][: arity(an.ops[k])]
    return [*raw, *operands(an, k)]


def hoisted(an: Analysis, first_use: int, late: list[int]) -> list[int]:
    """The order moving ``late`` and the work they need from ``first_use`` on before it.

    The new order as old instruction indices.  The moved work is values only: a store (an
    output instruction) computes no slot, so no value's work reaches one.
    """
    producer = {an.outs[k][0]: k for k in range(len(an.ops)) if an.ops[k] != ca.OP_OUTPUT}
    moved: set[int] = set()
    stack = list(late)
    while stack:
        k = stack.pop()
        if k in moved or k < first_use:
            continue
        moved.add(k)
        stack += [producer[w] for w in _reads(an, k) if w in producer]
    return [
        *range(first_use),
        *sorted(moved),
        *(k for k in range(first_use, len(an.ops)) if k not in moved),
    ]


def reordered(an: Analysis, order: list[int]) -> Analysis:
    """``an`` with its instructions in ``order`` (old indices; its maps are keyed by slot)."""
    return replace(
        an,
        ops=[an.ops[k] for k in order],
        args=[an.args[k] for k in order],
        outs=[an.outs[k] for k in order],
    )


def _renumbered(found: Candidates, order: list[int]) -> Candidates:
    """:func:`region_candidates` of the reordered function, from the old one's.

    The graph, hence every cone, is the same; only the instructions' indices change.
    """
    new = {k: i for i, k in enumerate(order)}
    producer, users, candidates = found
    return (
        {w: new[k] for w, k in producer.items()},
        {w: [(new[u], pos) for u, pos in us] for w, us in users.items()},
        [(size, cond, frozenset(new[k] for k in cone)) for size, cond, cone in candidates],
    )


def placed_regions(
    an: Analysis, free: frozenset[int] = frozenset()
) -> tuple[Analysis, list[Region]]:
    """The instruction order in which the guarded regions hold the most work, and its regions.

    Parameters
    ----------
    an : Analysis
        :func:`pamgen.codegen.printer_analysis.analyse` of the function (one slot per
        instruction: the analysis' maps are keyed by slot, so a new order keeps them valid).
    free : frozenset of int
        Slots readable anywhere (:func:`pamgen.codegen.printer_regions.find_regions`).

    Returns
    -------
    tuple
        ``an`` itself, or ``an`` with some pure work moved earlier (the module docstring),
        and the regions ``find_regions`` places in that order.
    """
    found = region_candidates(an)
    placed = find_regions(an, free, found)
    best = guarded_ops(placed)
    for _ in range(MAX_HOISTS):
        # a candidate a block of its condition already holds (at any depth) is placed
        held: dict[tuple[int, bool], set[int]] = {}
        for r in walk(placed):
            held.setdefault((r.cond, r.negated), set()).update(all_members(r))
        producer, users, candidates = found
        better = None
        for size, (c, neg), cone in sorted(candidates, key=lambda t: (-t[0], t[1])):
            if size < MIN_REGION_OPS or cone <= held.get((c, neg), set()):
                continue
            why = late_dependencies(an, producer, users, c, cone, free)
            if why is None:
                continue
            order = hoisted(an, *why)
            trial, trial_found = reordered(an, order), _renumbered(found, order)
            regions = find_regions(trial, free, trial_found)
            if guarded_ops(regions) > best:
                better = (trial, trial_found, regions)
                break
        if better is None:
            break
        an, found, placed = better
        best = guarded_ops(placed)
    return an, placed
