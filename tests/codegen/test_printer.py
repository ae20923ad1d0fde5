"""The SX -> C printer on small graphs: operations, literals, in-place outputs, logic."""

from __future__ import annotations

import ctypes
import re

import casadi as ca
import numpy as np
import pytest

from pamgen.codegen.cbuild import compile_c
from pamgen.codegen.printer import PrinterError, c_literal, print_kernel

HEADER = (
    "#include <math.h>\n#include <stdbool.h>\n#define PAM_R(x) x\n#define PAM_TANH tanh\n"
    "#define PAM_SQRT sqrt\n#define PAM_FLOOR floor\n#define PAM_EXP exp\n#define PAM_FABS fabs\n"
    # the selects of <prefix>_types.h (static inline functions)
    "static inline double pam_select(bool c, double a, double b) { return c ? a : b; }\n"
    "static inline double pam_fmax(double a, double b) { return (a > b) ? a : b; }\n"
    "static inline double pam_fmin(double a, double b) { return (a < b) ? a : b; }\n"
    "static inline bool pam_and(bool a, bool b) { return a && b; }\n"
    "static inline bool pam_or(bool a, bool b) { return a || b; }\n"
    "static inline bool pam_select_flag(bool c, bool a, bool b) { return c ? a : b; }\n"
    "#define PAM_SELECT pam_select\n#define PAM_FMAX pam_fmax\n#define PAM_FMIN pam_fmin\n"
    "#define PAM_AND pam_and\n#define PAM_OR pam_or\n#define PAM_SELECT_FLAG pam_select_flag\n"
)


def _source(fn, name, inplace=None):
    n_in, n_out = fn.nnz_in(0), fn.nnz_out(0)
    pk = print_kernel(
        fn,
        [[f"x[{i}]" for i in range(n_in)]],
        [[f"y[{i}]" for i in range(n_out)]],
        "PAM",
        "double",
        inplace,
    )
    body = "\n".join(pk.lines)
    text = f"void {name}(const double *x, double *y);\nvoid {name}(const double *x, double *y)\n"
    return text + f"{{\n(void)x;\n{body}\n}}\n", pk


def _compile(tmp_path, sources, tag):
    src = tmp_path / f"{tag}.c"
    src.write_text(HEADER + "".join(sources))
    return ctypes.CDLL(str(compile_c([src], tmp_path / f"lib{tag}.so", "double")))


def _build(tmp_path, fn, inplace=None, name="k"):
    text, pk = _source(fn, name, inplace)
    f = getattr(_compile(tmp_path, [text], name), name)
    f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    return f, pk


def _call(f, x, n_out):
    x, y = np.ascontiguousarray(x, float), np.zeros(n_out)
    f(x.ctypes.data, y.ctypes.data)
    return y


def test_inplace_output_waits_for_its_input(tmp_path):
    x = ca.SX.sym("x", 3)
    # y[0] is a constant (ready before anything is read), y[1] and y[2] swap inputs
    fn = ca.Function(
        "f",
        [x],
        [ca.vertcat(2.5, x[0] * x[2] + 1, ca.tanh(x[1]) - x[0])],
        {"live_variables": False},
    )
    f, pk = _build(tmp_path, fn, inplace={0: 0})
    buf = np.array([0.3, -0.7, 2.0])
    expect = np.asarray(fn(buf)).ravel()
    f(buf.ctypes.data, buf.ctypes.data)  # output written over its own input
    assert np.array_equal(buf, expect)
    first_store = next(i for i, ln in enumerate(pk.lines) if ln.startswith("y[0]"))
    read_x0 = next(i for i, ln in enumerate(pk.lines) if "= x[0];" in ln)
    assert first_store > read_x0


def test_if_else_does_not_propagate_nan_from_the_branch_not_taken(tmp_path):
    x = ca.SX.sym("x", 2)
    fn = ca.Function(
        "g",
        [x],
        [ca.if_else(x[0] > 0, ca.sqrt(x[1]), ca.fmax(x[1], 0.0))],
        {"live_variables": False},
    )
    f, _ = _build(tmp_path, fn, name="g")
    for a, b in [(1.0, 4.0), (-1.0, -4.0), (-1.0, 9.0)]:
        buf, out = np.array([a, b]), np.zeros(1)
        f(buf.ctypes.data, out.ctypes.data)
        assert out[0] == float(fn([a, b])), (a, b)  # sqrt(-4) = NaN is not taken


