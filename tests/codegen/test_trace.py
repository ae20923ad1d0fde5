"""Sections and named locals (pamgen.model.trace -> pamgen.codegen.printer): the same values,
traceable.

The printed kernel with a trace must compute what CasADi computes (the trace only adds leading
outputs that are not stored), carry each name where its value is first computed, head each
section before its first instruction, and keep the section order of the records.  Random
graphs test the class; the controller's own kernel is checked for every section the issue
names, and for the same results with and without the trace.
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from test_printer import _call, _compile

from pamgen.codegen.printer import OUTPUTS_SECTION, PrinterError, print_kernel
from pamgen.model.trace import Trace, TraceError

HERE = Path(__file__).resolve().parent


def _traced(x, body):
    tr = Trace()
    outs = body(tr)
    fn = ca.Function("f", [x], [*tr.outputs(), ca.vertcat(*outs)], {"live_variables": False})
    return fn, tr


def _print(fn, tr, n_out):
    pk = print_kernel(
        fn,
        [[f"x[{i}]" for i in range(fn.nnz_in(0))]],
        [[""]] * len(tr.items) + [[f"y[{i}]" for i in range(n_out)]],
        "PAM",
        "double",
        trace=tr.labels(),
    )
    return pk


def _random_body(rng, x, n_nodes, n_named):
    def body(tr):
        pool = [x[i] for i in range(x.numel())]
        named = sorted(rng.choice(np.arange(n_nodes), size=n_named, replace=False))
        for k in range(n_nodes):
            a, b = (pool[int(i)] for i in rng.integers(0, len(pool), 2))
            op = int(rng.integers(0, 4))
            e = [a + b, a * b, ca.tanh(a) - b, ca.fmax(a, b) * 0.5][op]
            if k in named:
                tr.section(f"section {k // 7}")
                e = tr.name(f"v{k}", e)
            pool.append(e)
        return pool[-4:]

    return body


def test_random_traced_graphs_compute_what_casadi_computes(tmp_path):
    rng = np.random.default_rng(1818)
    x = ca.SX.sym("x", 4)
    sources, cases = [], []
    for case in range(6):
        fn, tr = _traced(x, _random_body(rng, x, 40, 8))
        pk = _print(fn, tr, 4)
        body = "\n".join(pk.lines)
        sources.append(f"void k{case}(const double *x, double *y)\n{{\n{body}\n}}\n")
        cases.append((fn, tr, pk))
    lib = _compile(tmp_path, sources, "traced")
    for case, (fn, tr, pk) in enumerate(cases):
        f = getattr(lib, f"k{case}")
        f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        for xv in rng.uniform(-2.0, 2.0, (20, 4)):
            want = np.asarray(fn(xv)[-1], float).ravel()
            np.testing.assert_allclose(_call(f, xv, 4), want, rtol=1e-13, atol=1e-13)
        text = "\n".join(pk.lines)
        # headers in record order, each once per run, the names declared at most once
        heads = re.findall(r"/\* --- (.*?) --- \*/", text)
        titles = [s for s, _ in tr.labels()]
        order = [t for i, t in enumerate(titles) if i == 0 or titles[i - 1] != t]
        # headers: a subsequence of the record order (a section whose values earlier ones
        # already computed prints nothing); each value declared once, where it is first
        # computed: under its own section's header or an earlier one
        it = iter(order)
        assert all(h in it for h in heads if h != OUTPUTS_SECTION), (heads, order)
        for section, name in tr.labels():
            decl = re.findall(rf"\b(?:double|bool) {name} =", text)
            assert len(decl) <= 1
            if decl:
                at = text.index(decl[0])
                head = text[text.rfind("/* --- ", 0, at) + 7 :].split(" --- */")[0]
                assert order.index(head) <= order.index(section), (name, head, section)


def test_a_name_is_declared_where_its_value_is_first_computed():
    x = ca.SX.sym("x", 2)

    def body(tr):
        tr.section("first: eq. (1)")
        a = tr.name("a_N", x[0] * x[1])
        tr.section("second: eq. (2)")
        b = tr.name("b_Pa", ca.sin(a) + x[0])
        return [a + b, b * 2.0]

    fn, tr = _traced(x, body)
    lines = _print(fn, tr, 2).lines
    text = "\n".join(lines)
    assert lines[0] == "/* --- first: eq. (1) --- */"
    assert "const double a_N = x[0] * x[1];" in text
    assert text.index("first: eq. (1)") < text.index("a_N =") < text.index("second: eq. (2)")
    assert text.index("second: eq. (2)") < text.index("b_Pa =") < text.index(OUTPUTS_SECTION)
    assert "y[0] = " in text and "y[1] = " in text


def test_trace_names_are_checked():
    tr = Trace()
    with pytest.raises(TraceError, match="outside a section"):
        tr.name("F_N", ca.SX.sym("a"))
    tr.section("s")
    tr.name("F_N", ca.SX.sym("a"))
    with pytest.raises(TraceError, match="'F_N' is used twice"):
        tr.name("F_N", ca.SX.sym("b"))
    for bad in ("w12", "1x", "a-b"):
        with pytest.raises(TraceError, match=repr(bad)):
            tr.name(bad, ca.SX.sym("c"))


def test_a_traced_output_must_be_scalar():
    x = ca.SX.sym("x", 2)
    fn = ca.Function("f", [x], [x * 2.0, x + 1.0], {"live_variables": False})
    with pytest.raises(PrinterError, match="traced output 'v' must be a scalar, has 2"):
        print_kernel(fn, [["x[0]", "x[1]"]], [[""], ["y[0]", "y[1]"]], "PAM", "double",
                     trace=[("s", "v")])  # fmt: skip


def test_controller_kernel_has_every_section_of_the_paper():
    text = (HERE.parents[1] / "generated" / "pam_controller.c").read_text()
    body = text[text.index("void pam_kernel_ctrl_update(") :]
    body = body[: body.index("\n}\n")]
    heads = re.findall(r"/\* --- (.*?) --- \*/", body)
    for want in ("Checks", "Velocity estimate", "eq. (32)", "eq. (26)-(27), (34)",
                 "Compensation", "eq. (21)", "eq. (19)", "eq. (20)", "eq. (31)",
                 "Effective voltage of the commanded flow"):  # fmt: skip
        assert any(want in h for h in heads), want
    for name in ("F_ff_N", "F_md_N", "F_d_N", "p_d_Pa", "nu_Pa_per_s", "mdot_kg_per_s",
                 "zdot_hat_m_per_s", "F_dis_hat_N"):  # fmt: skip
        # a value computed in a guarded block is declared before it (not const)
        assert re.search(rf"\b(?:const )?pam_real {name} = ", body), name


def test_traced_and_plain_update_agree():
    from pamgen.model.controller_kernels import build_kernels
    from pamgen.model.param_io import load_params
    from pamgen.model.parameters import flatten

    prm = load_params(HERE.parents[1] / "params" / "reference_rig.toml")
    k = build_kernels(prm)
    rng = np.random.default_rng(7)
    p = flatten(prm)
    g = np.asarray(k.gains(p), float).ravel()
    n_tr = len(k.update_trace)
    for _ in range(5):
        st = [0.0, 10.0, 1e-4, 0.0, 0.0, 0.1, 3e5, 0.0, 0.0, 0.5] + rng.normal(0, 1e-3, 10)
        st = np.concatenate([st, np.zeros(k.update.size1_in(2) - 10)])  # supervision: at rest
        y = [0.1 + rng.normal(0, 1e-3), 3e5 + rng.normal(0, 1e3)]
        r = [0.1, rng.normal(0, 0.05), 0.0, 0.0]
        plain = k.update(p, g, st, y, r)
        traced = k.update_traced(p, g, st, y, r, k.valve_flow(p, g, y))[n_tr:]
        for a, b in zip(plain, traced, strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
