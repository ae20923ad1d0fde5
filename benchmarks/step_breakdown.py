"""Where the controller step's operations come from (``python -m benchmarks.step_breakdown``).

Every model function that ``model.controller_step.sample_step`` calls (directly or through
``model.position_estimate``) is wrapped for one build of
the kernels: a call's cost is the number of operations it adds to the graph that depend on the
sample's inputs (state, measurement, reference), i.e. what stays in the step after hoisting
(parameter- and gain-only work moves to ``pam_gains_derive``).  Costs are inclusive (a call
inside another counts in both) and counted before ``casadi.cse`` merges repeated work, so the
table shows what each equation asks for; the last lines give the printed step's operation
count and its measured M4F cost for scale.  Prints a Markdown table.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Callable
from typing import Any

import casadi as ca

from pamgen.core.resources import reference_params_file
from pamgen.model import controller_kernels as ck
from pamgen.model import controller_step as cs
from pamgen.model import position_estimate as pe
from pamgen.model.param_io import load_params

#: the model functions of the step, by the module attribute sample_step reaches them through
WRAPPED = (
    "initial_state",
    "flow_capacity",
    "recovery_speed",
    "desired_pressure",
    "pressure_rate_command",
    "inverse_flow",
    "measured_force",
    "muscle_volume",
    "muscle_volume_slope",
    "effective_voltage_for_flow",
    "compensation_force",
    # the sensor supervision (model.supervision)
    "stop_reference",
    "encoder_frozen",
    "encoder_gate",
    "pressure_check",
    "next_mode",
    "pressure_allowance_next",
)


def _varying_ops(exprs: list[Any], varying: list[Any]) -> set[int]:
    """Operation nodes of ``exprs`` that depend on a ``varying`` symbol (by node identity)."""
    allsyms = ca.symvar(ca.vertcat(*exprs)) if exprs else []
    fn = ca.Function("c", allsyms, [ca.vertcat(*exprs)], {"live_variables": False})
    vset = {str(v) for v in varying}
    n = fn.n_instructions()
    dep: dict[int, bool] = {}
    nodes: set[int] = set()
    for k in range(n):
        op, a, o = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_OUTPUT:
            continue
        if op == ca.OP_CONST:
            dep[o[0]] = False
        elif op == ca.OP_INPUT:
            dep[o[0]] = str(allsyms[a[0]]) in vset
        else:
            ar = 1 if op in _UNARY else 2
            d = any(dep.get(w, False) for w in a[:ar])
            dep[o[0]] = d
            if d:
                nodes.add(k)
    return nodes


_UNARY = {
    ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE, ca.OP_INV, ca.OP_ASSIGN, ca.OP_NOT, ca.OP_SQRT,
    ca.OP_FABS, ca.OP_FLOOR, ca.OP_SIGN, ca.OP_EXP, ca.OP_LOG, ca.OP_TANH, ca.OP_EXPM1,
}  # fmt: skip


def breakdown() -> tuple[dict[str, list[int]], int]:
    """(name -> costs of its calls, operations of the whole update) for the reference rig."""
    params = load_params(reference_params_file())
    costs: dict[str, list[int]] = collections.defaultdict(list)
    varying: list[Any] = []
    originals: dict[str, Callable[..., Any]] = {}
    depth = [0, 0]  # [inside sample_step, nesting of wrapped calls]

    def wrap(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def counted(*args: Any, **kw: Any) -> Any:
            depth[1] += 1
            try:
                res = fn(*args, **kw)
            finally:
                depth[1] -= 1
            flat_in = [a for a in args if isinstance(a, ca.SX)]
            for a in args:  # a state passed by field name (model.supervision)
                if isinstance(a, dict):
                    flat_in += [v for v in a.values() if isinstance(v, ca.SX)]
            if dataclasses.is_dataclass(res):  # e.g. model.supervision.PressureCheck
                outs = [getattr(res, f.name) for f in dataclasses.fields(res)]
            else:
                outs = res if isinstance(res, list | tuple) else [res]
            flat_out = [o for o in outs if isinstance(o, ca.SX)]
            if depth[0] and varying and flat_out:
                before = len(_varying_ops(flat_in, varying)) if flat_in else 0
                after = len(_varying_ops(flat_in + flat_out, varying))
                costs[name].append(after - before)
                if depth[1] == 0:
                    costs["(top level)"].append(after - before)
            return res

        return counted

    real_update = cs.sample_step

    def update(*args: Any, **kw: Any) -> Any:
        # the printed update only (build_kernels also builds the reference one, which computes
        # the flow limits itself): the call with the valve_flow input
        # (prm, gains, state, meas, ref, tr, valve_flow)
        flow = args[6] if len(args) > 6 else kw.get("valve_flow")
        depth[0] = 1 if flow is not None else 0
        try:
            return real_update(*args, **kw)
        finally:
            depth[0] = 0

    real_sym = ca.SX.sym

    def sym(name: str, *a: Any) -> Any:  # the step's varying inputs, as build_kernels makes them
        s = real_sym(name, *a)
        if name in ("state", "meas", "ref", "valve_flow"):
            varying.extend(s[i] for i in range(s.numel()))
        return s

    # each function where sample_step (or the position estimate it calls) looks it up
    home = {name: cs if hasattr(cs, name) else pe for name in WRAPPED}
    for name in WRAPPED:
        originals[name] = getattr(home[name], name)
        setattr(home[name], name, wrap(name, originals[name]))
    ca.SX.sym = staticmethod(sym)  # type: ignore[method-assign]
    cs.sample_step = update
    try:
        k = ck.build_kernels_uncached(params)  # the wrapped functions must run
    finally:
        ca.SX.sym = staticmethod(real_sym)  # type: ignore[method-assign]
        cs.sample_step = real_update
        for name, fn in originals.items():
            setattr(home[name], name, fn)
    from pamgen.codegen.printer_analysis import analyse
    from pamgen.codegen.specs import derived_constants

    an = analyse(derived_constants(k)[0].step)
    total = sum(
        1
        for j in range(len(an.ops))
        if an.ops[j] not in (ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT) and an.outs[j][0] in an.live
    )
    return costs, total


def main() -> None:
    """Print the table."""
    costs, total = breakdown()
    top = sum(costs.pop("(top level)", []))
    print("| model function (called from ctrl_update) | calls | ops per call | ops |")
    print("|---|---|---|---|")
    for name, c in sorted(costs.items(), key=lambda kv: -sum(kv[1])):
        per = "/".join(str(x) for x in c)
        print(f"| `{name}` | {len(c)} | {per} | {sum(c)} |")
    print(
        f"\nthese functions (outermost calls): {top} operations as written; the step's own "
        f"expressions (checks, estimator, law, observer, selects) and the merging of repeated "
        f"work by casadi.cse make up the rest: the printed step has {total} operations"
    )


if __name__ == "__main__":
    main()