def test_literals():
    assert c_literal(1.26, "PAM") == "PAM_R(1.26)"
    assert c_literal(-2.0, "PAM") == "(-PAM_R(2.0))"
    assert c_literal(1e-05, "PAM") == "PAM_R(1e-05)"
    with pytest.raises(PrinterError):
        c_literal(float("nan"), "PAM")


def test_binding_length_is_checked():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("h", [x], [x[0] + x[1]], {"live_variables": False})
    with pytest.raises(PrinterError, match="2 nonzeros, 1 bindings"):
        print_kernel(fn, [["a"]], [["y"]], "PAM", "double")


def test_reused_work_slots_are_refused():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("r", [x], [ca.vertcat(x[0] * x[1] + 5.0, ca.sin(x[0]) * 22.0)])
    with pytest.raises(PrinterError, match="live_variables"):
        print_kernel(fn, [["a", "b"]], [["y0", "y1"]], "PAM", "double")


def test_logic_is_printed_as_bool_flags(tmp_path):
    x = ca.SX.sym("x", 3)
    fin = [ca.fabs(x[i]) <= 1e30 for i in range(3)]
    ok = fin[0] * fin[1] * fin[2]  # CasADi's way of writing a && b && c
    bad = ca.logic_or(ca.logic_not(ok), x[0] > x[1])
    fn = ca.Function(
        "flags", [x], [ca.vertcat(2.0 * bad + 4.0 * ok, ca.if_else(bad, -1.5, x[2]))], _LV
    )
    f, pk = _build(tmp_path, fn, name="flags")
    text = "\n".join(pk.lines)
    assert "const bool" in text and "PAM_AND(" in text and "PAM_OR(" in text
    assert "PAM_R(1.0), PAM_R(0.0))" not in text  # no flag made real ...
    assert " * " not in text  # ... and no product of flags
    rng = np.random.default_rng(5)
    for row in _special_rows(rng, 3, 300):
        got = _call(f, row, 2)
        want = np.asarray(fn(row)).ravel()
        assert np.array_equal(got, want, equal_nan=True), row


def test_if_else_is_one_select(tmp_path):
    x = ca.SX.sym("x", 3)
    fn = ca.Function("sel", [x], [ca.if_else(x[0] < x[1], x[1] * 3.0, x[2] - 1.0)], _LV)
    f, pk = _build(tmp_path, fn, name="sel")
    selects = [ln for ln in pk.lines if "PAM_SELECT(" in ln]
    assert len(selects) == 1 and "PAM_R(0.0)" not in selects[0]  # c ? a : b, no half-selects
    assert not any("!" in ln or " + " in ln for ln in pk.lines)
    rng = np.random.default_rng(6)
    for row in _special_rows(rng, 3, 200):
        assert np.array_equal(_call(f, row, 1), np.asarray(fn(row)).ravel(), equal_nan=True)


def _smax(a, b):
    return a if a > b else b  # <P>_FMAX: compare-and-select


def _smin(a, b):
    return a if a < b else b


def test_floor_of_a_clamped_value_is_a_conversion(tmp_path):
    x = ca.SX.sym("x", 1)
    v = x[0]
    cast = [  # provably in [0, 16] and not NaN (a NaN first operand of fmin yields 16)
        ca.floor(ca.fmin(ca.fmax(v, 0.0), 16.0)),
        ca.floor(ca.fmin(ca.fmax(0.0, v), 16.0)),
    ]
    kept = [  # NaN passes (twice) / no upper bound below 2^24: never negative, the library's
        # floor at or above 2^24 and for NaN / no lower bound: the library's floor
        ca.floor(ca.fmax(0.0, v)),
        ca.floor(ca.fmin(16.0, ca.fmax(0.0, v))),
        ca.floor(ca.fmin(ca.fmax(v, 0.0), 1e9)),
        ca.floor(ca.fmin(v, 16.0)),
    ]
    fn = ca.Function("fl", [x], [ca.vertcat(*cast, *kept)], _LV)
    f, pk = _build(tmp_path, fn, name="fl")
    text = "\n".join(pk.lines)
    assert text.count("(double)(int)") == 5 and text.count("PAM_FLOOR(") == 4
    assert text.count("< PAM_R(16777216.0)) ?") == 3
    rng = np.random.default_rng(7)
    vals = np.concatenate(
        [rng.uniform(-5, 25, 400), np.arange(-2, 18, 0.25), [np.nan, np.inf, -np.inf, 1e12]]
    )
    for val in vals:
        want = np.floor(
            [
                _smin(_smax(val, 0.0), 16.0),
                _smin(_smax(0.0, val), 16.0),
                _smax(0.0, val),
                _smin(16.0, _smax(0.0, val)),
                _smin(_smax(val, 0.0), 1e9),
                _smin(val, 16.0),
            ]
        )
        assert np.array_equal(_call(f, [val], 6), want, equal_nan=True), val


