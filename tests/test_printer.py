"""The SX -> C printer on small graphs: operations, literals, in-place outputs."""

from __future__ import annotations

import ctypes

import casadi as ca
import numpy as np
import pytest

from pamgen.cbuild import compile_c
from pamgen.printer import PrinterError, c_literal, print_kernel


def _build(tmp_path, fn, inplace=None, name="k"):
    n_in, n_out = fn.nnz_in(0), fn.nnz_out(0)
    pk = print_kernel(
        fn,
        [[f"x[{i}]" for i in range(n_in)]],
        [[f"y[{i}]" for i in range(n_out)]],
        "PAM",
        "double",
        inplace,
    )
    src = tmp_path / f"{name}.c"
    src.write_text(
        "#include <math.h>\n#define PAM_R(x) x\n#define PAM_TANH tanh\n#define PAM_SQRT sqrt\n"
        "#define PAM_FMAX(a, b) ((a) > (b) ? (a) : (b))\n"
        f"void {name}(const double *x, double *y);\n"
        f"void {name}(const double *x, double *y)\n{{\n" + "\n".join(pk.lines) + "\n}\n"
    )
    lib = ctypes.CDLL(str(compile_c([src], tmp_path / f"lib{name}.so", "double")))
    f = getattr(lib, name)
    f.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    return f, pk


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
