"""The generated C contract: strict C99 in both precisions, prefixed symbols, no heap, no
mutable statics, no double math in the float build, no recursion: for the controller of
``pamgen generate`` and the experiments of ``pamgen experiments``."""

from __future__ import annotations

import re
import subprocess

import pytest

from pamgen.codegen.cbuild import STRICT_FLAGS, compiler
from tests.support.experiments_support import experiments_dir
from tests.support.sil_support import GENERATED, PRECISIONS

OUTPUTS = ("generate", "experiments")


def _dir(which):
    return GENERATED if which == "generate" else experiments_dir()


DOUBLE_MATH = {
    "exp",
    "log",
    "sqrt",
    "tanh",
    "sinh",
    "expm1",
    "pow",
    "fabs",
    "floor",
    "fmin",
    "fmax",
    "sin",
    "cos",
}


def _objects(tmp_path, precision, which="generate"):
    objs = []
    for src in sorted(_dir(which).glob("*.c")):
        obj = tmp_path / f"{src.stem}.{precision}.o"
        cmd = [
            compiler(),
            *STRICT_FLAGS,
            "-O2",
            "-c",
            str(src),
            "-o",
            str(obj),
            "-Wmissing-prototypes",
            "-Wstrict-prototypes",
            "-Wcast-qual",
            "-Wvla",
            f"-I{GENERATED}",
        ]
        if precision == "float":
            cmd.append("-DPAM_USE_FLOAT")
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stderr}"
        objs.append(obj)
    return objs


def _symbols(obj):
    out = subprocess.run(["nm", "-P", str(obj)], capture_output=True, text=True, check=True).stdout
    return [line.split()[:2] for line in out.splitlines() if line.strip()]


@pytest.mark.parametrize("which", OUTPUTS)
@pytest.mark.parametrize("precision", PRECISIONS)
def test_strict_compile_and_symbols(tmp_path, precision, which):
    for obj in _objects(tmp_path, precision, which):
        for name, kind in _symbols(obj):
            if kind in "TDRB":  # defined global text / data / read-only / bss
                assert name.startswith("pam_"), f"{obj.name}: unprefixed symbol {name}"
            if kind in "dbB":
                pytest.fail(f"{obj.name}: mutable static or global data {name}")
            if kind == "U":
                assert name not in {"malloc", "calloc", "realloc", "free"}, name
                if precision == "float":
                    assert name not in DOUBLE_MATH, f"{obj.name}: float build calls {name}"


@pytest.mark.parametrize("which", OUTPUTS)
def test_sources_have_no_heap_or_mutable_static(which):
    for src in _dir(which).glob("*.[ch]"):
        text = src.read_text()
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), src.name
        for m in re.finditer(r"^\s*static\b(.*)$", text, re.M):
            assert "const" in m.group(1) or "(" in m.group(1), f"{src.name}: {m.group(0)}"


@pytest.mark.parametrize("which", OUTPUTS)
def test_call_graph_is_acyclic(tmp_path, which):
    """No recursion, direct or indirect, across every generated file (GCC's call graph)."""
    edges: dict[str, set[str]] = {}
    for src in sorted({*GENERATED.glob("*.c"), *_dir(which).glob("*.c")}):
        obj = tmp_path / f"{src.stem}.o"
        subprocess.run(
            [
                compiler(),
                "-std=c99",
                "-O0",
                "-fcallgraph-info",
                "-c",
                str(src),
                f"-I{GENERATED}",
                f"-I{_dir(which)}",
                "-o",
                str(obj),
            ],
            check=True,
            cwd=tmp_path,
        )
        text = (tmp_path / f"{src.stem}.ci").read_text()
        # a static function is named "file:function": keep only the file's name
        for a, b in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            edges.setdefault(a.rsplit("/", 1)[-1], set()).add(b.rsplit("/", 1)[-1])
    assert "pam_ctrl_step" in edges and "pam_kernel_ctrl_update" in edges["pam_ctrl_step"]
    if which == "experiments":
        assert "pam_ctrl_step" in edges["pam_experiments.c:pam_exp_move"], (
            "moves use the controller"
        )
        assert "pam_experiments.c:pam_exp_act" in edges["pam_exp_step"]
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in edges.get(node, ()):
            assert state.get(nxt) != 1, f"recursion: {' -> '.join(path + [node, nxt])}"
            if nxt not in state:
                visit(nxt, path + [node])
        state[node] = 2

    for node in list(edges):
        if node not in state:
            visit(node, [])


def test_sizes_are_defines():
    h = (GENERATED / "pam_controller.h").read_text() + (GENERATED / "pam_params.h").read_text()
    for name in (
        "PAM_N_STATE",
        "PAM_N_MEAS",
        "PAM_N_REF",
        "PAM_N_DIAG",
        "PAM_N_PARAMS",
        "PAM_N_VALVE_FLOW",
    ):
        assert re.search(rf"#define {name} \d+", h), name
