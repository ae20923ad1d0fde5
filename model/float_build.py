"""What the float build computes: a CasADi SX function evaluated in single precision.

The generated C runs in double and, with ``-D<PREFIX>_USE_FLOAT``, in float.  In the float
build ``pam_gains_compute`` and ``pam_gains_derive`` compute the gains and the derived constants
from the parameters in single precision, operation by operation as the symbolic graph says.  A
parameter set whose values are all representable can still give a non-finite or a badly
rounded derived value there: ``heat_capacity_ratio = 1 + 5e-8`` is exactly 1 in float, and
``eta / (eta - 1)`` divides by zero.

:func:`evaluate` interprets the instructions of an SX function with numpy in a given precision
(every input, constant and intermediate rounded to it, vectorised over columns; the
transcendental functions are the C math library's, as in the C build: :mod:`pamgen.model.libm`), and
:func:`compare` runs it in float32 and float64 and names the outputs that the float build gets
non-finite, subnormal or far from the double result.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.libm import libm_binary, libm_unary

#: relative difference of a float result from the double one beyond which it is "far off": the
#: identification's accuracy aim for A(z) and the valve's gain (0.5 %); a float build further
#: off is a controller of another rig (4e4 float rounding units of 2^-23, far beyond the
#: rounding of a well-conditioned expression of a few hundred operations)
FLOAT_REL_TOL = 5.0e-3


def _if_else_zero(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.where(c != 0, x, np.zeros_like(x))


_UNARY: dict[int, Callable[[np.ndarray], np.ndarray]] = {
    ca.OP_ASSIGN: lambda x: x,
    ca.OP_NEG: np.negative,
    ca.OP_EXP: libm_unary("exp"),
    ca.OP_LOG: libm_unary("log"),
    ca.OP_SQRT: np.sqrt,
    ca.OP_SQ: np.square,
    ca.OP_TWICE: lambda x: x + x,
    ca.OP_SIN: libm_unary("sin"),
    ca.OP_COS: libm_unary("cos"),
    ca.OP_TAN: libm_unary("tan"),
    ca.OP_ASIN: libm_unary("asin"),
    ca.OP_ACOS: libm_unary("acos"),
    ca.OP_ATAN: libm_unary("atan"),
    ca.OP_SINH: libm_unary("sinh"),
    ca.OP_COSH: libm_unary("cosh"),
    ca.OP_TANH: libm_unary("tanh"),
    ca.OP_ASINH: libm_unary("asinh"),
    ca.OP_ACOSH: libm_unary("acosh"),
    ca.OP_ATANH: libm_unary("atanh"),
    ca.OP_FABS: np.abs,
    ca.OP_SIGN: np.sign,
    ca.OP_FLOOR: np.floor,
    ca.OP_CEIL: np.ceil,
    ca.OP_INV: np.reciprocal,
    ca.OP_EXPM1: libm_unary("expm1"),
    ca.OP_LOG1P: libm_unary("log1p"),
    ca.OP_NOT: lambda x: (x == 0).astype(x.dtype),
}
_BINARY: dict[int, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ca.OP_ADD: np.add,
    ca.OP_SUB: np.subtract,
    ca.OP_MUL: np.multiply,
    ca.OP_DIV: np.divide,
    ca.OP_POW: libm_binary("pow"),
    ca.OP_CONSTPOW: libm_binary("pow"),
    ca.OP_FMIN: np.fmin,
    ca.OP_FMAX: np.fmax,
    ca.OP_ATAN2: libm_binary("atan2"),
    ca.OP_FMOD: libm_binary("fmod"),
    ca.OP_COPYSIGN: np.copysign,
    ca.OP_HYPOT: libm_binary("hypot"),
    ca.OP_IF_ELSE_ZERO: _if_else_zero,
    ca.OP_LT: lambda a, b: (a < b).astype(a.dtype),
    ca.OP_LE: lambda a, b: (a <= b).astype(a.dtype),
    ca.OP_EQ: lambda a, b: (a == b).astype(a.dtype),
    ca.OP_NE: lambda a, b: (a != b).astype(a.dtype),
    ca.OP_AND: lambda a, b: ((a != 0) & (b != 0)).astype(a.dtype),
    ca.OP_OR: lambda a, b: ((a != 0) | (b != 0)).astype(a.dtype),
}


class UnsupportedOperationError(ValueError):
    """An SX instruction :func:`evaluate` does not implement."""


def evaluate(fn: ca.Function, inputs: Sequence[np.ndarray], dtype: type) -> list[np.ndarray]:
    """Evaluate an SX function instruction by instruction in one floating-point precision.

    Parameters
    ----------
    fn : casadi.Function
        An SX function with dense inputs and outputs.
    inputs : sequence of numpy.ndarray
        One array per input, shape ``(nnz, ncols)`` or ``(nnz,)``: each column is evaluated.
    dtype : type
        ``numpy.float32`` (the float build) or ``numpy.float64``.

    Returns
    -------
    list of numpy.ndarray
        One ``(nnz, ncols)`` array per output.

    Raises
    ------
    UnsupportedOperationError
        For an instruction outside the arithmetic the generated C uses.
    """
    cols = [np.asarray(x, float).reshape(np.asarray(x).shape[0], -1) for x in inputs]
    ncol = max((c.shape[1] for c in cols), default=1)
    ins = [np.broadcast_to(c, (c.shape[0], ncol)).astype(dtype) for c in cols]
    outs = [np.zeros((fn.nnz_out(i), ncol), dtype) for i in range(fn.n_out())]
    work: list[Any] = [None] * fn.sz_w()
    with np.errstate(all="ignore"):
        for op, arg, res, const in _program(fn):
            if op == ca.OP_CONST:
                work[res[0]] = np.full(ncol, const, dtype)
            elif op == ca.OP_INPUT:
                work[res[0]] = ins[arg[0]][arg[1]]
            elif op == ca.OP_OUTPUT:
                outs[res[0]][res[1]] = work[arg[0]]
            elif op in _UNARY:
                work[res[0]] = _UNARY[op](work[arg[0]]).astype(dtype, copy=False)
            else:
                work[res[0]] = _BINARY[op](work[arg[0]], work[arg[1]]).astype(dtype, copy=False)
    return outs


#: the instruction lists of the functions evaluated so far (the function kept alive with it)
Instruction = tuple[int, tuple[int, ...], tuple[int, ...], float]
_PROGRAMS: dict[int, tuple[ca.Function, list[Instruction]]] = {}
_KNOWN = {ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, *_UNARY, *_BINARY}


def _program(fn: ca.Function) -> list[Instruction]:
    """``(op, inputs, outputs, constant)`` of every instruction, read from CasADi once."""
    hit = _PROGRAMS.get(id(fn))
    if hit is not None and hit[0] is fn:
        return hit[1]
    prog = []
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        if op not in _KNOWN:
            raise UnsupportedOperationError(f"{fn.name()}: SX operation {op} not evaluated")
        const = fn.instruction_constant(k) if op == ca.OP_CONST else 0.0
        prog.append((op, tuple(fn.instruction_input(k)), tuple(fn.instruction_output(k)), const))
    _PROGRAMS[id(fn)] = (fn, prog)
    return prog


@dataclass(frozen=True)
class FloatProblem:
    """One output that the float build computes badly.

    Attributes
    ----------
    index : int
        Flat index of the output (all outputs concatenated, column ``column``).
    column : int
        Column of the evaluation.
    double, single : float
        The double and the float result.
    what : str
        ``"not finite"``, ``"subnormal"`` or ``"off by X %"``.
    """

    index: int
    column: int
    double: float
    single: float
    what: str


_FLT_TINY = float(np.finfo(np.float32).tiny)


def compare(fn: ca.Function, inputs: Sequence[np.ndarray]) -> list[FloatProblem]:
    """Outputs the float build computes non-finite, subnormal or far from the double result.

    Only outputs that are finite and 0 or normal in double count (a double result that is
    already unusable is the double checks' finding).

    Parameters
    ----------
    fn : casadi.Function
        An SX function.
    inputs : sequence of numpy.ndarray
        As for :func:`evaluate`.

    Returns
    -------
    list of FloatProblem
        One per bad output and column, in output order.
    """
    arrays = [np.asarray(x, float) for x in inputs]
    if all(a.ndim == 1 for a in arrays):  # one evaluation: CasADi itself, in double
        dbl = np.concatenate([np.asarray(o, float).reshape(-1, 1) for o in fn.call(arrays)])
    else:  # the interpreter in double equals CasADi bit for bit (tests/model/test_float_build.py)
        dbl = np.concatenate(evaluate(fn, inputs, np.float64), axis=0)
    sgl = np.concatenate(evaluate(fn, inputs, np.float32), axis=0).astype(float)
    out = []
    for i, j in zip(*np.nonzero(np.ones_like(dbl, bool)), strict=True):
        d, s = float(dbl[i, j]), float(sgl[i, j])
        if not np.isfinite(d) or 0.0 < abs(d) < _FLT_TINY or abs(d) > np.finfo(np.float32).max:
            continue
        if not np.isfinite(s):
            what = "not finite"
        elif 0.0 < abs(s) < _FLT_TINY:
            what = "subnormal"
        elif abs(s - d) > FLOAT_REL_TOL * abs(d) + _FLT_TINY:
            what = f"off by {100 * abs(s - d) / max(abs(d), _FLT_TINY):.3g} %"
        else:
            continue
        out.append(FloatProblem(int(i), int(j), d, s, what))
    return out