#: operations of the random graphs: (arity, builder)
_RANDOM_OPS = (
    (2, lambda a, b: a + b),
    (2, lambda a, b: a * b),
    (2, lambda a, b: a - b),
    (2, lambda a, b: a < b),
    (2, lambda a, b: a <= b),
    (2, lambda a, b: a == b),
    (2, lambda a, b: ca.logic_and(a, b)),
    (2, lambda a, b: ca.logic_or(a, b)),
    (1, ca.logic_not),
    (1, lambda a: ca.fabs(a) <= 1e30),
    (2, lambda c, a: ca.if_else(c, a, 0.0)),
    (1, lambda a: ca.fmax(a, -1.0)),
    (1, lambda a: ca.fmin(a, 0.5)),
    (1, lambda a: 2.0 * a),
    (1, lambda a: -3.0 * a),
    (1, lambda a: ca.floor(ca.fmin(ca.fmax(a, 0.0), 9.0))),
)


def _random_graph(rng, x, n_nodes):
    nodes = [x[i] for i in range(x.numel())]
    for _ in range(n_nodes):
        if rng.uniform() < 0.25:  # if_else of two earlier nodes
            c, a, b = (nodes[i] for i in rng.integers(0, len(nodes), 3))
            nodes.append(ca.if_else(c, a, b))
            continue
        ar, op = _RANDOM_OPS[rng.integers(0, len(_RANDOM_OPS))]
        nodes.append(op(*(nodes[i] for i in rng.integers(0, len(nodes), ar))))
    return ca.vertcat(*nodes[-4:])


def _special_rows(rng, n, count):
    """Rows mixing ordinary values, 0/1 (flags), signed zeros, infinities and NaN."""
    pool = np.array([0.0, -0.0, 1.0, -1.0, 2.5, np.inf, -np.inf, np.nan, 0.5, 7.0])
    rows = rng.choice(pool, (count, n))
    mix = rng.uniform(size=(count, n)) < 0.4
    rows[mix] = rng.normal(0, 3, mix.sum())
    return rows


def test_random_logic_graphs_match_casadi(tmp_path):
    """Any mix of logic, selects, clamps and arithmetic prints to C that CasADi agrees with."""
    rng = np.random.default_rng(20261216)
    x = ca.SX.sym("x", 4)
    fns = [ca.Function(f"g{i}", [x], [_random_graph(rng, x, 18)], _LV) for i in range(40)]
    lib = _compile(tmp_path, [_source(fn, fn.name())[0] for fn in fns], "random")
    rows = _special_rows(rng, 4, 150)
    for fn in fns:
        f = getattr(lib, fn.name())
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        want = np.asarray(fn.map(len(rows))(rows.T)).T
        got = np.array([_call(f, r, 4) for r in rows])
        bad = ~((got == want) | (np.isnan(got) & np.isnan(want)))
        assert not bad.any(), (fn.name(), rows[bad.any(axis=1)][:3])


_LV = {"live_variables": False}


def _long_branch(x, n=20):
    acc = x
    for i in range(n):
        acc = ca.sin(acc) * 1.5 + x * (i + 1)
    return acc


def _build_with_sin(tmp_path, fn, name, inplace=None):
    """:func:`_build` for a kernel of :func:`_long_branch` (the header also maps PAM_SIN)."""
    text, pk = _source(fn, name, inplace)
    src = tmp_path / f"{name}.c"
    header = HEADER.replace(
        "#define PAM_FABS fabs\n", "#define PAM_FABS fabs\n#define PAM_SIN sin\n"
    )
    src.write_text(header + text)
    f = getattr(ctypes.CDLL(str(compile_c([src], tmp_path / f"lib{name}.so", "double"))), name)
    f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    return f, pk


