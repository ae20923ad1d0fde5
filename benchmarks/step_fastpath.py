"""What a step specialised to its usual decisions would cost on the Cortex-M4F (issue 31).

``python -m benchmarks.step_fastpath [--share 0.99] [--work DIR]``

Issue 31 lists "branches for rare paths" among the ways to a leaner step.  This study takes that
idea to its limit.  In fig5's closed loop (the Python reference and the truth plant, as
``pamgen simulate fig5``), every *decision* of the law's kernel (``ctrl_update``) and of the
governor's (``ref_governor``) is recorded: a comparison or a logical operation that the sample
computes (its value feeds an output through the selects the sample takes).  A decision that
takes the same value in at least ``--share`` of the samples is *usual*.  The **fast path** is
the kernel with every usual decision fixed at that value, so that its selects and the work of
its other branch vanish, plus the *guard*: every fixed decision that still depends on the
sample (a comparison of values; the logic of fixed decisions is then constant), evaluated with
the other decisions fixed, must take its usual value.  When the guard holds, the fast path's
outputs are the kernel's (an induction over the graph's order: each fixed decision then has the
value it was fixed at).

The fast path's kernels alone (the guard's verdict in an unused status bit) are generated into
``--work`` and measured by ``make target-report``'s fig5 loop beside today's: that is what a
sample costs when every usual decision holds, with the checks that prove it, and nothing else.
The fast path is a lower bound of any step built this way, not a design: on a sample whose
guard fails the full kernel must run as well.

The kernels are swapped in for generation by replacing ``pamgen.codegen.specs.build_kernels``
and ``build_governor`` inside this process, with the derivation cache off; nothing outside
``--work`` is written.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model.casadi_graph import input_symbols

ROOT = Path(__file__).resolve().parent.parent
#: operations whose value is a decision
DECISIONS = {ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_AND, ca.OP_OR, ca.OP_NOT}
#: the status bit the fast path reports a failed guard in (no PAM_STATUS_* uses it)
GUARD_BIT = float(2**20)
#: the functions whose executed instructions the report splits the step into
PARTS = (
    "pam_ctrl_step",
    "pam_kernel_valve_flow",
    "pam_kernel_ref_governor_idle",
    "pam_kernel_ref_governor_rest",
    "pam_kernel_ref_governor_at_rest",
    "pam_kernel_ref_governor",
    "pam_kernel_ctrl_update",
    "pam_kernel_ctrl_output",
)


@dataclasses.dataclass
class Recording:
    """Inputs of each kernel call in fig5's closed loop, and the controller that made them."""

    governor: list[tuple[Any, ...]] = dataclasses.field(default_factory=list)
    update: list[tuple[Any, ...]] = dataclasses.field(default_factory=list)
    controller: Any = None


def record_fig5() -> Recording:
    """Run fig5 with the Python reference, recording the governor's and the law's inputs."""
    from pamgen.model import reference
    from pamgen.model import signals as sg
    from pamgen.sim import simulate
    from pamgen.sim.scenario import load_scenario

    rec = Recording()
    n = len(sg.STATE)
    original = reference.ReferenceController.step

    def step(self: Any, state: Any, meas: Any, ref: Any) -> Any:
        st, y, r = (np.asarray(v, float).copy() for v in (state, meas, ref))
        res = original(self, state, meas, ref)
        # tracking off rest: the governor's step ran (idle none, at rest its at-rest kernel)
        g = self.governor
        if st[sg.index(sg.STATE, "sup_mode")] == 0.0 and not (
            float(g.idle(self.prm, self.gains, st[n:], r))
            or float(g.rest(self.prm, self.gains, st[n:], r))
        ):
            rec.governor.append((self.prm, self.gains, st[n:], y, r))
        rec.update.append((self.prm, self.gains, st[:n], y, np.asarray(res.governed_ref, float)))
        rec.controller = self
        return res

    reference.ReferenceController.step = step  # type: ignore[method-assign]
    try:
        simulate.run_python(load_scenario("fig5"))
    finally:
        reference.ReferenceController.step = original  # type: ignore[method-assign]
    return rec


