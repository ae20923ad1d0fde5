"""The fast-path construction of ``python -m benchmarks.step_fastpath``, on a small kernel.

The kernel has the law's input layout (``prm``, ``gains`` first: hoisted) and a status output.
Its decisions are known by hand: which are fixed at which share, what the fast path computes
and when its guard holds; the fast path must equal the kernel wherever the guard holds, on
seeded random samples that cover both sides of every decision.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from benchmarks.step_fastpath import (
    GUARD_BIT,
    agreement,
    fast_path,
    live_operations,
    usual_decisions,
)


def _kernel() -> ca.Function:
    prm, gains = ca.SX.sym("prm", 1), ca.SX.sym("gains", 1)
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    ok = ca.logic_and(ca.fabs(x) <= prm[0], y >= 0.0)  # the usual case: both hold
    fault = ca.logic_not(ok)
    rare = ca.sqrt(ca.fabs(x) + 1.0) * ca.exp(y)  # the other branch's work
    u = ca.if_else(ok, gains[0] * x + y, rare)
    sign = ca.if_else(x > 0.0, 1.0, -1.0)  # varies from sample to sample: never fixed
    status = ca.if_else(fault, 4.0, 0.0)
    return ca.Function(
        "ctrl_update", [prm, gains, x, y], [u * sign, status], ["prm", "gains", "x", "y"],
        ["u", "status"], {"live_variables": False},
    )  # fmt: skip


def _samples(n: int, rare_every: int, seed: int = 31) -> list[tuple[float, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        x = rng.uniform(-0.9, 0.9)
        y = rng.uniform(0.0, 2.0)
        if i % rare_every == 0:
            x, y = (5.0, y) if i % 2 else (x, -1.0)  # outside the usual case, either way
        out.append((1.0, 3.0, x, y))
    return out


def test_the_usual_decisions_are_fixed_and_the_varying_one_is_not():
    f = _kernel()
    samples = _samples(400, 100)
    fixed = usual_decisions(f, samples, 0.99)
    every = ca.Function("every", f.sx_in(), [f.instructions_sx()])
    values = np.array([np.asarray(every(*smp), float).ravel() for smp in samples])
    for k, v in fixed.items():  # each at the value of 396 of the 400 samples (or all)
        assert (values[:, k] == v).sum() >= 396
    # x > 0 varies (about half the samples each way): it stays a select of the fast path
    split = [
        k
        for k in range(f.n_instructions())
        if f.instruction_id(k) == ca.OP_LT and 0.3 < values[:, k].mean() < 0.7
    ]
    assert len(split) == 1 and split[0] not in fixed
    fast, guard, n_guard = fast_path(f, fixed)
    assert n_guard == 2  # |x| <= prm and y >= 0: the logic of fixed decisions is constant
    # the rare branch's work is gone from the fast path: no exp, no sqrt
    body = str(fast.call(fast.sx_in())[0])
    assert "exp" not in body and "sqrt" not in body
    # more samples outside the usual case than the share allows: nothing is fixed there
    assert len(usual_decisions(f, _samples(400, 10), 0.99)) < len(fixed)


def test_the_fast_path_equals_the_kernel_where_its_guard_holds_and_flags_the_rest():
    f = _kernel()
    fast, guard, _ = fast_path(f, usual_decisions(f, _samples(400, 100), 0.99))
    samples = _samples(1000, 7, seed=5)
    held, same, total = agreement(f, fast, guard, samples)
    assert total == 1000 and 0 < held < total and same == held
    for smp in samples:
        if float(guard(*smp)) == 0.0:  # the guard fails: its bit is set in the status
            assert float(fast(*smp)[1]) >= GUARD_BIT


def test_the_fast_path_needs_fewer_operations():
    f = _kernel()
    samples = _samples(400, 100)
    fast, guard, _ = fast_path(f, usual_decisions(f, samples, 0.99))
    assert live_operations(guard, samples) < live_operations(fast, samples)
    assert live_operations(fast, samples) < live_operations(f, samples)