def test_work_of_a_rare_branch_is_guarded(tmp_path):
    """The operations only a select's true branch needs run inside ``if (c)``; same values."""
    x = ca.SX.sym("x", 3)
    c = ca.fabs(x[0]) > 1e30  # "rare" (any condition works; the printer does not guess)
    rare = _long_branch(x[1])
    both = ca.logic_and(x[2] > 0, c)  # implies c: may read the guarded value too
    shared = _long_branch(x[2])  # used in two places: stays outside
    outs = ca.vertcat(
        ca.if_else(c, rare, x[2]),
        ca.if_else(both, rare * 2.0, shared),
        ca.if_else(c, shared, 0.0) + shared,
    )
    fn = ca.Function("guard", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "guard")
    blocks = [ln for ln in pk.lines if ln.startswith("if (")]
    assert len(blocks) == 1
    inside = _block_lines(pk, blocks[0])
    assert sum("PAM_SIN" in ln for ln in inside) == 20  # the rare branch, and only it
    assert sum("PAM_SIN" in ln for ln in pk.lines) == 40
    rng = np.random.default_rng(9)
    rows = _special_rows(rng, 3, 200)
    rows[::3, 0] = 1e31  # the branch taken
    _assert_values(f, fn, rows, 3)


def test_work_of_a_false_branch_is_guarded_by_the_negation(tmp_path):
    """The operations only a select's false branch needs run inside ``if (!c)``; same values."""
    x = ca.SX.sym("x", 3)
    c = ca.fabs(x[0]) <= 1e30  # usually true: the false branch is the rare one
    rare = _long_branch(x[1])
    either = ca.logic_or(c, x[2] > 0)  # implied by c: its false branch may read it too
    outs = ca.vertcat(ca.if_else(c, x[2], rare), ca.if_else(either, x[1], rare * 2.0))
    fn = ca.Function("nguard", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "nguard")
    blocks = [ln for ln in pk.lines if ln.startswith("if (")]
    assert len(blocks) == 1 and blocks[0].startswith("if (!"), blocks
    inside = _block_lines(pk, blocks[0])
    assert sum("PAM_SIN" in ln for ln in inside) == 20
    assert sum("PAM_SIN" in ln for ln in pk.lines) == 20
    rng = np.random.default_rng(13)
    rows = _special_rows(rng, 3, 300)
    rows[::3, 0] = np.nan  # the branch taken
    _assert_values(f, fn, rows, 2)


def _block_lines(pk, opener):
    """The lines of the printed block that ``opener`` (its ``if`` line) starts, to its ``}``."""
    inside = pk.lines[pk.lines.index(opener) + 1 :]
    return inside[: inside.index("}")]


def _assert_values(f, fn, rows, n_out):
    """The compiled kernel ``f`` gives CasADi's values of ``fn`` at every row (NaN for NaN)."""
    for row in rows:
        want = np.asarray(fn(row)).ravel()
        assert np.array_equal(_call(f, row, n_out), want, equal_nan=True), row


def _select_graph(rng, x, name, n_out, n_nodes=70):
    """A random graph on ``x`` dense in selects (40 % of its nodes), its last ``n_out`` nodes
    the outputs."""
    nodes = [x[j] for j in range(x.numel())]
    for _ in range(n_nodes):
        if rng.uniform() < 0.4:
            c, a, b = (nodes[j] for j in rng.integers(0, len(nodes), 3))
            nodes.append(ca.if_else(c, a, b))
            continue
        ar, op = _RANDOM_OPS[rng.integers(0, len(_RANDOM_OPS))]
        nodes.append(op(*(nodes[j] for j in rng.integers(0, len(nodes), ar))))
    return ca.Function(name, [x], [ca.vertcat(*nodes[-n_out:])], _LV)


def test_random_graphs_with_many_guarded_blocks_match_casadi(tmp_path):
    """Graphs dense in selects print many small, nested and negated blocks, some reading
    another select's work; CasADi agrees with every output on ordinary and special rows."""
    rng = np.random.default_rng(20261224)
    x = ca.SX.sym("x", 4)
    fns = [_select_graph(rng, x, f"h{i}", 6) for i in range(30)]
    sources = [_source(fn, fn.name()) for fn in fns]
    lib = _compile(tmp_path, [text for text, _ in sources], "dense")
    lines = [ln.strip() for _, pk in sources for ln in pk.lines]
    assert sum(ln.startswith("if (!") for ln in lines) >= 5  # the test exercises them
    assert sum(ln.startswith("if (") and not ln.startswith("if (!") for ln in lines) >= 5
    rows = _special_rows(rng, 4, 300)
    for fn in fns:
        f = getattr(lib, fn.name())
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        want = np.asarray(fn.map(len(rows))(rows.T)).T
        got = np.array([_call(f, r, 6) for r in rows])
        bad = ~((got == want) | (np.isnan(got) & np.isnan(want)))
        assert not bad.any(), (fn.name(), rows[bad.any(axis=1)][:3])


