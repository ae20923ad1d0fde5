"""Reading a CasADi function's instructions in the tests, independently of pamgen's rewrites."""

from __future__ import annotations

from collections.abc import Collection

import casadi as ca


def divisions_by_fixed(fn: ca.Function, fixed: Collection[int]) -> int:
    """How many divisions of ``fn`` divide a varying value by one of the inputs ``fixed`` only.

    A slot depends on the fixed inputs only when every operand does (constants count as
    fixed); a division counts when its divisor does and its dividend does not.
    """
    fixed_only: dict[int, bool] = {}
    count = 0
    for k in range(fn.n_instructions()):
        op, a, o = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_CONST:
            fixed_only[o[0]] = True
        elif op == ca.OP_INPUT:
            fixed_only[o[0]] = a[0] in fixed
        elif op != ca.OP_OUTPUT:
            fixed_only[o[0]] = all(fixed_only[w] for w in a)
            if op == ca.OP_DIV and fixed_only[a[1]] and not fixed_only[a[0]]:
                count += 1
    return count