def _node(f: ca.Function, k: int, work: dict[int, Any]) -> Any:
    """Instruction ``k`` of ``f`` applied to the rebuilt operands in ``work``."""
    op, a = f.instruction_id(k), f.instruction_input(k)
    if op == ca.OP_CONST:
        return ca.SX(f.instruction_constant(k))
    if len(a) >= 2 and a[1] >= 0:  # a unary operation lists one operand (or a second of -1)
        return ca.SX.binary(op, work[a[0]], work[a[1]])
    return ca.SX.unary(op, work[a[0]])


def _liveness(f: ca.Function, samples: list[tuple[Any, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """Per sample: every instruction's value, and whether it feeds an output.

    ``f`` must give each instruction a work slot of its own (``live_variables=False``, as the
    kernels are built).  An ``if_else_zero`` whose condition is false reads its condition
    only: the work behind the other operand is not needed by that sample (the printer guards
    such work).
    """
    n = f.n_instructions()
    ids = [f.instruction_id(k) for k in range(n)]
    args = [f.instruction_input(k) for k in range(n)]
    outs = [f.instruction_output(k) for k in range(n)]
    producer = {outs[k][0]: k for k in range(n) if ids[k] != ca.OP_OUTPUT}
    if len(producer) != sum(op != ca.OP_OUTPUT for op in ids):
        raise ValueError(f"{f.name()}: built without live_variables=False (work slots reused)")
    every = ca.Function("every", f.sx_in(), [f.instructions_sx()])
    values = np.array([np.asarray(every(*s), float).ravel() for s in samples])
    live = np.zeros(values.shape, bool)
    for i, v in enumerate(values):
        live[i] = [op == ca.OP_OUTPUT for op in ids]
        for k in reversed(range(n)):
            if not live[i, k] or ids[k] in (ca.OP_INPUT, ca.OP_CONST):
                continue
            cond_false = ids[k] == ca.OP_IF_ELSE_ZERO and v[producer[args[k][0]]] == 0.0
            for w in args[k][:1] if cond_false else args[k]:
                if w in producer:
                    live[i, producer[w]] = True
    return values, live


def live_operations(f: ca.Function, samples: list[tuple[Any, ...]]) -> int:
    """Median over ``samples`` of the operations that feed an output, without the parameter-only.

    The parameter-only work (``prm`` and ``gains``: the first two inputs) is hoisted out of the
    step (``pam_gains_derive``).  A select counts as CasADi's graph has it (two
    ``if_else_zero`` and a sum).
    """
    n = f.n_instructions()
    ids = [f.instruction_id(k) for k in range(n)]
    args = [f.instruction_input(k) for k in range(n)]
    outs = [f.instruction_output(k) for k in range(n)]
    producer: dict[int, int] = {}
    fixed_only = [False] * n
    for k in range(n):
        if ids[k] == ca.OP_INPUT:
            fixed_only[k] = args[k][0] in (0, 1)
        elif ids[k] == ca.OP_CONST:
            fixed_only[k] = True
        elif ids[k] != ca.OP_OUTPUT:
            fixed_only[k] = all(fixed_only[producer[w]] for w in args[k] if w in producer)
        if ids[k] != ca.OP_OUTPUT:
            producer[outs[k][0]] = k
    counted = np.array(
        [
            ids[k] not in (ca.OP_INPUT, ca.OP_CONST, ca.OP_OUTPUT) and not fixed_only[k]
            for k in range(n)
        ]
    )
    _, live = _liveness(f, samples)
    return int(np.median((live & counted).sum(axis=1)))


def agreement(f: ca.Function, fast: ca.Function, guard: ca.Function, samples: list) -> tuple:
    """(samples whose guard holds, of them those where every output equals ``f``'s, all)."""
    held = same = 0
    for smp in samples:
        if float(guard(*smp)) == 0.0:
            continue
        held += 1
        a, b = f.call(list(smp)), fast.call(list(smp))
        same += all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(a, b, strict=True))
    return held, same, len(samples)


def usual_decisions(f: ca.Function, samples: list[tuple[Any, ...]], share: float) -> dict:
    """Instruction index -> value of each decision computed and constant in ``share`` of samples."""
    values, live = _liveness(f, samples)
    fixed = {}
    for k in range(f.n_instructions()):
        if f.instruction_id(k) in DECISIONS and live[:, k].mean() >= share:
            vals, counts = np.unique(values[:, k], return_counts=True)
            if counts.max() >= share * len(samples):
                fixed[k] = float(vals[counts.argmax()])
    return fixed


def fast_path(f: ca.Function, fixed: dict) -> tuple[ca.Function, ca.Function, int]:
    """``f`` with the ``fixed`` decisions, its guard's verdict in GUARD_BIT of ``status``.

    Also returns the guard alone (a function of the same inputs) and its number of terms.
    """
    sx_in = input_symbols(f)
    work: dict[int, Any] = {}
    outs: list[list[Any]] = [[None] * f.nnz_out(i) for i in range(f.n_out())]
    guard: list[Any] = []
    for k in range(f.n_instructions()):
        op, o, a = f.instruction_id(k), f.instruction_output(k), f.instruction_input(k)
        if op == ca.OP_OUTPUT:
            outs[o[0]][o[1]] = work[a[0]]
            continue
        v = sx_in[a[0]][a[1]] if op == ca.OP_INPUT else _node(f, k, work)
        if k in fixed:
            if not v.is_constant():
                guard.append(v if fixed[k] != 0.0 else ca.logic_not(v))
            elif float(v) != float(fixed[k] != 0.0):
                raise ValueError(f"{f.name()}: the usual decisions contradict each other at {k}")
            v = ca.SX(fixed[k])
        work[o[0]] = v
    ok = guard[0]
    for g in guard[1:]:
        ok = ca.logic_and(ok, g)
    result = [ca.vertcat(*x) for x in outs]
    i = f.name_out().index("status")
    result[i] = result[i] + ca.if_else(ok, 0.0, GUARD_BIT)
    opts = {"live_variables": False}
    fn = ca.Function(f.name(), sx_in, ca.cse(result), f.name_in(), f.name_out(), opts)
    alone = ca.Function("guard", sx_in, [ok], opts)
    return fn, alone, len(guard)


@contextlib.contextmanager
def kernels_swapped(law: Any, governor: Any) -> Iterator[None]:
    """Generation uses these kernels (and computes every derivation afresh)."""
    import pamgen.codegen.specs as specs

    saved = specs.build_kernels, specs.build_governor, os.environ.get("PAMGEN_NO_DERIVATION_CACHE")
    specs.build_kernels = lambda params, merge_repeated=True: law  # type: ignore[assignment]
    specs.build_governor = lambda params, merge_repeated=True: governor  # type: ignore[assignment]
    os.environ["PAMGEN_NO_DERIVATION_CACHE"] = "1"
    try:
        yield
    finally:
        specs.build_kernels, specs.build_governor = saved[0], saved[1]
        if saved[2] is None:
            os.environ.pop("PAMGEN_NO_DERIVATION_CACHE", None)


def target_figures(gen: Path, fw: Path) -> dict[str, Any]:
    """``make target-report`` of ``gen``: fig5's median, the worst path, each part's count.

    Built with ``-DPAM_NO_FLATTEN``: the kernels stay calls, so the exec trace splits a sample
    into them (inlined into ``pam_ctrl_step``, as the shipped build is, they merge).
    """
    from pamgen.codegen.cflags import GCC_CONTROLLER_CODEGEN
    from pamgen.firmware_c.tools.exec_trace import calls, exec_trace
    from pamgen.firmware_c.tools.fwtools import read_elf

    cmd = ["make", "-s", "target-report", f"GEN={gen}", f"FW_BUILD={fw}"]
    cmd.append("M4_CTRL_CFLAGS=" + " ".join((*GCC_CONTROLLER_CODEGEN, "-DPAM_NO_FLATTEN")))
    cmd.append("REPORT_ARGS=--no-trace --plan-cases 10")
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True)
    ins = json.loads((fw / "target_report.json").read_text())["instructions"]
    elf = fw / "m4" / "bench.elf"
    funcs, _ = read_elf(elf)
    sample = calls(exec_trace(elf, ("--trace", "2")), funcs, "pam_ctrl_step")[1]
    owner = collections.Counter()
    for pc in sample:
        name = next((n for n, fn in funcs.items() if fn.addr <= pc < fn.addr + fn.size), "?")
        owner[name] += 1
    flash = json.loads((fw / "target_report.json").read_text())["flash"]
    parts = {p: owner[p] for p in PARTS}
    # the governor's kernels together: its test of being idle, its test at rest, then its
    # at-rest outputs or its step
    parts["governor"] = sum(n for p, n in parts.items() if p.startswith("pam_kernel_ref_governor"))
    return {"median": ins["median"], "parts": parts, "flash_B": flash["step_total"]}


def main(argv: list[str] | None = None) -> int:
    """Print the fast path's decisions, its guard and its measured cost beside today's step."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--share", type=float, default=0.99, help="a usual decision's share")
    ap.add_argument("--work", type=Path, default=None, help="keep the builds here")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    from pamgen.cli.main import main as pamgen_main
    from pamgen.core.resources import reference_params_file
    from pamgen.model.controller_kernels import printed_update

    rec = record_fig5()
    rc = rec.controller
    # the printed kernels (the valve's flow at the measured pressure an input), on the
    # recorded inputs with that flow
    upd, gstep, flow = printed_update(rc.kernels), rc.governor.step_with_flow, rc.kernels.valve_flow
    rec_upd = [(*x, np.asarray(flow(x[0], x[1], x[3]), float)) for x in rec.update]
    rec_gov = [(*x, np.asarray(flow(x[0], x[1], x[3]), float)) for x in rec.governor]
    # every fifth sample of the 6,000: the decisions' shares, at a fifth of the evaluations
    fixed_law = usual_decisions(upd, rec_upd[::5], args.share)
    fixed_gov = usual_decisions(gstep, rec_gov[::5], args.share)
    law, law_guard, n_law = fast_path(upd, fixed_law)
    gov, gov_guard, n_gov = fast_path(gstep, fixed_gov)
    ops = {
        name: [live_operations(fn, smp) for fn in fns]
        for name, fns, smp in (
            ("law", (upd, law, law_guard), rec_upd[::5]),
            ("governor", (gstep, gov, gov_guard), rec_gov[::5]),
        )
    }
    checks = {
        "law": agreement(upd, law, law_guard, rec_upd),
        "governor": agreement(gstep, gov, gov_guard, rec_gov),
    }
    kernels = dataclasses.replace(rc.kernels, update_traced=law, update_trace=())
    governor = dataclasses.replace(rc.governor, step_with_flow=gov)
    with tempfile.TemporaryDirectory() as tmp:
        work = args.work or Path(tmp)
        gen = work / "gen-fast"
        with kernels_swapped(kernels, governor):
            argv_gen = ["generate", "--params", str(reference_params_file()), "--out", str(gen)]
            code = pamgen_main([*argv_gen, "--force"])
        if code != 0:
            return code
        fast = target_figures(gen, work / "fw-fast")
        today = target_figures(ROOT / "generated", work / "fw-today")
    print(
        f"usual decisions fixed (taken one way in >= {args.share:g} of fig5's samples): "
        f"law {len(fixed_law)}, governor {len(fixed_gov)}; the guard's comparisons: "
        f"law {n_law}, governor {n_gov}"
    )
    for name, (held, same, total) in checks.items():
        print(
            f"{name}: the guard holds in {held} of fig5's {total} samples; the fast path's "
            f"outputs equal the kernel's in {same} of them"
        )
    print("operations of CasADi's graph a fig5 sample needs (median; parameter-only work hoisted):")
    print(f"  {'':10s} {'today':>7s} {'fast path':>10s} {'its guard':>10s}")
    for name, (full, fast_ops, guard_ops) in ops.items():
        print(f"  {name:10s} {full:7d} {fast_ops:10d} {guard_ops:10d}")
    print("instructions of one fig5 sample (make target-report's exec trace, Cortex-M4F):")
    print(f"  {'':28s} {'today':>7s} {'fast path':>10s}")
    for p in (*PARTS, "governor"):
        print(f"  {p:28s} {today['parts'][p]:7d} {fast['parts'][p]:10d}")
    print(f"  {'fig5 median, pam_ctrl_step':28s} {today['median']:7.0f} {fast['median']:10.0f}")
    print(f"  {'flash of pam_ctrl_step, B':28s} {today['flash_B']:7d} {fast['flash_B']:10d}")
    if args.json is not None:
        figures = {
            "share": args.share,
            "fixed": {"law": len(fixed_law), "governor": len(fixed_gov)},
            "guard_terms": {"law": n_law, "governor": n_gov},
            "agreement": {
                k: dict(zip(("held", "same", "samples"), v, strict=True)) for k, v in checks.items()
            },
            "operations": {
                k: dict(zip(("today", "fast", "guard"), v, strict=True)) for k, v in ops.items()
            },
            "today": today,
            "fast": fast,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