def test_guarded_blocks_are_apart_and_their_conditions_come_first():
    """Over dense random graphs no block reads a value another top-level block computes, feeds
    one or computes its condition, and a nested block's condition exists before it opens
    (blocks are placed by instruction index: either would read a value not yet computed)."""
    from pamgen.codegen.printer_analysis import analyse, operands
    from pamgen.codegen.printer_regions import all_members, find_regions

    rng = np.random.default_rng(1)
    x = ca.SX.sym("x", 4)
    n_regions = n_children = n_deeper = 0
    for _ in range(200):
        nodes = [x[j] for j in range(4)]
        for _ in range(80):  # each node from the 30 before it
            if rng.uniform() < 0.4:
                pick = rng.integers(max(0, len(nodes) - 30), len(nodes), 3)
                nodes.append(ca.if_else(*(nodes[j] for j in pick)))
                continue
            ar, op = _RANDOM_OPS[rng.integers(0, len(_RANDOM_OPS))]
            pick = rng.integers(max(0, len(nodes) - 30), len(nodes), ar)
            nodes.append(op(*(nodes[j] for j in pick)))
        an = analyse(ca.Function("h", [x], [ca.vertcat(*nodes[-8:])], _LV))
        producer = {an.outs[k][0]: k for k in range(len(an.ops)) if an.ops[k] != ca.OP_OUTPUT}
        regions = find_regions(an)
        owner = {m: j for j, r in enumerate(regions) for m in r.members}
        for j, r in enumerate(regions):
            n_regions += 1
            assert owner.get(producer.get(r.cond)) is None
            for m in r.members:
                assert all(owner.get(producer.get(w), j) == j for w in operands(an, m))
            hosts = [((r,), kid) for kid in r.children]
            while hosts:  # every depth: a block's condition exists before each block around
                chain, kid = hosts.pop()  # it opens (or is computed inside that block)
                n_children += 1
                n_deeper += len(chain) > 1
                p = producer.get(kid.cond)
                for around in chain:
                    assert p is None or p in all_members(around) or p <= around.after
                hosts += [((*chain, kid), k) for k in kid.children]
    assert n_regions > 300 and n_children > 50 and n_deeper > 2  # the sweep exercises all


def test_floor_of_a_value_never_negative_is_a_truncation_below_2_24(tmp_path):
    """``floor`` of what is never negative (a square root, an absolute value, their sums and
    positive multiples) truncates below 2^24 and calls the library at or above it and for NaN:
    the same values as CasADi's floor, huge, infinite and NaN ones included."""
    x = ca.SX.sym("x", 2)
    outs = ca.vertcat(
        ca.floor(0.5 * (1.0 + ca.sqrt(1.0 + 8.0 * ca.fabs(x[0])))),  # the governor's tracker
        ca.floor(ca.fabs(x[1]) * 3.0 + ca.sqrt(x[0])),
        ca.floor(x[0] + 1.0),  # may be negative: the library call stays
    )
    fn = ca.Function("fl", [x], [outs], _LV)
    f, pk = _build(tmp_path, fn, name="fl")
    text = "\n".join(pk.lines)
    assert text.count("(double)(int)") == 2 and text.count("PAM_FLOOR(") == 3, text
    big = [2.0**24 - 1.0, 2.0**24, 2.0**24 + 2.0, 2.0**31, 1e20, np.inf, -np.inf, np.nan]
    rows = [(a, b) for a in [0.0, 0.49, 3.7, -2.5, *big] for b in [0.0, -1.3, 5.6e6, *big]]
    _assert_values(f, fn, rows, 3)


def test_binding_errors_name_the_input_and_both_counts():
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u_V")
    fn = ca.Function("f", [x, u], [x * u], ["x", "u_V"], ["dx"], {"live_variables": False})
    with pytest.raises(PrinterError, match=r"input 1 \(u_V\) has 1 nonzeros, 2 bindings given"):
        print_kernel(fn, [["a", "b"], ["c", "d"]], [["y0", "y1"]], "PAM", "double")
    with pytest.raises(PrinterError, match=r"output 0 \(dx\) has 2 nonzeros, 3 bindings given"):
        print_kernel(fn, [["a", "b"], ["c"]], [["y0", "y1", "y2"]], "PAM", "double")
    with pytest.raises(
        PrinterError, match=r"2 inputs and 1 outputs \(x, u_V; dx\), bindings given for 1 and 1"
    ):
        print_kernel(fn, [["a", "b"]], [["y0", "y1"]], "PAM", "double")


