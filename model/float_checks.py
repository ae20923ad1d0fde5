"""The float build's gains and derived constants, computed in single precision and checked.

Every real parameter is representable in float (:mod:`pamgen.model.param_rules.precision`), but
what the float build *computes* from them may not be: ``pam_gains_compute`` evaluates the gain
expressions in float, ``pam_gains_derive`` the controller step's derived constants.  The loader
runs :func:`float_gain_violations` on every parameter set that passes its rules;
:mod:`pamgen.codegen.emit` runs :func:`float_violations` on the derived constants of the step
it prints.  Both evaluate the same symbolic graph the C is printed from, in float32
(:mod:`pamgen.model.float_build`), and name what the float build gets non-finite, subnormal or
more than :data:`~pamgen.model.float_build.FLOAT_REL_TOL` off the double result, with the
parameters it depends on.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from pamgen.model.float_build import FLOAT_REL_TOL, compare
from pamgen.model.gains import GAIN_FIELDS, gains_function
from pamgen.model.param_errors import Violation
from pamgen.model.parameters import RigParams, flatten, runtime_fields

RULE = (
    "computed in single precision (the float build, -DPAM_USE_FLOAT) it must be finite, 0 or "
    f"normal, and within {FLOAT_REL_TOL:g} (relative) of the double result"
)


def gain_names() -> list[str]:
    """``K[0]``, ``K[1]``, ... in :data:`pamgen.model.gains.GAIN_FIELDS` order."""
    return [f"{g.name}[{j}]" for g in GAIN_FIELDS for j in range(g.length)]


def _dependencies(fn: ca.Function, n_params: int) -> tuple[tuple[str, ...], ...]:
    """For every output of ``fn``, the parameter keys (first input) it depends on."""
    ins = [ca.SX.sym(f"in{i}", fn.size1_in(i)) for i in range(fn.n_in())]
    out = ca.vertcat(*fn.call(ins))
    sparsity = ca.jacobian_sparsity(out, ins[0])
    rows, cols = sparsity.get_triplet()
    fields = runtime_fields()[:n_params]
    deps: list[tuple[str, ...]] = []
    for i in range(out.size1()):
        used = {c for r, c in zip(rows, cols, strict=True) if r == i}
        keys: list[str] = []
        for j, sf in enumerate(fields):
            k = f"{sf.section}.{sf.key}"
            if j in used and k not in keys:
                keys.append(k)
        deps.append(tuple(keys))
    return tuple(deps)


@functools.lru_cache(maxsize=1)
def gain_dependencies() -> tuple[tuple[str, ...], ...]:
    """For every gain, the parameter keys (``section.key``) its expression depends on.

    Returns
    -------
    tuple of tuple of str
        One entry per gain, keys in parameter-file order.
    """
    fn = gains_function()  # from the disk cache: no SymPy
    return _dependencies(fn, fn.size1_in(0))


def float_violations(
    fn: ca.Function,
    inputs: Sequence[Sequence[float]],
    names: Sequence[str],
    deps: Callable[[], Sequence[Sequence[str]]] | None = None,
) -> list[Violation]:
    """Violations of the outputs of ``fn`` that the float build computes badly.

    Parameters
    ----------
    fn : casadi.Function
        SX function whose first input is the flat parameter vector.
    inputs : sequence of sequence of float
        Its inputs (one evaluation), as the double build would pass them.
    names : sequence of str
        Key of every output (``gains.K[0]``, ``derived[3]``).
    deps : callable, optional
        Returns the parameters each output depends on (called only when an output is bad;
        default: from ``fn``'s sparsity).

    Returns
    -------
    list of Violation
        One per bad output.
    """
    problems = compare(fn, [np.asarray(x, float) for x in inputs])
    if not problems:
        return []
    keys = deps() if deps is not None else _dependencies(fn, len(inputs[0]))
    out = []
    for pr in problems:
        why = (
            f"{RULE}; it is computed from {', '.join(keys[pr.index]) or 'constants'} "
            f"({pr.what}: float {pr.single!r}, double {pr.double:.9g})"
        )
        out.append(Violation(names[pr.index], why))
    return out


def float_gain_violations(params: RigParams) -> list[Violation]:
    """The gains of ``pam_gains_compute`` that the float build computes badly.

    Parameters
    ----------
    params : RigParams
        A parameter set that passed the parameter rules.

    Returns
    -------
    list of Violation
        Keyed ``gains.<name>[i]``.
    """
    fn = gains_function()
    names = [f"gains.{n}" for n in gain_names()]
    return float_violations(fn, [flatten(params)], names, gain_dependencies)
