"""Guarded regions: work that only one branch of a select needs, computed only then.

An SX graph has no branches: ``if_else(c, a, b)`` evaluates ``a`` and ``b`` and selects.  When
the operations behind ``a`` are needed by nothing else (the controller's re-initialisation of a
lost state: a hundred operations, every sample, for a value used once in a million samples),
:func:`find_regions` groups them into a *region* guarded by ``c``, which the printer emits as

    pam_real w57 = PAM_R(0.0);      <- the region's values the selects read, declared first
    if (c) {
        const pam_real w40 = ...;   <- the region, in CasADi's order
        w57 = ...;
    }
    ... c ? w57 : w12 ...           <- the selects, where they were

Correctness: a node is in the region only if every use of it is inside the region or is the
taken-when-true operand of a select (or ``if_else_zero``) whose condition *implies* ``c``
(``c`` itself, or an ``&&`` with ``c`` as a factor).  When ``c`` is false no such select takes
that operand, so the region's values are never read; when ``c`` is true they are computed by the
same operations as without the region, so every output is the same value either way.

The work only the *false* operands need is a region guarded by ``!c`` (a *negated* region,
``if (!c)``): a node joins it when every use of it is inside it or is the false operand of a
select whose condition is implied by ``c`` (``c`` itself, or an ``||`` with such a factor), so
that the select takes the operand only when ``c`` is false.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, Analysis, operands

#: smallest region worth a branch (operations): on the Cortex-M4F the branch costs about two
#: instructions, and every threshold down to 2 lowered the step's count under ``make
#: target-report`` (the measurements: CHANGELOG.md)
MIN_REGION_OPS = 2


@dataclass(frozen=True)
class Region:
    """Instructions computed only when a condition holds.

    Attributes
    ----------
    cond : int
        Work slot of the condition.
    members : frozenset of int
        Instruction indices in the region.
    exports : tuple of int
        Slots of the region read outside it (by the selects), declared before the block.
    after : int
        Instruction index after which the block is emitted (its last outside dependency).
    children : tuple of Region
        Regions inside this one (each with its own children): their members are not in
        ``members``, their block goes inside this block before the first member after their
        ``after``.
    negated : bool
        The block runs when the condition is false (``if (!c)``).
    """

    cond: int
    members: frozenset[int]
    exports: tuple[int, ...]
    after: int
    children: tuple[Region, ...] = ()
    negated: bool = False


def _implies(an: Analysis, producer: dict[int, int], d: int, c: int, depth: int = 0) -> bool:
    """True if the condition slot ``d`` can only be true when ``c`` is.

    That is: ``d`` is ``c``, or an ``&&`` with such a factor.
    """
    if d == c:
        return True
    k = producer.get(d)
    if k is None or depth > 8:
        return False
    op = an.ops[k]
    is_and = op == ca.OP_AND or (op == ca.OP_MUL and an.kind.get(d) == BOOL)
    return is_and and any(_implies(an, producer, x, c, depth + 1) for x in an.args[k][:2])


def _implied_by(an: Analysis, producer: dict[int, int], d: int, c: int, depth: int = 0) -> bool:
    """True if the condition slot ``d`` is true whenever ``c`` is (``d`` false implies ``c`` false).

    That is: ``d`` is ``c``, or an ``||`` with such a factor.
    """
    if d == c:
        return True
    k = producer.get(d)
    if k is None or depth > 8 or an.ops[k] != ca.OP_OR:
        return False
    return any(_implied_by(an, producer, x, c, depth + 1) for x in an.args[k][:2])


#: a candidate region: (its size, (its condition slot, negated), its instructions)
Candidate = tuple[int, tuple[int, bool], frozenset[int]]
#: what :func:`region_candidates` finds: ``producer`` (slot -> instruction), ``users`` (slot
#: -> (instruction, operand position)) and the candidates
Candidates = tuple[dict[int, int], dict[int, list[tuple[int, int]]], list[Candidate]]


def find_regions(
    an: Analysis, free: frozenset[int] = frozenset(), found: Candidates | None = None
) -> list[Region]:
    """Disjoint guarded regions of an analysed function (largest first).

    Parameters
    ----------
    an : Analysis
        :func:`pamgen.codegen.printer_analysis.analyse` of the function.
    free : frozenset of int
        Slots readable anywhere (inputs the printer reads from memory at each use): no
        dependency of a block's placement.
    found : tuple, optional
        :func:`region_candidates` of ``an``, when the caller has them.

    Returns
    -------
    list of Region
        Regions of at least MIN_REGION_OPS operations whose block can be placed before the
        first outside use of their values.
    """
    producer, users, candidates = region_candidates(an) if found is None else found
    taken: set[int] = set()
    regions: list[Region] = []
    for _size, (c, neg), cone in sorted(candidates, key=lambda t: (-t[0], t[1])):
        members = cone - taken
        if len(members) < MIN_REGION_OPS or members != cone:
            continue
        if not _apart(an, producer, users, c, members, taken, regions):
            continue
        region = _place(an, producer, users, c, members, free=free, negated=neg)
        if region is not None:
            regions.append(region)
            taken |= members
    return _nest(an, producer, users, candidates, regions, free)


def region_candidates(an: Analysis) -> Candidates:
    """Every condition's candidate region, before placement.

    Returns
    -------
    tuple
        ``producer`` (slot -> the instruction computing it), ``users`` (slot -> (user
        instruction, operand position)) and the candidates (see :data:`Candidate`).
    """
    n = len(an.ops)
    producer: dict[int, int] = {}
    for k in range(n):
        if an.ops[k] != ca.OP_OUTPUT:
            producer[an.outs[k][0]] = k
    live = [
        k
        for k in range(n)
        if an.ops[k] not in (ca.OP_INPUT, ca.OP_CONST, ca.OP_OUTPUT) and an.outs[k][0] in an.live
    ]
    users: dict[int, list[tuple[int, int]]] = {}  # slot -> (user instruction, operand position)
    for k in live:
        for pos, w in enumerate(operands(an, k)):
            users.setdefault(w, []).append((k, pos))
    for k in range(n):
        if an.ops[k] == ca.OP_OUTPUT and an.outs[k][0] >= an.n_trace:  # a trace output uses nothing
            users.setdefault(an.args[k][0], []).append((k, -1))

    # selects and their operands: (condition slot, operand slot, taken when the condition is
    # false, the select's instruction, the operand's position among its operands)
    guarded: list[tuple[int, int, bool, int, int]] = []
    for k in live:
        w = an.outs[k][0]
        if w in an.select:
            c, x, y = an.select[w]
            guarded += [(c, x, False, k, 1), (c, y, True, k, 2)]
        elif an.ops[k] == ca.OP_IF_ELSE_ZERO:
            guarded.append((an.args[k][0], an.args[k][1], False, k, 1))
    conditions = sorted({(c, neg) for c, _, neg, _, _ in guarded})
    live_set = set(live)
    candidates: list[Candidate] = []
    reads_of = {k: operands(an, k) for k in live}
    n_uses = {w: len(us) for w, us in users.items()}
    for c, neg in conditions:
        # a node joins the region when every use of it is by a member or is the true operand
        # of a select whose condition implies c (the false operand of one whose condition c
        # implies, for a negated region; counted up from those operands; each node's count
        # completes once, so this is linear in the region).  A use is one (reader, operand
        # position): a select that joins the region reads the operand it took under c again,
        # and that one use must not count twice
        joined: dict[int, set[tuple[int, int]]] = {}
        cone: set[int] = set()
        stack: list[int] = []
        taken_when = _implied_by if neg else _implies
        for d, x, d_neg, k, pos in guarded:
            m = producer.get(x)
            if d_neg != neg or m is None or m not in live_set:
                continue
            if taken_when(an, producer, d, c) and _joins(joined, n_uses, x, (k, pos)):
                stack.append(m)
        while stack:
            k = stack.pop()
            if k in cone:
                continue
            cone.add(k)
            for pos, w in enumerate(reads_of[k]):
                m = producer.get(w)
                if m is not None and m in live_set and _joins(joined, n_uses, w, (k, pos)):
                    stack.append(m)
        # the condition itself must be computed outside
        if c in producer:
            cone.discard(producer[c])
        candidates.append((len(cone), (c, neg), frozenset(cone)))
    return producer, users, candidates


def _joins(
    joined: dict[int, set[tuple[int, int]]], n_uses: dict[int, int], w: int, use: tuple[int, int]
) -> bool:
    """Count ``use`` (reader, operand position) of slot ``w``; True when it completes its uses."""
    seen = joined.setdefault(w, set())
    if use in seen:
        return False
    seen.add(use)
    return len(seen) == n_uses.get(w, 0)


def _apart(
    an: Analysis,
    producer: dict[int, int],
    users: dict[int, list[tuple[int, int]]],
    c: int,
    members: frozenset[int],
    taken: set[int],
    regions: list[Region],
) -> bool:
    """Whether a candidate neither reads nor feeds a region already taken, nor its condition.

    Blocks are placed by instruction index; a block that read another block's values (or
    computed another block's condition) could be placed before that block.
    """
    if producer.get(c) in taken:
        return False
    conds = {producer.get(r.cond) for r in regions}
    for k in members:
        if k in conds:
            return False
        if any(producer.get(w) in taken for w in operands(an, k)):
            return False
        if any(u in taken for u, _ in users.get(an.outs[k][0], [])):
            return False
    return True


def _nest(
    an: Analysis,
    producer: dict[int, int],
    users: dict[int, list[tuple[int, int]]],
    candidates: list[tuple[int, tuple[int, bool], frozenset[int]]],
    regions: list[Region],
    free: frozenset[int] = frozenset(),
    chain: tuple[Region, ...] = (),
) -> list[Region]:
    """Nesting: a candidate region wholly inside a taken one becomes its child, at any depth.

    Its values must be read only inside the host (their variables live in the host's block)
    or be values the host exports (declared before the host's block, assigned in the child's);
    the same argument as for a region then holds inside the host's block.  The children of
    each region are nested in turn, inside it (a guarded block's own rare work, a tracker's
    inside a test's); ``chain`` holds the blocks around ``regions`` (outermost first), whose
    openings a child's condition must precede as well.
    """
    children: dict[int, list[Region]] = {}
    in_child: set[int] = set()
    for _size, (c, neg), cone in sorted(candidates, key=lambda t: (-t[0], t[1])):
        if len(cone) < MIN_REGION_OPS or cone & in_child:
            continue
        hosts = [i for i, r in enumerate(regions) if cone < r.members]
        if len(hosts) != 1 or c == regions[hosts[0]].cond:
            continue
        host = regions[hosts[0]]
        child = _place(an, producer, users, c, cone, host, free, neg, chain)
        if child is None:
            continue
        children.setdefault(hosts[0], []).append(child)
        in_child |= cone
    out = []
    for i, r in enumerate(regions):
        kids = children.get(i, [])
        if kids:
            inner = frozenset().union(*(k.members for k in kids))
            kids = _nest(an, producer, users, candidates, kids, free, (*chain, r))
            r = Region(r.cond, r.members - inner, r.exports, r.after, tuple(kids), r.negated)
        out.append(r)
    return out


def walk(regions: Sequence[Region]) -> Iterator[Region]:
    """Every region and, after each, its children at every depth (a block before its own)."""
    for r in regions:
        yield r
        yield from walk(r.children)


def all_members(r: Region) -> frozenset[int]:
    """The instructions of ``r``'s block: its own members and its children's at every depth."""
    return frozenset().union(*(x.members for x in walk([r])))


def _true_operand(an: Analysis, k: int) -> int:
    w = an.outs[k][0]
    if w in an.select:
        return an.select[w][1]
    return an.args[k][1]


def region_span(
    an: Analysis,
    producer: dict[int, int],
    users: dict[int, list[tuple[int, int]]],
    c: int,
    members: frozenset[int],
    host: Region | None = None,
    free: frozenset[int] = frozenset(),
    chain: tuple[Region, ...] = (),
) -> tuple[list[int], int, set[int]] | None:
    """What a block's placement depends on: the instructions it reads, its first outside use.

    Inside ``host``'s block (a nested region) only the host's other members count: the
    host's outside dependencies all come before its block, and a value read outside the host
    must be one the host exports (declared before the host's block, read after it).  The
    condition must exist before the host's block and every block of ``chain`` (the blocks
    around the host, outermost first) opens, unless computed inside it.

    Returns
    -------
    tuple or None
        The instructions the block reads values of (its condition's included), the index of
        the first statement outside it that reads one of its values (``len(an.ops)`` if
        none), and the slots read outside it; ``None`` when it cannot be placed in ``host``
        at all (its condition is computed after the host's block, or one around it, begins,
        or a value is read outside the host that the host does not export).
    """
    rest = host.members - members if host is not None else None
    outer = set(host.exports) if host is not None else set()

    def counts(k: int | None) -> bool:
        return k is not None and k not in members and (rest is None or k in rest)

    deps = [producer[c]] if counts(producer.get(c)) else []
    pc = producer.get(c)
    for around in (*chain, host) if host is not None else ():
        if pc is not None and pc not in around.members and pc > around.after:
            return None  # the condition is computed after a block around this one begins
    exports: set[int] = set()
    first_use = len(an.ops)
    for k in members:
        for w in operands(an, k):
            if counts(producer.get(w)) and w not in an.const and w not in free:
                deps.append(producer[w])
        w = an.outs[k][0]
        for u, _ in users.get(w, []):
            if u in members:
                continue
            if rest is not None and u not in rest:
                if w not in outer:
                    return None
                exports.add(w)  # read after the host's block
                continue
            exports.add(w)
            first_use = min(first_use, u)
    return deps, first_use, exports


def _place(
    an: Analysis,
    producer: dict[int, int],
    users: dict[int, list[tuple[int, int]]],
    c: int,
    members: frozenset[int],
    host: Region | None = None,
    free: frozenset[int] = frozenset(),
    negated: bool = False,
    chain: tuple[Region, ...] = (),
) -> Region | None:
    """Where the block goes: after every dependency it has, before every outside use.

    The dependencies and uses are :func:`region_span`'s.  ``after`` is -1 when no dependency
    counts (the block opens the function's, or the host's, block).
    """
    span = region_span(an, producer, users, c, members, host, free, chain)
    if span is None:
        return None
    deps, first_use, exports = span
    after = max(deps) if deps else -1
    if after >= first_use or not exports:
        return None
    return Region(c, members, tuple(sorted(exports)), after, negated=negated)