def test_a_rare_branch_inside_a_guarded_region_gets_its_own_block(tmp_path):
    """A region wholly inside another (its condition implies the host's) nests; same values."""
    x = ca.SX.sym("x", 4)
    c_out = ca.fabs(x[0]) > 1e30
    c_in = ca.logic_and(x[3] > 0, c_out)  # implies c_out (as returning implies no fault)
    host_only = _long_branch(x[1])
    inner = _long_branch(x[2])  # needed only while c_in: inside the host, and exported by it
    outs = ca.vertcat(
        ca.if_else(c_out, host_only + ca.if_else(c_in, inner, 0.0), x[2]),
        ca.if_else(c_in, inner * 2.0, x[3]),
    )
    fn = ca.Function("nest", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "nest")
    outer = [i for i, ln in enumerate(pk.lines) if ln.startswith("if (")]
    nested = [i for i, ln in enumerate(pk.lines) if ln.startswith("    if (")]
    assert len(outer) == 1 and len(nested) == 1 and outer[0] < nested[0]
    block = pk.lines[nested[0] + 1 :]
    block = block[: block.index("    }")]
    assert sum("PAM_SIN" in ln for ln in block) == 20  # the inner branch, and only it
    assert sum("PAM_SIN" in ln for ln in pk.lines) == 40
    rng = np.random.default_rng(11)
    rows = _special_rows(rng, 4, 400)
    rows[::2, 0] = 1e31  # the host taken in half the rows, the inner branch in a quarter
    rows[:, 3] = np.where(rng.random(len(rows)) < 0.5, -1.0, 1.0) * np.abs(rows[:, 3])
    taken = 0
    for row in rows:
        want = np.asarray(fn(row)).ravel()
        assert np.array_equal(_call(f, row, 2), want, equal_nan=True), row
        taken += bool(abs(row[0]) > 1e30 and row[3] > 0)
    assert taken > 50


def test_a_rare_branch_inside_a_nested_block_nests_again(tmp_path):
    """Three conditions, each implying the one before: three blocks, one inside the other (a
    tracker's work inside a test's inside the step's), each with only its own branch's work;
    the same values as CasADi's on rows that take each depth."""
    x = ca.SX.sym("x", 4)
    c1 = ca.fabs(x[0]) > 1e30
    c2 = ca.logic_and(x[3] > 0, c1)
    c3 = ca.logic_and(x[1] > 0, c2)
    b1, b2, b3 = _long_branch(x[1]), _long_branch(x[2]), _long_branch(x[3])
    outs = ca.vertcat(
        ca.if_else(c1, b1 + ca.if_else(c2, b2 + ca.if_else(c3, b3, 0.0), 0.0), x[2]),
        ca.if_else(c2, b2 * 2.0 + ca.if_else(c3, b3, 1.0), x[3]),
    )
    fn = ca.Function("nest3", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "nest3")
    opens = [(len(ln) - len(ln.lstrip()), i) for i, ln in enumerate(pk.lines) if "if (" in ln]
    assert sorted(d for d, _ in opens) == [0, 4, 8], pk.lines
    (_, i1), (_, i2), (_, i3) = sorted(opens)
    assert i1 < i2 < i3
    inner = pk.lines[i3 + 1 :]
    inner = inner[: inner.index("        }")]
    assert sum("PAM_SIN" in ln for ln in inner) == 20  # the third branch, and only it
    assert sum("PAM_SIN" in ln for ln in pk.lines) == 60
    rng = np.random.default_rng(12)
    rows = _special_rows(rng, 4, 600)
    rows[::2, 0] = 1e31
    for col in (1, 3):
        rows[:, col] = np.where(rng.random(len(rows)) < 0.5, -1.0, 1.0) * np.abs(rows[:, col])
    depth3 = 0
    for row in rows:
        want = np.asarray(fn(row)).ravel()
        assert np.array_equal(_call(f, row, 2), want, equal_nan=True), row
        depth3 += bool(abs(row[0]) > 1e30 and row[3] > 0 and row[1] > 0)
    assert depth3 > 30


