"""Logic on CasADi flags, shared by the models of every kernel.

CasADi's SX has one scalar type: a flag is the real 0 or 1 (the printer recovers it as a C
``bool``, :mod:`pamgen.codegen.printer_analysis`).  These are the few ways the models combine
flags and bound values, in one place, so that every kernel builds the same graph for the same
test.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

#: |x| above this counts as non-finite (well inside float range, far beyond any physical value)
FINITE_LIMIT = 1.0e30


def all_of(flags: list[Any]) -> Any:
    """The logical and of the flags (left to right)."""
    out = flags[0]
    for f in flags[1:]:
        out = ca.logic_and(out, f)
    return out


def any_of(flags: list[Any]) -> Any:
    """The logical or of the flags (left to right)."""
    out = flags[0]
    for f in flags[1:]:
        out = ca.logic_or(out, f)
    return out


def finite(x: Any) -> Any:
    """1 when ``|x| <=`` :data:`FINITE_LIMIT` (0 for NaN and infinities)."""
    return ca.fabs(x) <= FINITE_LIMIT


def clip(x: Any, lo: Any, hi: Any) -> Any:
    """``x`` clamped into ``[lo, hi]`` (``fmin(fmax(x, lo), hi)``: NaN gives ``hi``'s side)."""
    return ca.fmin(ca.fmax(x, lo), hi)


def only_if(c: Any) -> Any:
    """``c``, written ``c and (c or not c)``: CasADi keeps a select on it as it is.

    A select on ``not x`` is rewritten by CasADi into one on ``x`` with its operands swapped;
    the printer guards the work of a select's *true* operand (pamgen.codegen.printer_regions),
    so a condition that is a negation is written this way.
    """
    return ca.logic_and(c, ca.logic_or(c, ca.logic_not(c)))
