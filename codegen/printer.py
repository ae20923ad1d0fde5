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

from pamgen.codegen.printer_analysis import BOOL, Analysis, analyse, arity
from pamgen.codegen.printer_bits import bit_words
from pamgen.codegen.printer_regions import Region, find_regions


class PrinterError(Exception):
    """The SX graph contains an operation this printer cannot express in C."""


_BINARY_INFIX = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*", ca.OP_DIV: "/"}
_UNARY_MATH = {
    ca.OP_EXP: "EXP",
    ca.OP_LOG: "LOG",
    ca.OP_SQRT: "SQRT",
    ca.OP_SIN: "SIN",
    ca.OP_COS: "COS",
    ca.OP_TAN: "TAN",
    ca.OP_TANH: "TANH",
    ca.OP_SINH: "SINH",
    ca.OP_COSH: "COSH",
    ca.OP_EXPM1: "EXPM1",
    ca.OP_LOG1P: "LOG1P",
    ca.OP_FABS: "FABS",
    ca.OP_FLOOR: "FLOOR",
    ca.OP_CEIL: "CEIL",
    ca.OP_ATAN: "ATAN",
    ca.OP_ASIN: "ASIN",
    ca.OP_ACOS: "ACOS",
    ca.OP_SIGN: "SIGN",
}
_BINARY_MATH = {
    ca.OP_POW: "POW",
    ca.OP_CONSTPOW: "POW",
    ca.OP_FMIN: "FMIN",
    ca.OP_FMAX: "FMAX",
    ca.OP_ATAN2: "ATAN2",
    ca.OP_FMOD: "FMOD",
    ca.OP_HYPOT: "HYPOT",
    ca.OP_COPYSIGN: "COPYSIGN",
}
_COMPARE = {ca.OP_LT: "<", ca.OP_LE: "<=", ca.OP_EQ: "==", ca.OP_NE: "!="}

#: math macros the printed code may use; ``<prefix>_types.h`` defines each for both precisions
MATH_MACROS: tuple[str, ...] = tuple(sorted(set(_UNARY_MATH.values()) | set(_BINARY_MATH.values())))


def c_literal(value: float, prefix: str) -> str:
    """A floating literal of the configured precision, e.g. ``PAM_R(1.26)``.

    Parameters
    ----------
    value : float
        Finite value; ``repr`` round-trips a double exactly.
    prefix : str
        Upper-case symbol prefix.

    Returns
    -------
    str
        The literal, negative values parenthesised.
    """
    if value != value or value in (float("inf"), float("-inf")):
        raise PrinterError(f"non-finite constant {value!r} in the graph")
    text = repr(float(abs(value)))
    lit = f"{prefix}_R({text})"
    return f"(-{lit})" if value < 0 or (value == 0 and str(value).startswith("-")) else lit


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
        a ``/* --- section --- */`` header (:mod:`pamgen.model.trace`). Their bindings in
        ``outputs`` are ignored.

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
    ex = _Exprs(an, prefix, real)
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
    inplace = inplace or {}
    # inputs read from memory at each use instead of held in a local (the compiler reloads a
    # value rather than spilling it); never an input an output may alias (its stores wait
    # for its reads)
    inline_inputs = (
        {i for i in range(len(inputs)) if i not in set(inplace.values())} if inline_reads else set()
    )
    # nonzeros of aliased inputs that will be read, and stores waiting for such a read
    pending_reads = {
        (ins[k][0], ins[k][1]) for k in range(n) if ops[k] == ca.OP_INPUT and outs[k][0] in an.live
    }
    deferred: dict[tuple[int, int], list[str]] = {}
    n_ops = 0
    # an input read at each use is readable anywhere: a guarded block may come before the
    # instruction CasADi ordered the read at (the read is bound here, not where it stands)
    free: set[int] = set()
    for k in range(n):
        if ops[k] == ca.OP_INPUT and outs[k][0] in an.live and ins[k][0] in inline_inputs:
            ex.inline[outs[k][0]] = inputs[ins[k][0]][ins[k][1]]
            free.add(outs[k][0])
    regions = find_regions(an, frozenset(free)) if guard_regions else []
    in_region = {k for r in regions for k in r.members}
    in_region |= {k for r in regions for kid in r.children for k in kid.members}
    blocks: dict[int, list[Region]] = {}
    for r in regions:
        blocks.setdefault(r.after, []).append(r)
    folded, unexported, dead = _fold_selects(an, regions, in_region, free)
    # status words: sums of distinct power-of-two flags, as integers (printer_bits)
    ex.bits = bit_words(an, in_region | set(folded) | dead)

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
        lines.append(f"{pad}if ({ex.cond(r.cond)}) {{")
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
        if kids:
            raise PrinterError(f"{fn.name()}: a nested region has no use in its host")
        for k, inner, _outer in mine:
            value = ex.zero if inner is None else ex.real(inner)
            lines.append(f"{pad}    {ex.v(outs[k][0])} = {value};")
            count += 1
        lines.append(f"{pad}}}")
        return count

    def emit_blocks(after: int) -> int:
        return sum(emit_region(r, "") for r in blocks.get(after, []))

    n_ops += emit_blocks(-1)
    for k in range(n):
        op, a, o = ops[k], ins[k], outs[k]
        if k in in_region or k in folded or k in dead:
            if k not in in_region:
                n_ops += emit_blocks(k)
            continue
        if op == ca.OP_CONST:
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
            store = f"{outputs[o[0]][o[1]]} = {ex.real(a[0])};"
            alias = (inplace[o[0]], o[1]) if o[0] in inplace else None
            if alias in pending_reads:
                deferred.setdefault(alias, []).append(store)
            else:
                lines.append(store)
            n_ops += emit_blocks(k)
            continue
        if o[0] in an.live:
            ctype = ex.ctype(o[0])
            section(k)
            lines.append(f"const {ctype} {ex.v(o[0])} = {ex.expr(k)};")
            n_ops += 1
        n_ops += emit_blocks(k)
    if deferred:
        waiting = ", ".join(f"{fn.name_in(i)}[{j}]" for i, j in sorted(deferred))
        raise PrinterError(f"{fn.name()}: stores wait for reads of {waiting} that never came")
    return PrintedKernel(lines, n_ops, frozenset(used))


