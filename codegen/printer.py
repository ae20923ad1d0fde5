"""C printer for CasADi SX functions: the one path from the symbolic graph to C statements.

CasADi's own ``CodeGenerator`` hard-codes double math (``tanh``, double literals) so a float
build silently promotes, and it emits ``casadi_int`` work arrays.  This printer walks the SX
instruction list of a ``casadi.Function`` instead and prints one ``const`` local per
instruction (static single assignment: the compiler allocates registers, no work array, no
mutable state), with every literal wrapped in the precision macro ``<P>_R(..)`` and every math
call in ``<P>_<FUNC>(..)`` (see the generated ``<prefix>_types.h``).  Statements keep CasADi's
instruction order: an input is read where it is first needed and an output is stored as soon as
it is final, which keeps few values live (small stack frames on the target).  An output that
is declared to alias an input (``inplace``, e.g. the state updated in place) is stored only
after that input's nonzero has been read.

Logic is printed as logic (:mod:`pamgen.codegen.printer_analysis`): comparisons and their
combinations are ``const bool`` flags joined with ``!``, ``<P>_AND`` and ``<P>_OR``; CasADi's
``if_else(c, a, b)`` (``if_else_zero(c, a) + if_else_zero(!c, b)`` in the graph) is one select
``<P>_SELECT(c, a, b)``. Selects, ``&&`` and ``||`` are calls of static inline functions of
``<prefix>_types.h`` (``c ? a : b``, ``a && b``, ``a || b`` of two computed values): the
compiler inlines them, and a static analyser sees one call per operation instead of thousands
of chained conditional evaluations (cppcheck's value-flow analysis of those does not finish); a
flag enters arithmetic only through ``<P>_SELECT(f, 1, 0)``; ``floor`` of a value
clamped to a small non-negative range is an integer conversion instead of a libm call.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, Analysis, analyse
from pamgen.codegen.printer_bits import bit_words, schedule_words
from pamgen.codegen.printer_exprs import MATH_MACROS, Exprs, PrinterError, c_literal
from pamgen.codegen.printer_fold import fold_selects
from pamgen.codegen.printer_hoist import placed_regions
from pamgen.codegen.printer_regions import Region, walk
from pamgen.codegen.printer_schedule import early_stores, output_work, ready_points

__all__ = [
    "MATH_MACROS",
    "OUTPUTS_SECTION",
    "PrintedKernel",
    "PrinterError",
    "c_literal",
    "print_kernel",
]


@dataclass(frozen=True)
class PrintedKernel:
    """C body of one kernel.

    Attributes
    ----------
    lines : list of str
        Statements, without indentation.
    n_ops : int
        Number of printed arithmetic instructions.
    used_inputs : frozenset of int
        Indices of the function inputs that are read at all.
    """

    lines: list[str]
    n_ops: int
    used_inputs: frozenset[int]


def print_kernel(
    fn: ca.Function,
    inputs: Sequence[Sequence[str]],
    outputs: Sequence[Sequence[str]],
    prefix: str,
    real: str,
    inplace: dict[int, int] | None = None,
    guard_regions: bool = True,
    inline_reads: bool = True,
    trace: Sequence[tuple[str, str]] = (),
) -> PrintedKernel:
    """Print the instructions of an SX function as C statements.

    Parameters
    ----------
    fn : casadi.Function
        SX function built with ``live_variables=False``.
    inputs : sequence of sequence of str
        For each input of ``fn``, one C rvalue per nonzero (e.g. ``prm->load_mass_kg``).
    outputs : sequence of sequence of str
        For each output of ``fn``, one C lvalue per nonzero.
    prefix : str
        Upper-case symbol prefix for literal and math macros (``PAM``).
    real : str
        C name of the real type (``pam_real``).
    inplace : dict of int to int, optional
        Output index -> input index it may alias (same layout, nonzero by nonzero).
    guard_regions : bool
        Compute work that only a select's rarely true branch needs inside ``if`` blocks
        (:mod:`pamgen.codegen.printer_regions`); the values are the same either way.
    inline_reads : bool
        Read inputs at each use (``prm->x`` in the expression) rather than into a local.
    trace : sequence of (str, str)
        ``(section, name)`` of the first ``len(trace)`` outputs of ``fn``: not stored, but
        the value each one reads is printed as a local of that name, and the instructions
        before it (CasADi's depth-first order: what it needs that no earlier one did) under
        a ``/* --- section --- */`` header (:mod:`pamgen.model.trace`); work the printer
        moves earlier for a guarded block (:mod:`pamgen.codegen.printer_hoist`) stands under
        the header of the place it moved to. Their bindings in ``outputs`` are ignored.

    Returns
    -------
    PrintedKernel
        The statements.

    Raises
    ------
    PrinterError
        For unsupported operations or binding lists of the wrong length.
    """
    if not fn.is_a("SXFunction"):
        raise PrinterError(f"{fn.name()} is not an SX function")
    if len(inputs) != fn.n_in() or len(outputs) != fn.n_out():
        raise PrinterError(
            f"{fn.name()}: {fn.n_in()} inputs and {fn.n_out()} outputs "
            f"({', '.join(fn.name_in())}; {', '.join(fn.name_out())}), bindings given for "
            f"{len(inputs)} and {len(outputs)}"
        )
    for i, names in enumerate(inputs):
        if len(names) != fn.nnz_in(i):
            raise PrinterError(
                f"{fn.name()}: input {i} ({fn.name_in(i)}) has {fn.nnz_in(i)} nonzeros, "
                f"{len(names)} bindings given"
            )
    for i, names in enumerate(outputs):
        if i < len(trace):
            if fn.nnz_out(i) != 1:
                raise PrinterError(
                    f"{fn.name()}: traced output {trace[i][1]!r} must be a scalar, "
                    f"has {fn.nnz_out(i)} nonzeros"
                )
            continue
        if len(names) != fn.nnz_out(i):
            raise PrinterError(
                f"{fn.name()}: output {i} ({fn.name_out(i)}) has {fn.nnz_out(i)} nonzeros, "
                f"{len(names)} bindings given"
            )
    an = analyse(fn, len(trace))
    ops, ins, outs = an.ops, an.args, an.outs
    n = len(ops)
    written = [outs[k][0] for k in range(n) if ops[k] != ca.OP_OUTPUT]
    if len(written) != len(set(written)):
        raise PrinterError(
            f"{fn.name()}: work slots are reused; build the function with "
            "{'live_variables': False} (one slot per instruction)"
        )
    inplace = inplace or {}
    # inputs read from memory at each use instead of held in a local (the compiler reloads a
    # value rather than spilling it); never an input an output may alias (its stores wait
    # for its reads)
    inline_inputs = (
        {i for i in range(len(inputs)) if i not in set(inplace.values())} if inline_reads else set()
    )
    # an input read at each use is readable anywhere: a guarded block may come before the
    # instruction CasADi ordered the read at (the read is bound here, not where it stands)
    free = {
        outs[k][0]
        for k in range(n)
        if ops[k] == ca.OP_INPUT and outs[k][0] in an.live and ins[k][0] in inline_inputs
    }
    regions: list[Region] = []
    if guard_regions:
        # pure work a region's block reads, moved before the block's first outside use
        # (printer_hoist): the instruction order the rest of the printer follows, and the
        # regions placed in it
        an, regions = placed_regions(an, frozenset(free))
        ops, ins, outs = an.ops, an.args, an.outs
    ex = Exprs(an, prefix, real)
    lines: list[str] = []
    sections = _trace_sections(an, trace, ex)
    heading = [""]

    def section(k: int, indent: str = "") -> None:
        """Print the header of ``k``'s section before its first line (in ``if`` blocks too)."""
        title = sections.get(k, heading[0])
        if title != heading[0]:
            lines.append(f"{indent}/* --- {title} --- */")
            heading[0] = title

    used: set[int] = set()
    # nonzeros of aliased inputs that will be read, and stores waiting for such a read
    pending_reads = {
        (ins[k][0], ins[k][1]) for k in range(n) if ops[k] == ca.OP_INPUT and outs[k][0] in an.live
    }
    deferred: dict[tuple[int, int], list[str]] = {}
    n_ops = 0
    for k in range(n):
        if outs[k][0] in free and ops[k] == ca.OP_INPUT:
            ex.inline[outs[k][0]] = inputs[ins[k][0]][ins[k][1]]
    in_region = {k for r in walk(regions) for k in r.members}
    blocks: dict[int, list[Region]] = {}
    for r in regions:
        blocks.setdefault(r.after, []).append(r)
    folded, unexported, dead = fold_selects(an, regions, in_region, free)
    skipped = in_region | set(folded) | dead
    point = ready_points(an, regions, folded, in_region, free)
    # status words: sums of distinct power-of-two flags, as integers, each bit or-ed in where
    # its flag is final (printer_bits); then the work only outputs read, as soon as its
    # operands exist (printer_schedule)
    ex.bits = bit_words(an, skipped)
    words = schedule_words(an, skipped, point)
    ex.chain = words.chain
    at, ready = output_work(an, skipped | words.moved, {**point, **words.ready}, set(blocks))
    for p, ks in words.at.items():
        at.setdefault(p, []).extend(ks)
    for ks in at.values():  # CasADi's order, a word's running sums last (in their order)
        ks.sort(key=lambda k: (outs[k][0] in ex.chain, 0 if outs[k][0] in ex.chain else k))
    moved_work = words.moved | {k for ks in at.values() for k in ks}

    def emit_region(r: Region, pad: str, declared: frozenset[int] = frozenset()) -> int:
        count = 0
        mine = [(k, x, b) for k, (x, b, rr) in folded.items() if rr is r]
        for w in (w for w in r.exports if w not in declared and w not in unexported):
            is_b = an.kind[w] == BOOL
            lines.append(
                f"{pad}{'bool' if is_b else real} {ex.v(w)} = {'false' if is_b else ex.zero};"
            )
        # a select on the region's condition whose other value exists before the block: the
        # variable starts at that value and the block assigns the region's (one branch, no
        # select: the same value either way)
        for k, _inner, outer in mine:
            value = ex.zero if outer is None else ex.real(outer)
            lines.append(f"{pad}{real} {ex.v(outs[k][0])} = {value};")
        cond = ex.cond(r.cond)
        lines.append(f"{pad}if ({'!' + cond if r.negated else cond}) {{")
        kids = sorted(r.children, key=lambda kid: kid.after)
        for m in sorted(r.members):
            while kids and kids[0].after < m:  # a child before the first member after it
                count += emit_region(kids.pop(0), pad + "    ", frozenset(r.exports))
            section(m, pad + "    ")
            w = outs[m][0]
            ctype = "bool" if an.kind[w] == BOOL else real
            exported = w in r.exports and w not in unexported
            head = f"{ex.v(w)} =" if exported else f"const {ctype} {ex.v(w)} ="
            lines.append(f"{pad}    {head} {ex.expr(m)};")
            count += 1
        for kid in kids:  # after the host's last member: its values are read after the block
            count += emit_region(kid, pad + "    ", frozenset(r.exports))
        for k, inner, _outer in mine:
            value = ex.zero if inner is None else ex.real(inner)
            lines.append(f"{pad}    {ex.v(outs[k][0])} = {value};")
            count += 1
        lines.append(f"{pad}}}")
        return count

    def store(k: int) -> None:
        """The store of output instruction ``k`` (after its aliased input's read, if any)."""
        o = outs[k]
        text = f"{outputs[o[0]][o[1]]} = {ex.real(ins[k][0])};"
        alias = (inplace[o[0]], o[1]) if o[0] in inplace else None
        if alias in pending_reads:
            deferred.setdefault(alias, []).append(text)
        else:
            lines.append(text)

    # each output is stored as soon as its value is final (printer_schedule.early_stores)
    stores_of = early_stores(an, len(trace))

    def stored(slots: list[int]) -> None:
        for w in slots:
            for j in stores_of.get(w, []):
                store(j)

    def statement(k: int) -> None:
        w = outs[k][0]
        lines.append(f"const {ex.ctype(w)} {ex.v(w)} = {ex.expr(k)};")
        stored([w])

    def emit_blocks(after: int) -> int:
        count = 0
        for r in blocks.get(after, []):
            count += emit_region(r, "")
            taken = [outs[k][0] for k, (_, _, rr) in folded.items() if rr is r]
            stored([*r.exports, *taken])
        for k in at.get(after, []):
            statement(k)
            count += 1
        return count

    moved = {j for js in stores_of.values() for j in js} | moved_work
    n_ops += emit_blocks(-1)
    for k in range(n):
        op, a, o = ops[k], ins[k], outs[k]
        if k in in_region or k in folded or k in dead:
            if k not in in_region:
                n_ops += emit_blocks(k)
            continue
        if op == ca.OP_CONST or k in moved:
            n_ops += emit_blocks(k)
            continue
        if op == ca.OP_INPUT:
            if o[0] in an.live:
                used.add(a[0])
                if a[0] in inline_inputs:
                    ex.inline[o[0]] = inputs[a[0]][a[1]]  # read at every use
                else:
                    lines.append(f"const {real} {ex.v(o[0])} = {inputs[a[0]][a[1]]};")
                pending_reads.discard((a[0], a[1]))
                lines += deferred.pop((a[0], a[1]), [])
            n_ops += emit_blocks(k)
            continue
        if op == ca.OP_OUTPUT and o[0] < len(trace):
            n_ops += emit_blocks(k)
            continue
        if op == ca.OP_OUTPUT:
            store(k)
            n_ops += emit_blocks(k)
            continue
        if o[0] in an.live:
            section(k)
            statement(k)
            n_ops += 1
        n_ops += emit_blocks(k)
    if deferred:
        waiting = ", ".join(f"{fn.name_in(i)}[{j}]" for i, j in sorted(deferred))
        raise PrinterError(f"{fn.name()}: stores wait for reads of {waiting} that never came")
    return PrintedKernel(lines, n_ops, frozenset(used))


#: the section of the work after the last traced value (stores of the outputs)
OUTPUTS_SECTION = "Outputs"


def _trace_sections(an: Analysis, trace: Sequence[tuple[str, str]], ex: Exprs) -> dict[int, str]:
    """Section title per instruction, and the traced names of their slots into ``ex.names``."""
    if not trace:
        return {}
    sections: dict[int, str] = {}
    inputs = {an.outs[k][0] for k, op in enumerate(an.ops) if op == ca.OP_INPUT}
    cur = 0
    for k, op in enumerate(an.ops):
        sections[k] = trace[cur][0] if cur < len(trace) else OUTPUTS_SECTION
        if op == ca.OP_OUTPUT and an.outs[k][0] < len(trace):
            w, name = an.args[k][0], trace[an.outs[k][0]][1]
            if name in ex.names.values():
                raise PrinterError(f"traced name {name!r} is given twice")
            # a constant or an input keeps its literal or its read, a value no output needs is
            # not printed at all; a slot named twice (two names for one value) keeps the first
            if w in an.live and w not in an.const and w not in inputs and w not in ex.names:
                ex.names[w] = name
            cur = an.outs[k][0] + 1
    return sections
