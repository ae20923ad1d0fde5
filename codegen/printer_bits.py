"""Status words as integers: sums of distinct power-of-two flags printed as ``unsigned int``.

The kernels' status outputs are built in the model as sums of ``bit * flag`` terms
(:func:`pamgen.model.signals.status_bit`); CasADi has one scalar type, so printed literally each
term is a real select (``f ? 8.0 : 0.0``) and each sum a floating-point add.  Where every term
of such a sum is a distinct power of two, the same value is an integer: each term is printed
as ``f ? 8u : 0u`` (one shift of the flag) and each sum as ``a | b`` (the bits are disjoint, so
``|`` is ``+``), and the word becomes a real once, where it is stored (exact: it stays below
:data:`EXACT_MAX`, inside every real type's integers).

Only a slot whose every reader is such a sum or an output is printed as an integer, and only
one printed at the top level (not inside a guarded block, not taken by a folded select): any
other reader would need a conversion back, which costs more than the select it replaces.
"""

from __future__ import annotations

from collections.abc import Mapping, Set
from dataclasses import dataclass, field

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, Analysis, arity, operands
from pamgen.codegen.printer_analysis import readers as read_by

#: the largest word printed as an integer (an exact integer in float: 2^24)
EXACT_MAX = 2**24


def _power_of_two(a: Analysis, w: int) -> int | None:
    """The value of constant slot ``w`` if it is a power of two below EXACT_MAX."""
    if w not in a.const:
        return None
    v = a.const[w]
    if v < 1.0 or v >= EXACT_MAX or not float(v).is_integer():
        return None
    n = int(v)
    return n if (n & (n - 1)) == 0 else None


def bit_words(a: Analysis, skipped: Set[int]) -> dict[int, int]:
    """Slots to print as ``unsigned int``, each with the bits it may hold.

    Parameters
    ----------
    a : Analysis
        The analysis of the kernel (:func:`pamgen.codegen.printer_analysis.analyse`).
    skipped : set of int
        Instructions not printed at the top level (guarded blocks, folded selects, dead work).

    Returns
    -------
    dict of int to int
        Work slot -> the mask of the bits it can carry: a flag's term ``if_else_zero(f, 2^k)``,
        ``2^k * f`` or ``twice(f)`` read by a sum, or the sum of two such words with disjoint
        masks.
    """
    return _words(a, skipped)[0]


def _words(
    a: Analysis, skipped: Set[int]
) -> tuple[dict[int, int], dict[int, tuple[int, ...]], dict[int, list[int]]]:
    """The words (slot -> mask), their parts (a sum's two operands, a term's none), readers."""
    n = len(a.ops)
    words: dict[int, int] = {}
    parts: dict[int, tuple[int, ...]] = {}
    for k in range(n):
        op, w = a.ops[k], a.outs[k][0]
        if k in skipped or op == ca.OP_OUTPUT or w not in a.live or w in a.select:
            continue
        args = a.args[k][: arity(op)] if op not in (ca.OP_INPUT, ca.OP_CONST) else []
        if op == ca.OP_IF_ELSE_ZERO:
            bit = _power_of_two(a, args[1])
            if bit is not None:
                words[w], parts[w] = bit, ()
        elif op == ca.OP_MUL:
            for flag, const in (args, args[::-1]):
                bit = _power_of_two(a, const)
                if bit is not None and a.kind.get(flag) == BOOL and flag not in a.const:
                    words[w], parts[w] = bit, ()
                    break
        elif op == ca.OP_TWICE and a.kind.get(args[0]) == BOOL:
            words[w], parts[w] = 2, ()
        elif op == ca.OP_ADD and all(x in words for x in args):
            m0, m1 = words[args[0]], words[args[1]]
            if m0 & m1 == 0 and (m0 | m1) < EXACT_MAX:
                words[w], parts[w] = m0 | m1, tuple(args)
    # keep a word only while every reader is a kept word's sum or an output
    readers = {
        x: [-1 if a.ops[r] == ca.OP_OUTPUT else a.outs[r][0] for r in rs]
        for x, rs in read_by(a).items()
    }
    changed = True
    while changed:
        changed = False
        for w in list(words):
            ok = all(r == -1 or (r in words and w in parts[r]) for r in readers.get(w, []))
            if not ok or any(x not in words for x in parts[w]):
                del words[w]
                changed = True
    # a lone term (a flag stored as a real) is no sum: its select stays
    summed = {x for w in words for x in parts[w]}
    words = {w: m for w, m in words.items() if parts[w] or w in summed}
    return words, {w: parts[w] for w in words}, readers


