"""Hoisting: split an SX function into a once-per-configuration part and a per-call part.

Much of a kernel's arithmetic depends only on inputs that stay fixed from call to call (the
parameters, the gains, a simulated mass): polynomial coefficient products, ``R T chi``,
exponents, observer matrices.  :func:`hoist` finds every such subexpression that the rest of
the kernel reads (the *frontier*: computed from fixed inputs only, read by an instruction that
also depends on a varying input, or stored as an output), moves it into an *init* function
``init(fixed inputs) -> derived`` and rebuilds the kernel with ``derived`` as an extra input in
place of those subexpressions.

Both functions are rebuilt from CasADi's own instruction list, operation by operation
(``casadi.SX.binary`` / ``unary``), so every value is computed by the same IEEE operations on
the same operands as in the original graph: ``step(init(fixed), ...)`` equals ``fn(...)`` bit
for bit.  The Python reference keeps evaluating the original function; the equivalence tests
between it and the printed C are unaffected.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from pamgen.model.casadi_graph import arity, input_symbols, rebuild

#: the options every printable function is built with (one work slot per instruction)
_OPTS = {"live_variables": False}


class HoistError(ValueError):
    """The function or the requested split cannot be hoisted."""


@dataclass(frozen=True)
class Hoisted:
    """Result of :func:`hoist`.

    Attributes
    ----------
    init : casadi.Function
        ``init(fixed inputs, in their original order) -> derived``.
    step : casadi.Function
        The original inputs with ``derived`` inserted at ``position``; the original outputs.
    n_derived : int
        Number of derived values.
    """

    init: ca.Function
    step: ca.Function
    n_derived: int


def hoist(
    fn: ca.Function,
    fixed: Sequence[int],
    position: int,
    init_name: str,
    derived_name: str = "derived",
) -> Hoisted:
    """Move the subexpressions of ``fn`` that depend only on the inputs ``fixed`` into an init.

    Parameters
    ----------
    fn : casadi.Function
        SX function.
    fixed : sequence of int
        Indices of the inputs that stay fixed between calls.
    position : int
        Index at which ``derived`` is inserted into the step's inputs.
    init_name : str
        Name of the init function.
    derived_name : str
        Name of the derived input.

    Returns
    -------
    Hoisted
        The init and step functions.

    Raises
    ------
    HoistError
        For a non-SX function or input indices out of range.
    """
    if not fn.is_a("SXFunction"):
        raise HoistError(f"{fn.name()} is not an SX function")
    fixed_set = set(fixed)
    if not fixed_set <= set(range(fn.n_in())) or not 0 <= position <= fn.n_in():
        raise HoistError(
            f"{fn.name()}: fixed inputs must be among 0..{fn.n_in() - 1} and the position in "
            f"0..{fn.n_in()}, got fixed {sorted(fixed_set)} and position {position}"
        )
    n = fn.n_instructions()
    ops = [fn.instruction_id(k) for k in range(n)]
    args = [list(fn.instruction_input(k)) for k in range(n)]
    outs = [list(fn.instruction_output(k)) for k in range(n)]

    # pass 1: which slots depend on fixed inputs only, and which of them the rest reads
    fixed_only: dict[int, bool] = {}
    computed: set[int] = set()
    frontier: list[int] = []

    def mark(w: int) -> None:
        if fixed_only[w] and w in computed and w not in frontier_set:
            frontier_set.add(w)
            frontier.append(w)

    frontier_set: set[int] = set()
    for k in range(n):
        op, a, o = ops[k], args[k], outs[k]
        if op == ca.OP_CONST:
            fixed_only[o[0]] = True
        elif op == ca.OP_INPUT:
            fixed_only[o[0]] = a[0] in fixed_set
        elif op == ca.OP_OUTPUT:
            mark(a[0])
        else:
            operands = a[: arity(op)]
            fixed_only[o[0]] = all(fixed_only[w] for w in operands)
            computed.add(o[0])
            if not fixed_only[o[0]]:
                for w in operands:
                    mark(w)
    frontier.sort()
    index = {w: i for i, w in enumerate(frontier)}

    # pass 2: rebuild both graphs operation by operation
    init_in = input_symbols(fn)
    step_in = input_symbols(fn)
    derived = ca.SX.sym(derived_name, len(frontier))
    ival: dict[int, ca.SX] = {}
    sval: dict[int, ca.SX] = {}
    results = [ca.SX.zeros(fn.sparsity_out(i)) for i in range(fn.n_out())]
    for k in range(n):
        op, a, o = ops[k], args[k], outs[k]
        if op == ca.OP_CONST:
            ival[o[0]] = sval[o[0]] = ca.SX(fn.instruction_constant(k))
        elif op == ca.OP_INPUT:
            ival[o[0]] = init_in[a[0]].nz[a[1]]
            sval[o[0]] = step_in[a[0]].nz[a[1]]
        elif op == ca.OP_OUTPUT:
            results[o[0]].nz[o[1]] = sval[a[0]]
        elif fixed_only[o[0]]:
            ival[o[0]] = rebuild(op, [ival[w] for w in a[: arity(op)]])
            if o[0] in index:
                sval[o[0]] = derived[index[o[0]]]
        else:
            sval[o[0]] = rebuild(op, [sval[w] for w in a[: arity(op)]])
    fixed_sorted = sorted(fixed_set)
    init = ca.Function(
        init_name,
        [init_in[i] for i in fixed_sorted],
        [ca.vertcat(*[ival[w] for w in frontier]) if frontier else ca.SX(0, 1)],
        [fn.name_in(i) for i in fixed_sorted],
        [derived_name],
        _OPTS,
    )
    names = [fn.name_in(i) for i in range(fn.n_in())]
    step = ca.Function(
        fn.name(),
        step_in[:position] + [derived] + step_in[position:],
        results,
        names[:position] + [derived_name] + names[position:],
        fn.name_out(),
        _OPTS,
    )
    return Hoisted(init, step, len(frontier))