def _fold_selects(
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
                inner, outer = x, y
            elif negation.get(d) == r.cond:
                inner, outer = y, x
            else:
                continue
            if before(outer, r) and (inner in r.exports or before(inner, r)):
                folded[k] = (inner, outer, r)
                break

    def operands(k: int) -> list[int]:
        w = an.outs[k][0]
        if an.ops[k] == ca.OP_OUTPUT:
            return [an.args[k][0]]
        return list(an.select[w]) if w in an.select else an.args[k][: arity(an.ops[k])]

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
        for x in operands(k):
            reads[x] = reads.get(x, 0) + 1
            if k not in in_region:
                outside[x] = outside.get(x, 0) + 1
    for inner, outer, _r in folded.values():
        for x in (inner, outer):
            if x is not None:
                reads[x] = reads.get(x, 0) + 1
    for r in regions:  # the blocks' conditions
        for c in (r.cond, *(kid.cond for kid in r.children)):
            reads[c] = reads.get(c, 0) + 1
    unexported = {
        x for x, _, r in folded.values() if x is not None and x in r.exports and not outside.get(x)
    }
    # a nested region's exports are the host's: keep them declared
    for r in regions:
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
                for x in operands(k):
                    reads[x] -= 1
    return folded, unexported, dead


#: the section of the work after the last traced value (stores of the outputs)
OUTPUTS_SECTION = "Outputs"


def _trace_sections(an: Analysis, trace: Sequence[tuple[str, str]], ex: _Exprs) -> dict[int, str]:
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


class _Exprs:
    """C text of operands and instructions, given the analysis (types, selects, ranges)."""

    def __init__(self, an: Analysis, prefix: str, real: str) -> None:
        self.an, self.P, self.real_t = an, prefix, real
        self.zero, self.one = f"{prefix}_R(0.0)", f"{prefix}_R(1.0)"
        self.inline: dict[int, str] = {}  # input slot -> its C rvalue, read where used
        self.names: dict[int, str] = {}  # work slot -> its name from the model (model.trace)
        self.bits: dict[int, int] = {}  # work slot -> its mask, printed as unsigned int

    def v(self, w: int) -> str:
        """C name of work slot ``w``: the model's name, or ``w<slot>``."""
        return self.names.get(w, f"w{w}")

    def ctype(self, w: int) -> str:
        """C type of computed slot ``w``: ``bool``, ``unsigned int`` (a status word), real."""
        if w in self.bits:
            return "unsigned int"
        return "bool" if self.an.kind[w] == BOOL else self.real_t

    def is_bool(self, w: int) -> bool:
        return w not in self.an.const and self.an.kind.get(w) == BOOL

    def real(self, w: int) -> str:
        """Operand ``w`` as a real (a flag becomes 1 or 0)."""
        if w in self.an.const:
            return c_literal(self.an.const[w], self.P)
        if self.is_bool(w):
            return self.select(self.v(w), self.one, self.zero)
        if w in self.bits:
            return f"({self.real_t}){self.v(w)}"
        return self.inline.get(w, self.v(w))

    def select(self, c: str, a: str, b: str) -> str:
        """``c ? a : b`` of two computed values, as the call ``<P>_SELECT(c, a, b)``."""
        return f"{self.P}_SELECT({c}, {a}, {b})"

    def cond(self, w: int) -> str:
        """Operand ``w`` as a condition (a real is true when non-zero, as in CasADi)."""
        if self.is_bool(w):
            return self.v(w)
        return f"({self.real(w)} != {self.zero})"

    def expr(self, k: int) -> str:
        an = self.an
        op, w = an.ops[k], an.outs[k][0]
        args = an.args[k][: arity(op)]
        if w in self.bits:
            if op == ca.OP_ADD:  # disjoint bits: | is +
                return f"{self.v(args[0])} | {self.v(args[1])}"
            flag = args[0] if op != ca.OP_MUL or args[1] in an.const else args[1]
            return f"{self.cond(flag)} ? {self.bits[w]}u : 0u"
        if w in an.select:
            c, x, y = an.select[w]
            if an.kind[w] == BOOL:
                return f"{self.P}_SELECT_FLAG({self.cond(c)}, {self.v(x)}, {self.v(y)})"
            return self.select(self.cond(c), self.real(x), self.real(y))
        if op in _COMPARE:
            return f"{self.real(args[0])} {_COMPARE[op]} {self.real(args[1])}"
        if op == ca.OP_NOT:
            a0 = args[0]
            return f"!{self.v(a0)}" if self.is_bool(a0) else f"{self.real(a0)} == {self.zero}"
        if op in (ca.OP_AND, ca.OP_OR) or (op == ca.OP_MUL and an.kind[w] == BOOL):
            join = "OR" if op == ca.OP_OR else "AND"
            return f"{self.P}_{join}({self.cond(args[0])}, {self.cond(args[1])})"
        if op == ca.OP_IF_ELSE_ZERO:
            if an.kind[w] == BOOL:
                return f"{self.P}_AND({self.cond(args[0])}, {self.v(args[1])})"
            return self.select(self.cond(args[0]), self.real(args[1]), self.zero)
        if op == ca.OP_MUL:
            flag = [x for x in args if self.is_bool(x)]
            other = [x for x in args if x in an.const]
            if len(flag) == 1 and len(other) == 1:  # c * flag: exactly c or a signed zero
                c = an.const[other[0]]
                return self.select(
                    self.v(flag[0]), c_literal(c, self.P), c_literal(0.0 * c, self.P)
                )
        if op == ca.OP_TWICE and self.is_bool(args[0]):
            return self.select(self.v(args[0]), f"{self.P}_R(2.0)", self.zero)
        if op == ca.OP_ASSIGN and an.kind[w] == BOOL:
            return self.v(args[0])
        if op == ca.OP_FLOOR and an.floor_is_cast(args[0]):
            # value known to lie in [0, 2^24] and not NaN: truncation is floor, exactly
            return f"({self.real_t})(int){self.real(args[0])}"
        return _expr(op, [self.real(x) for x in args], self.P)


def _expr(op: int, a: list[str], prefix: str) -> str:
    one = f"{prefix}_R(1.0)"
    if op in _BINARY_INFIX:
        return f"{a[0]} {_BINARY_INFIX[op]} {a[1]}"
    if op in _UNARY_MATH:
        return f"{prefix}_{_UNARY_MATH[op]}({a[0]})"
    if op in _BINARY_MATH:
        return f"{prefix}_{_BINARY_MATH[op]}({a[0]}, {a[1]})"
    simple = {
        ca.OP_NEG: f"-{a[0]}",
        ca.OP_SQ: f"{a[0]} * {a[0]}",
        ca.OP_TWICE: f"{a[0]} + {a[0]}",
        ca.OP_INV: f"{one} / {a[0]}",
        ca.OP_ASSIGN: a[0],
    }
    if op in simple:
        return simple[op]
    raise PrinterError(f"unsupported CasADi operation code {op}")