def test_a_nested_block_waits_for_its_condition_behind_every_block_around_it(tmp_path):
    """A third-level block whose condition is computed at top level after the outer block's
    dependencies (but before the middle block's) cannot open inside the outer block, where its
    condition does not exist yet: it stays a part of the middle block; the C compiles and
    gives CasADi's values (a review's counterexample to a check against the host alone)."""
    x = ca.SX.sym("x", 4)
    c_r, c_k = x[0] > 0, x[1] > 0
    c = (x[3] * 2.0) > 1.0
    d = ca.logic_and(c_r, ca.logic_and(c_k, c))
    r_v = _long_branch(x[0], 6)
    k_v = _long_branch(r_v, 6)
    g_v = _long_branch(k_v + x[3], 6)
    s_r = ca.if_else(c_r, r_v + ca.if_else(c_k, k_v, 0.0), 0.0)
    outs = ca.vertcat(ca.if_else(d, g_v, 0.0), s_r)
    fn = ca.Function("late", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "late")
    declared: set[str] = set()
    for ln in pk.lines:  # every block's condition is declared before the block opens
        m = re.match(r"\s*if \(!?(w\d+)\)", ln)
        if m:
            assert m.group(1) in declared, (m.group(1), pk.lines)
        m = re.match(r"\s*(?:const )?(?:bool|pam_real|double) (w\d+) =", ln)
        if m:
            declared.add(m.group(1))
    rng = np.random.default_rng(13)
    rows = _special_rows(rng, 4, 300)
    rows[:, :2] = np.where(rng.random((len(rows), 2)) < 0.5, -1.0, 1.0) * np.abs(rows[:, :2])
    for row in rows:
        want = np.asarray(fn(row)).ravel()
        assert np.array_equal(_call(f, row, 2), want, equal_nan=True), row


def test_selects_on_a_region_condition_are_taken_by_its_block(tmp_path):
    """``c ? rare : b`` and ``!c ? a : 0`` become a variable that starts at the common value and
    is assigned in the ``if (c)`` block (no select left for them, nor the negation); a select
    whose common value CasADi computes after the block stays; the same values either way."""
    x = ca.SX.sym("x", 3)
    c = ca.fabs(x[0]) > 1e30
    rare = _long_branch(x[1])
    outs = ca.vertcat(
        ca.if_else(c, rare, x[2]) * 3.0,
        ca.if_else(ca.logic_not(c), x[1], 0.0) + 1.0,
        ca.if_else(c, rare + 1.0, x[1] * x[2]),  # its common value comes after the block
    )
    fn = ca.Function("fold", [x], [outs], _LV)
    f, pk = _build_with_sin(tmp_path, fn, "fold")
    block = next(i for i, ln in enumerate(pk.lines) if ln.startswith("if ("))
    assert sum("PAM_SELECT" in ln for ln in pk.lines[block:]) == 1  # the third
    assert sum(ln.startswith("double w") for ln in pk.lines[:block]) == 3  # 2 folded, 1 export
    assert not any("!" in ln for ln in pk.lines)
    rng = np.random.default_rng(10)
    rows = _special_rows(rng, 3, 200)
    rows[::3, 0] = -1e31
    _assert_values(f, fn, rows, 3)


def test_status_words_are_integers_and_equal_casadi(tmp_path):
    """A sum of distinct power-of-two flags is printed as ``unsigned int`` (``?:`` and ``|``)."""
    x = ca.SX.sym("x", 4)
    f = [x[0] < x[1], x[1] <= x[2], ca.logic_and(x[2] > 0.0, x[3] != 0.0), x[3] < 0.0]
    word = 2.0 * f[0] + 4.0 * f[1] + 1024.0 * f[2] + 8192.0 * f[3]
    same_bit = 2.0 * f[0] + 2.0 * f[1]  # overlapping bits: a real sum (may be 4), not an "or"
    mixed = x[0] + 8.0 * f[3]  # a term read by a real sum stays a real select
    fn = ca.Function("words", [x], [ca.vertcat(word, same_bit, mixed, 1.0 * f[2])], _LV)
    g, pk = _build(tmp_path, fn, name="words")
    text = "\n".join(pk.lines)
    words = [ln for ln in pk.lines if ln.startswith("const unsigned int")]
    ors = [ln for ln in words if " | " in ln]
    assert len(ors) == 3, text  # the four bits of ``word``, joined three times
    assert "(double)" in text and "8192u" in text and "1024u" in text
    assert "PAM_SELECT(" in text  # same_bit and mixed keep their real selects
    rng = np.random.default_rng(12)
    for row in _special_rows(rng, 4, 400):
        assert np.array_equal(_call(g, row, 4), np.asarray(fn(row)).ravel(), equal_nan=True), row


