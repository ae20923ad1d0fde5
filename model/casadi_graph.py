"""CasADi expression graphs, operation by operation: arity, and the reciprocal rewrite.

Used by the controller's per-sample kernels (:mod:`pamgen.model.controller_step`,
:mod:`pamgen.model.governor`) and by the truth plant's integrator step
(:mod:`pamgen.model.truth.rewrite`).

A kernel's graph is CasADi's instruction list (``Function.instruction_id`` and its operands).
:func:`arity` says how many work slots an operation reads; :func:`divisions_as_products`
rebuilds a graph with every division by a value of the fixed inputs only (the parameters, the
gains, constants) written as a product with that value's reciprocal.  The reciprocal depends
on the fixed inputs only, so the code generator's hoisting (:mod:`pamgen.codegen.hoist`) moves
it into the derived constants computed once per configuration: the per-sample code multiplies
(``VMUL.F32``, 1 cycle on the Cortex-M4F) where it divided (``VDIV.F32``, 14 cycles).  The
rewritten graph is what the Python reference evaluates and the C is printed from, so the two
stay equal; against the division, ``a * (1 / b)`` differs by at most one rounding of the
reciprocal (relative 2^-24 in float, 2^-53 in double) and is exact for a power of two.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

#: operations that read two work slots (every other operation reads one)
BINARY_OPS = frozenset(
    {
        ca.OP_ADD,
        ca.OP_SUB,
        ca.OP_MUL,
        ca.OP_DIV,
        ca.OP_POW,
        ca.OP_CONSTPOW,
        ca.OP_FMIN,
        ca.OP_FMAX,
        ca.OP_ATAN2,
        ca.OP_FMOD,
        ca.OP_HYPOT,
        ca.OP_COPYSIGN,
        ca.OP_AND,
        ca.OP_OR,
        ca.OP_IF_ELSE_ZERO,
        ca.OP_LT,
        ca.OP_LE,
        ca.OP_EQ,
        ca.OP_NE,
    }
)


def arity(op: int) -> int:
    """Number of work-slot operands of a CasADi operation (1 or 2)."""
    return 2 if op in BINARY_OPS else 1


def input_symbols(fn: ca.Function) -> list[ca.SX]:
    """Fresh SX symbols with the names and sparsities of ``fn``'s inputs.

    To call ``fn`` on, and build a function of the same inputs around it.
    """
    return [ca.SX.sym(fn.name_in(i), fn.sparsity_in(i)) for i in range(fn.n_in())]


def rebuild(op: int, args: list[ca.SX]) -> ca.SX:
    """The operation ``op`` on ``args`` (CasADi's own constructor: the same IEEE operation)."""
    return ca.SX.binary(op, args[0], args[1]) if arity(op) == 2 else ca.SX.unary(op, args[0])


def reciprocal(b: ca.SX) -> ca.SX:
    """``1 / b`` as a value CasADi keeps apart: ``copysign(1 / b, b)``, which equals ``1 / b``.

    CasADi folds ``a * (1 / b)`` back into ``a / b`` when it builds the product; it does not
    see through ``copysign``, and ``1 / b`` has the sign of ``b`` for every ``b`` (zeros and
    infinities included), so the value is the reciprocal's.  A constant ``b`` folds to a
    constant.
    """
    return ca.SX.binary(ca.OP_COPYSIGN, 1.0 / b, b)


def divisions_as_products(
    inputs: Sequence[ca.SX], outputs: Sequence[ca.SX], fixed: Sequence[int]
) -> list[ca.SX]:
    """``outputs`` with each division by a fixed-only value as a product with its reciprocal.

    A division ``a / b`` is rewritten when ``b`` depends on the inputs ``fixed`` (and
    constants) only and ``a`` does not; every other operation is rebuilt as it was, on the same
    operands (``casadi.SX.binary`` / ``unary``), so it computes the same value.

    Parameters
    ----------
    inputs : sequence of casadi.SX
        The purely symbolic inputs the outputs are expressions of.
    outputs : sequence of casadi.SX
        The expressions.
    fixed : sequence of int
        Indices into ``inputs`` of those that stay fixed between calls.

    Returns
    -------
    list of casadi.SX
        The rewritten outputs, of the same shapes, in terms of the same inputs.
    """
    fn = ca.Function("rewrite", list(inputs), list(outputs), {"live_variables": False})
    return _rewritten(fn, list(inputs), fixed)


def _rewritten(fn: ca.Function, inputs: list[ca.SX], fixed: Sequence[int]) -> list[ca.SX]:
    """``fn``'s outputs rebuilt on ``inputs`` (shaped like its inputs), divisions as products."""
    fixed_set = set(fixed)
    fixed_only: dict[int, bool] = {}
    val: dict[int, ca.SX] = {}
    results = [ca.SX.zeros(fn.sparsity_out(i)) for i in range(fn.n_out())]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        a, o = list(fn.instruction_input(k)), list(fn.instruction_output(k))
        if op == ca.OP_CONST:
            val[o[0]], fixed_only[o[0]] = ca.SX(fn.instruction_constant(k)), True
        elif op == ca.OP_INPUT:
            val[o[0]], fixed_only[o[0]] = inputs[a[0]].nz[a[1]], a[0] in fixed_set
        elif op == ca.OP_OUTPUT:
            results[o[0]].nz[o[1]] = val[a[0]]
        else:
            operands = a[: arity(op)]
            fixed_only[o[0]] = all(fixed_only[w] for w in operands)
            if op == ca.OP_DIV and fixed_only[operands[1]] and not fixed_only[operands[0]]:
                num, den = val[operands[0]], val[operands[1]]
                val[o[0]] = num * reciprocal(den)
            else:
                val[o[0]] = rebuild(op, [val[w] for w in operands])
    return results


def reciprocal_divisions(fn: ca.Function, fixed: Sequence[int]) -> ca.Function:
    """``fn`` with :func:`divisions_as_products` applied, then ``casadi.cse``.

    Parameters
    ----------
    fn : casadi.Function
        SX function.
    fixed : sequence of int
        Indices of the inputs that stay fixed between calls.

    Returns
    -------
    casadi.Function
        Same name, inputs and outputs; one reciprocal per divisor.

    Raises
    ------
    TypeError
        For a function that is not an SX function.
    """
    if not fn.is_a("SXFunction"):
        raise TypeError(f"{fn.name()} is not an SX function")
    ins = input_symbols(fn)
    return ca.Function(
        fn.name(),
        ins,
        ca.cse(_rewritten(fn, ins, fixed)),
        [fn.name_in(i) for i in range(fn.n_in())],
        fn.name_out(),
        {"live_variables": False},
    )
