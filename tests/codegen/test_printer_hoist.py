"""Work moved earlier so that a guarded block can be placed (pamgen.codegen.printer_hoist)."""

from __future__ import annotations

import ctypes

import casadi as ca
import numpy as np

from pamgen.codegen.printer_analysis import analyse, operands
from pamgen.codegen.printer_hoist import guarded_ops, placed_regions
from pamgen.codegen.printer_regions import find_regions
from pamgen.model.casadi_graph import arity
from tests.codegen.test_printer import (
    _LV,
    _assert_values,
    _block_lines,
    _build_with_sin,
    _call,
    _compile,
    _long_branch,
    _select_graph,
    _source,
    _special_rows,
)


def _late_dependency():
    """A rare branch whose values the first output selects, and whose work for the second
    output reads a value CasADi computes only when it reaches that output (as the governor's
    tracker and its blend read the count of fitting samples)."""
    x = ca.SX.sym("x", 4)
    c = ca.fabs(x[0]) > 1e30  # rare
    late = ca.sin(x[3]) * 2.0  # also an output of its own: outside the branch
    first = ca.if_else(c, _long_branch(x[1]), x[2])
    second = ca.if_else(c, _long_branch(x[2] + late), x[1])
    return ca.Function("late", [x], [ca.vertcat(first, second, late)], _LV)


def test_a_late_dependency_is_moved_and_the_rare_branch_guarded(tmp_path):
    """In CasADi's order the block cannot be placed (its work would run every call); moved,
    one block holds both branches' work, and the values stay CasADi's."""
    fn = _late_dependency()
    an = analyse(fn)
    assert guarded_ops(find_regions(an)) < 40  # CasADi's order: the branch is not one block
    moved = placed_regions(an)[0]
    assert guarded_ops(find_regions(moved)) > 80
    f, pk = _build_with_sin(tmp_path, fn, "late")
    blocks = [ln for ln in pk.lines if ln.startswith("if (")]
    assert len(blocks) == 1, blocks
    inside = _block_lines(pk, blocks[0])
    assert sum("PAM_SIN" in ln for ln in inside) == 40  # both branches, and only they
    assert sum("PAM_SIN" in ln for ln in pk.lines) == 41
    rng = np.random.default_rng(31)
    rows = _special_rows(rng, 4, 300)
    rows[::3, 0] = 1e31  # the branch taken
    _assert_values(f, fn, rows, 3)


def _is_topological(an):
    """Every instruction after the instructions computing what it reads; the stores in order."""
    seen: set[int] = set()
    produced = {an.outs[j][0] for j in range(len(an.ops)) if an.ops[j] != ca.OP_OUTPUT}
    for k, op in enumerate(an.ops):
        if op in (ca.OP_INPUT, ca.OP_CONST):  # their arguments are no slots
            reads = []
        elif op == ca.OP_OUTPUT:
            reads = an.args[k][:1]
        else:
            reads = [*an.args[k][: arity(op)], *operands(an, k)]
        if any(w in produced and w not in seen for w in reads):
            return False
        if op != ca.OP_OUTPUT:
            seen.add(an.outs[k][0])
    return True


def test_moves_keep_the_order_valid_the_stores_in_place_and_the_values(tmp_path):
    """Over dense random graphs of selects: the new order is an order of the same
    instructions, each after what it reads, the stores in CasADi's order, the blocks never
    guard less work, and the printed graphs with moves compute CasADi's values."""

    rng = np.random.default_rng(20261225)
    x = ca.SX.sym("x", 4)
    moved_fns = []
    for i in range(150):
        fn = _select_graph(rng, x, f"h{i}", 12)
        an = analyse(fn)
        # every input free, as print_kernel's inputs read at each use
        free = frozenset(an.outs[k][0] for k, op in enumerate(an.ops) if op == ca.OP_INPUT)
        moved = placed_regions(an, free)[0]
        key = list(zip(an.ops, map(tuple, an.args), map(tuple, an.outs), strict=True))
        new = list(zip(moved.ops, map(tuple, moved.args), map(tuple, moved.outs), strict=True))
        assert sorted(key) == sorted(new)
        assert [t for t in key if t[0] == ca.OP_OUTPUT] == [t for t in new if t[0] == ca.OP_OUTPUT]
        assert _is_topological(moved)
        if key != new:  # a move is kept only where it guards more work
            assert guarded_ops(find_regions(moved, free)) > guarded_ops(find_regions(an, free))
            moved_fns.append(fn)
    assert len(moved_fns) >= 5  # the sweep exercises moves
    sources = [_source(fn, fn.name())[0] for fn in moved_fns]
    lib = _compile(tmp_path, sources, "moved")
    rows = _special_rows(rng, 4, 300)
    for fn in moved_fns:
        f = getattr(lib, fn.name())
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        want = np.asarray(fn.map(len(rows))(rows.T)).T
        got = np.array([_call(f, r, 12) for r in rows])
        bad = ~((got == want) | (np.isnan(got) & np.isnan(want)))
        assert not bad.any(), (fn.name(), rows[bad.any(axis=1)][:3])


def _counted_twice(late: bool):
    """A flag a select on ``c`` takes, which also has a use no select on ``c`` guards: the
    select joins ``c``'s region and reads the flag again; counted as two uses of a flag with
    two, the flag would join the region and read as false outside it whenever ``c`` is false
    (found by review; ``late`` adds a value CasADi computes after the region's first use, so
    that only a move lets the region be placed)."""
    x = ca.SX.sym("x", 4)
    c = x[0] > 0.0
    flag = x[1] < x[2]
    taken = ca.if_else(c, flag, x[3])
    outs = [ca.if_else(c, taken * 3.0 + 1.0, x[3])]
    extra = ca.sin(x[3]) * 2.0
    if late:
        outs.append(ca.if_else(c, (taken + extra) * 2.0, x[1]))
    outs.append(ca.if_else(x[3] > 0.0, flag, x[2]))
    if late:
        outs.append(extra)
    return ca.Function(f"twice{int(late)}", [x], [ca.vertcat(*outs)], _LV)


def test_a_use_a_joining_select_reads_again_is_counted_once(tmp_path):
    """The flag stays outside the block, with and without a move; CasADi's values."""
    rng = np.random.default_rng(5)
    rows = _special_rows(rng, 4, 300)
    rows[0] = [-1.0, 0.0, 1.0, 2.0]  # c false, the flag true: the reviewer's input
    for late in (False, True):
        fn = _counted_twice(late)
        f, _ = _build_with_sin(tmp_path, fn, fn.name())
        _assert_values(f, fn, rows, fn.nnz_out(0))