def test_an_output_is_stored_as_soon_as_its_value_is_final(tmp_path):
    """A value final early is stored there, not after every earlier output's work."""
    x = ca.SX.sym("x", 3)
    early = x[1] * x[2]  # computed first: the work of output 0 starts from it
    late = early
    for _ in range(6):
        late = ca.sin(late) * x[1] + x[2]
    fn = ca.Function("early", [x], [ca.vertcat(late, early)], _LV)
    text, _ = _source(fn, "early")
    body = text.splitlines()
    store_early = next(i for i, ln in enumerate(body) if ln.startswith("y[1] ="))
    last_sin = max(i for i, ln in enumerate(body) if "PAM_SIN" in ln)
    assert store_early < last_sin, text
    f, _ = _build_with_sin(tmp_path, fn, "early")
    rng = np.random.default_rng(13)
    for row in _special_rows(rng, 3, 200):
        got = _call(f, row, 2)
        assert np.array_equal(got, np.asarray(fn(row)).ravel(), equal_nan=True), row


def test_status_bits_are_taken_where_their_flags_are_final(tmp_path):
    """Each term of a word is or-ed in as soon as its flag exists, in that order."""
    x = ca.SX.sym("x", 3)
    early = [x[0] < x[1], x[1] <= x[2]]
    late = x[0]
    for _ in range(6):
        late = ca.sin(late) * x[1] + x[2]
    flag_late = late > 0.0
    # CasADi's sum starts with the late bit: printed literally, both early flags wait for it
    word = 8.0 * flag_late + 2.0 * early[0] + 4.0 * early[1]
    fn = ca.Function("word", [x], [ca.vertcat(word, late)], _LV)
    text, _ = _source(fn, "word")
    body = text.splitlines()
    first_sin = min(i for i, ln in enumerate(body) if "PAM_SIN" in ln)
    ors = [i for i, ln in enumerate(body) if " | " in ln]
    assert len(ors) == 2 and ors[0] < first_sin < ors[1], text  # the early bits joined early
    f, _ = _build_with_sin(tmp_path, fn, "word")
    rng = np.random.default_rng(14)
    for row in _special_rows(rng, 3, 300):
        assert np.array_equal(_call(f, row, 2), np.asarray(fn(row)).ravel(), equal_nan=True), row


def test_work_runs_right_after_the_values_it_reads_exist(tmp_path):
    """Work CasADi puts after another output's is emitted once what it reads exists.

    With the input updated in place its reads are locals, made where CasADi first needs them
    (inside the work of output 0); ``side`` reads nothing else, so it follows those reads.
    """
    x = ca.SX.sym("x", 4)
    late = x[0]
    for _ in range(6):
        late = ca.sin(late) * x[1] + x[2]
    side = ca.sqrt(x[1] * x[1] + x[2] * x[2]) * 2.0
    fn = ca.Function("side", [x], [ca.vertcat(late, side, x[3], x[2])], _LV)
    text, _ = _source(fn, "side", inplace={0: 0})
    body = text.splitlines()
    sqrt_at = next(i for i, ln in enumerate(body) if "PAM_SQRT" in ln)
    last_sin = max(i for i, ln in enumerate(body) if "PAM_SIN" in ln)
    assert sqrt_at < last_sin, text
    f, _ = _build_with_sin(tmp_path, fn, "side", inplace={0: 0})
    rng = np.random.default_rng(15)
    for row in _special_rows(rng, 4, 200):
        buf = np.ascontiguousarray(row, float).copy()
        f(buf.ctypes.data, buf.ctypes.data)  # written over its own input
        assert np.array_equal(buf, np.asarray(fn(row)).ravel(), equal_nan=True), row


def test_kernels_run_once_have_no_guarded_blocks_and_the_step_has_both_kinds():
    """The gains and their derived constants (run once, at init) are printed straight: a
    branch saves nothing there and costs cppcheck's value flow (minutes on long functions);
    the step's kernels guard the work of either branch of a select."""
    from pathlib import Path

    gen = Path(__file__).resolve().parents[2] / "generated"
    gains = (gen / "pam_gains.c").read_text()
    step = (gen / "pam_controller.c").read_text()
    assert "if (" not in gains
    assert step.count("    if (!") > 5 and step.count("    if (w") > 5
