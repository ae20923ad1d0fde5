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

from collections.abc import Set

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, Analysis, arity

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
    readers: dict[int, list[int]] = {}
    for k in range(n):
        op = a.ops[k]
        if op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        w = a.outs[k][0]
        if op != ca.OP_OUTPUT and (w not in a.live or k in skipped):
            reads = a.args[k][: arity(op)] if k in skipped and w in a.live else []
        elif op == ca.OP_OUTPUT:
            reads = [a.args[k][0]] if a.outs[k][0] >= a.n_trace else []
        else:
            reads = list(a.select[w]) if w in a.select else a.args[k][: arity(op)]
        for x in reads:
            readers.setdefault(x, []).append(-1 if op == ca.OP_OUTPUT else w)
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
    return {w: m for w, m in words.items() if parts[w] or w in summed}
