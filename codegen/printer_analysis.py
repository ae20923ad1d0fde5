"""Analysis of a CasADi SX instruction list before printing: types, selects, ranges, liveness.

CasADi's SX graph has one scalar type: a comparison yields the real 0.0 or 1.0, ``a && b`` is
often written as ``a * b`` of two such flags, and ``if_else(c, a, b)`` (non-short-circuit) is
built as ``if_else_zero(c, a) + if_else_zero(!c, b)``.  Printed literally, that is floating
arithmetic on flags (``(x <= 1e30) ? 1.0 : 0.0`` multiplied together, a select of ``a``, a
select of ``b`` and an add).  This module recovers what the graph means so the printer can
write C with boolean logic and real selects:

* :func:`analyse` types every work slot as :data:`BOOL` (a value that is exactly 0 or 1 and
  produced by logic: comparisons, ``!``, ``&&``, ``||``, the product or a select of two flags)
  or :data:`REAL`;
* it finds the ``if_else`` pairs ``if_else_zero(c, a) + if_else_zero(!c, b)`` and records
  them as one select ``c ? a : b``;
* it tracks a value range for each slot through constants and compare-and-select ``fmin`` /
  ``fmax`` with a constant bound, so that ``floor`` of a value known to lie in
  ``[0, 2^24]`` (and not NaN) can be printed as an integer conversion;
* it marks which slots are still read once the selects replace their parts (the ``!c`` and
  the two half-selects of a fused pair are dropped when nothing else reads them).

Every rewrite gives the same value as CasADi's own evaluation of the graph (the Python
reference), with one exception that no caller can observe through ``==``: a fused select
returns a ``-0.0`` branch value as ``-0.0`` where ``x + 0.0`` gave ``+0.0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca

from pamgen.model.casadi_graph import arity

#: slot types
REAL, BOOL = "real", "bool"

COMPARE_OPS = frozenset({ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE})
LOGIC_OPS = frozenset({ca.OP_NOT, ca.OP_AND, ca.OP_OR})
#: largest integer-valued range whose floor is printed as a conversion (exact in float too)
FLOOR_AS_CAST_MAX = float(2**24)


@dataclass(frozen=True)
class Range:
    """Closed value range of a slot; ``nan`` says whether the value may be NaN."""

    lo: float = -math.inf
    hi: float = math.inf
    nan: bool = True


UNKNOWN = Range()


@dataclass
class Analysis:
    """What :func:`analyse` found; every dict is keyed by work slot.

    Attributes
    ----------
    ops, args, outs : list
        Operation code, operand slots and result slots of every instruction.
    const : dict of int to float
        Slots holding constants.
    kind : dict of int to str
        :data:`BOOL` or :data:`REAL` for every computed slot.
    select : dict of int to tuple of int
        Slot of a fused ``if_else`` pair -> (condition, value if true, value if false).
    ranges : dict of int to Range
        Known value range (only where narrower than :data:`UNKNOWN`).
    live : set of int
        Slots whose value is read by a live instruction or an output (not a trace output).
    n_trace : int
        Number of leading outputs that only name values.
    """

    ops: list[int]
    args: list[list[int]]
    outs: list[list[int]]
    const: dict[int, float] = field(default_factory=dict)
    kind: dict[int, str] = field(default_factory=dict)
    select: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    ranges: dict[int, Range] = field(default_factory=dict)
    live: set[int] = field(default_factory=set)
    n_trace: int = 0

    def range_of(self, w: int) -> Range:
        """Range of slot ``w`` (a constant's is the point)."""
        if w in self.const:
            v = self.const[w]
            return Range(v, v, math.isnan(v))
        return self.ranges.get(w, UNKNOWN)

    def floor_is_cast(self, w: int) -> bool:
        """True if ``floor(w)`` equals the integer conversion of ``w`` for every possible value."""
        r = self.range_of(w)
        return not r.nan and r.lo >= 0.0 and r.hi <= FLOOR_AS_CAST_MAX

    def floor_is_nonnegative(self, w: int) -> bool:
        """True if ``w`` is never negative (it may be NaN or beyond :data:`FLOOR_AS_CAST_MAX`)."""
        return self.range_of(w).lo >= 0.0


def _select_parts(a: Analysis, w1: int, w2: int, producer: dict[int, int]) -> tuple | None:
    """``(c, x, y)`` if ``w1 + w2`` is ``if_else_zero(c, x) + if_else_zero(!c, y)``."""
    k1, k2 = producer.get(w1), producer.get(w2)
    if k1 is None or k2 is None:
        return None
    if a.ops[k1] != ca.OP_IF_ELSE_ZERO or a.ops[k2] != ca.OP_IF_ELSE_ZERO:
        return None
    (c1, x1), (c2, x2) = a.args[k1][:2], a.args[k2][:2]

    def negates(n: int, c: int) -> bool:
        kn = producer.get(n)
        return kn is not None and a.ops[kn] == ca.OP_NOT and a.args[kn][0] == c

    if negates(c2, c1):
        return (c1, x1, x2)
    if negates(c1, c2):
        return (c2, x2, x1)
    return None


def _sum_range(rx: Range, ry: Range) -> Range:
    """Range of ``x + y`` (``inf + -inf`` is NaN)."""
    clash = (rx.hi == math.inf and ry.lo == -math.inf) or (rx.lo == -math.inf and ry.hi == math.inf)
    lo = -math.inf if -math.inf in (rx.lo, ry.lo) else rx.lo + ry.lo
    hi = math.inf if math.inf in (rx.hi, ry.hi) else rx.hi + ry.hi
    return Range(lo, hi, rx.nan or ry.nan or clash)


def _range(a: Analysis, op: int, args: list[int]) -> Range:
    """Range of a result from its operands' ranges.

    Through compare-and-select min/max (``<P>_FMAX(x, b)`` is ``x > b ? x : b``: a NaN ``x``
    yields ``b``; likewise ``FMIN``), ``sqrt`` (at least 0, NaN below 0), ``fabs``, sums and
    products with a positive finite constant: enough to know a value is not negative.
    """
    if op == ca.OP_SQRT:
        return Range(0.0, math.inf, True)
    if op == ca.OP_FABS:
        rx = a.range_of(args[0])
        return Range(0.0, max(abs(rx.lo), abs(rx.hi)), rx.nan)
    if op == ca.OP_ADD:
        return _sum_range(a.range_of(args[0]), a.range_of(args[1]))
    if op == ca.OP_MUL:
        for c, x in ((args[0], args[1]), (args[1], args[0])):
            k = a.const.get(c)
            if k is not None and 0.0 < k < math.inf:
                rx = a.range_of(x)
                return Range(k * rx.lo, k * rx.hi, rx.nan)
        return UNKNOWN
    if op not in (ca.OP_FMIN, ca.OP_FMAX):
        return UNKNOWN
    rx, rb = a.range_of(args[0]), a.range_of(args[1])
    if op == ca.OP_FMAX:
        lo, hi = max(rx.lo, rb.lo), max(rx.hi, rb.hi)
    else:
        lo, hi = min(rx.lo, rb.lo), min(rx.hi, rb.hi)
    if rx.nan:  # a NaN first operand yields the second
        lo, hi = min(lo, rb.lo), max(hi, rb.hi)
    return Range(lo, hi, rb.nan)


def analyse(fn: ca.Function, n_trace: int = 0) -> Analysis:
    """Type, fuse, range and liveness analysis of an SX function's instructions.

    Parameters
    ----------
    fn : casadi.Function
        SX function with one work slot per instruction.
    n_trace : int
        Number of leading outputs that only name values (:mod:`pamgen.model.trace`): they
        make nothing live and use nothing.

    Returns
    -------
    Analysis
        The findings (see :class:`Analysis`).
    """
    n = fn.n_instructions()
    a = Analysis(
        [fn.instruction_id(k) for k in range(n)],
        [list(fn.instruction_input(k)) for k in range(n)],
        [list(fn.instruction_output(k)) for k in range(n)],
    )
    a.n_trace = n_trace
    producer: dict[int, int] = {}
    for k in range(n):
        op, args, o = a.ops[k], a.args[k], a.outs[k]
        if op == ca.OP_OUTPUT:
            continue
        w = o[0]
        producer[w] = k
        if op == ca.OP_CONST:
            a.const[w] = float(fn.instruction_constant(k))
            continue
        if op == ca.OP_INPUT:
            a.kind[w] = REAL
            continue
        ops = args[: arity(op)]
        kinds = [a.kind.get(x, REAL) for x in ops]
        if op == ca.OP_ADD:
            parts = _select_parts(a, ops[0], ops[1], producer)
            if parts is not None:
                a.select[w] = parts
                both = all(a.kind.get(x, REAL) == BOOL for x in parts[1:])
                a.kind[w] = BOOL if both else REAL
                continue
        if op in COMPARE_OPS or op in LOGIC_OPS:
            a.kind[w] = BOOL
        elif op == ca.OP_MUL and kinds == [BOOL, BOOL]:
            a.kind[w] = BOOL
        elif op == ca.OP_IF_ELSE_ZERO and kinds[1] == BOOL:
            a.kind[w] = BOOL
        elif op == ca.OP_ASSIGN:
            a.kind[w] = kinds[0]
        else:
            a.kind[w] = REAL
        rng = _range(a, op, ops)
        if rng != UNKNOWN:
            a.ranges[w] = rng

    # liveness, backwards from the outputs: a fused select reads its parts, not its operands
    for k in reversed(range(n)):
        op, args, o = a.ops[k], a.args[k], a.outs[k]
        if op == ca.OP_OUTPUT:
            if o[0] >= n_trace:
                a.live.add(args[0])
            continue
        if op in (ca.OP_INPUT, ca.OP_CONST) or o[0] not in a.live:
            continue
        a.live.update(a.select.get(o[0], args[: arity(op)]))
    return a


def operands(an: Analysis, k: int) -> list[int]:
    """The slots instruction ``k`` reads as printed: a fused select's parts, else its operands."""
    w = an.outs[k][0]
    if an.ops[k] != ca.OP_OUTPUT and w in an.select:
        return list(an.select[w])
    return an.args[k][: 1 if an.ops[k] == ca.OP_OUTPUT else arity(an.ops[k])]


def readers(an: Analysis) -> dict[int, list[int]]:
    """Slot -> the instructions that read it: live instructions and the outputs' stores.

    A trace output (a name, :mod:`pamgen.model.trace`) reads nothing.
    """
    out: dict[int, list[int]] = {}
    for k, op in enumerate(an.ops):
        if op in (ca.OP_INPUT, ca.OP_CONST):
            continue
        if op == ca.OP_OUTPUT:
            if an.outs[k][0] < an.n_trace:
                continue
        elif an.outs[k][0] not in an.live:
            continue
        for x in operands(an, k):
            out.setdefault(x, []).append(k)
    return out
