"""C text of the printer's operands and instructions: literals, math macros, logic, selects.

:class:`Exprs` turns one analysed SX instruction (:mod:`pamgen.codegen.printer_analysis`) into
the C expression :mod:`pamgen.codegen.printer` prints: real selects and ``bool`` logic, status
words as integers (:mod:`pamgen.codegen.printer_bits`), every literal in the precision macro
``<P>_R(..)`` and every math call in ``<P>_<FUNC>(..)``.
"""

from __future__ import annotations

import casadi as ca

from pamgen.codegen.printer_analysis import BOOL, FLOOR_AS_CAST_MAX, Analysis, arity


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


class Exprs:
    """C text of operands and instructions, given the analysis (types, selects, ranges).

    Parameters
    ----------
    an : Analysis
        The kernel's analysis.
    prefix : str
        Upper-case symbol prefix of the literal and math macros.
    real : str
        C name of the real type.
    """

    def __init__(self, an: Analysis, prefix: str, real: str) -> None:
        self.an, self.P, self.real_t = an, prefix, real
        self.zero, self.one = f"{prefix}_R(0.0)", f"{prefix}_R(1.0)"
        self.inline: dict[int, str] = {}  # input slot -> its C rvalue, read where used
        self.names: dict[int, str] = {}  # work slot -> its name from the model (model.trace)
        self.bits: dict[int, int] = {}  # work slot -> its mask, printed as unsigned int
        self.chain: dict[int, tuple[int, int]] = {}  # a word's sum -> (sum so far, term)

    def v(self, w: int) -> str:
        """C name of work slot ``w``: the model's name, or ``w<slot>``."""
        return self.names.get(w, f"w{w}")

    def ctype(self, w: int) -> str:
        """C type of computed slot ``w``: ``bool``, ``unsigned int`` (a status word), real."""
        if w in self.bits:
            return "unsigned int"
        return "bool" if self.an.kind[w] == BOOL else self.real_t

    def is_bool(self, w: int) -> bool:
        """True if ``w`` is a computed flag (not a constant)."""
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
        """The C expression of instruction ``k`` (its result's value)."""
        an = self.an
        op, w = an.ops[k], an.outs[k][0]
        args = an.args[k][: arity(op)]
        if w in self.chain:  # the word re-associated: the running sum or-ed with a term
            acc, term = self.chain[w]
            return f"{self.v(acc)} | {self.v(term)}"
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
        if op == ca.OP_FLOOR and an.floor_is_nonnegative(args[0]):
            # never negative: below 2^24 truncation is floor, exactly; at or above it (an
            # integer in float already) and for NaN the library's floor
            x = self.real(args[0])
            lim = c_literal(FLOOR_AS_CAST_MAX, self.P)
            return f"({x} < {lim}) ? ({self.real_t})(int){x} : {self.P}_FLOOR({x})"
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