@dataclass
class WordSchedule:
    """Where the printer emits each status word's work (:func:`schedule_words`).

    Attributes
    ----------
    at : dict of int to list of int
        Point (the top-level instruction after which, -1: the start) -> instructions emitted
        there: the flag logic only the word reads and the terms (CasADi's order), then the
        running sums (in the order of the list: each reads the one before).
    moved : set of int
        Those instructions (not printed where CasADi put them).
    chain : dict of int to tuple of int
        Slot of a sum -> (the sum so far, the term) it is printed as: ``a | b``.
    ready : dict of int to int
        Slot -> point after which its value is final, for the moved values.
    """

    at: dict[int, list[int]] = field(default_factory=dict)
    moved: set[int] = field(default_factory=set)
    chain: dict[int, tuple[int, int]] = field(default_factory=dict)
    ready: dict[int, int] = field(default_factory=dict)


def schedule_words(a: Analysis, skipped: Set[int], point: Mapping[int, int]) -> WordSchedule:
    """Each word's bits or-ed in as soon as each flag is final, not all at the end.

    CasADi computes a status word where its output needs it, after everything else: every
    flag it reads stays live to the end of the kernel (registers or stack slots).  Here each
    term, and the flag logic only that term reads, is emitted as soon as its operands exist
    (``point``: slot -> the top-level point after which it does), and the word is re-associated
    into a running ``|`` in the order the terms become final (the bits are disjoint: the same
    value in any order), so each flag dies where its bit is taken.

    Parameters
    ----------
    a : Analysis
        The analysis of the kernel.
    skipped : set of int
        Instructions not printed at the top level.
    point : mapping of int to int
        Slot -> point after which its value exists (inputs and constants: -1).

    Returns
    -------
    WordSchedule
        The placement.
    """
    words, parts, readers = _words(a, skipped)
    producer = {a.outs[k][0]: k for k in range(len(a.ops)) if a.ops[k] != ca.OP_OUTPUT}
    out = WordSchedule()
    for root in sorted(w for w in words if parts[w] and set(readers.get(w, [])) == {-1}):
        sums, terms, stack = [], [], [root]
        while stack:
            w = stack.pop()
            (sums if parts[w] else terms).append(w)
            stack.extend(parts[w])
        # the flag logic only this word reads (top-level flags whose every reader is in it)
        mine = set(sums) | set(terms)
        changed = True
        while changed:
            changed = False
            for w in list(mine):
                k = producer[w]
                for x in operands(a, k):
                    m = producer.get(x)
                    if (
                        x in mine
                        or m is None
                        or m in skipped
                        or a.ops[m] in (ca.OP_INPUT, ca.OP_CONST)
                        or a.kind.get(x) != BOOL
                        or x in a.select
                        or not all(r in mine for r in readers.get(x, []))
                    ):
                        continue
                    mine.add(x)
                    changed = True
        logic = sorted((w for w in mine if w not in sums), key=lambda w: producer[w])
        ready: dict[int, int] = {}
        for w in logic:  # in CasADi's order: operands first
            k = producer[w]
            ops = operands(a, k)
            ready[w] = max([ready.get(x, point.get(x, -1)) for x in ops] + [-1])
        order = sorted(terms, key=lambda w: (ready[w], producer[w]))
        chain_slots = sorted((w for w in sums if w != root), key=lambda w: producer[w]) + [root]
        at: dict[int, list[int]] = {}
        for w in logic:
            at.setdefault(ready[w], []).append(producer[w])
        acc = order[0]
        for s_w, t in zip(chain_slots, order[1:], strict=True):
            out.chain[s_w] = (acc, t)
            ready[s_w] = max(ready[acc], ready[t])
            at.setdefault(ready[s_w], []).append(producer[s_w])
            acc = s_w
        for p, ks in at.items():
            out.at.setdefault(p, []).extend(ks)
        out.moved |= {producer[w] for w in mine}
        out.ready.update(ready)
    return out
