"""``pamgen vectors``: the golden vectors as a C header and the portable runner.

The header holds the vectors of :mod:`pamgen.verify.golden` as ``static const double`` arrays
(NaN and infinities as ``NAN``/``INFINITY`` of ``<math.h>``), the runner
(``golden_runner.c.in``, prefix substituted) checks the generated step against them.  This is
the one golden-vector format and the one C runner: the host tests build it with the host
compiler, :mod:`pamgen.verify.pil` for the Cortex-M4F (``pamgen verify --pil``, ``make pil``),
a user for their own target.  :func:`parse_runner_output` reads what the runner prints.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from pamgen.model import signals as sg
from pamgen.verify.golden import COLUMNS, GoldenVectors

RUNNER_TEMPLATE = "golden_runner.c.in"
#: the generated sources the runner links (``<prefix>_<name>.c``): the step and its defaults
STEP_SOURCES = ("controller", "params", "gains")
#: the runner's first line, naming the compiled precision, and its closing line
PRECISION_RE = re.compile(r"^golden precision: (double|float)$", re.M)
CLOSING_RE = re.compile(r"^(\d+) passed, (\d+) failed$", re.M)


def _num(x: float) -> str:
    if np.isnan(x):
        return "(double)NAN"
    if np.isinf(x):
        return "(double)INFINITY" if x > 0 else "(-(double)INFINITY)"
    text = f"{float(x):.17g}"
    if "e" not in text and "." not in text and "n" not in text:
        text += ".0"
    return text


def _array(ctype: str, name: str, a: np.ndarray, fmt: object = _num) -> str:
    a = np.asarray(a)
    dims = "".join(f"[{d}]" for d in a.shape)

    def body(x: np.ndarray, indent: str) -> str:
        if x.ndim == 1:
            return "{" + ", ".join(fmt(v) for v in x) + "}"
        return (
            "{\n"
            + ",\n".join(indent + "    " + body(row, indent + "    ") for row in x)
            + "\n"
            + indent
            + "}"
        )

    return f"static const {ctype} {name}{dims} = {body(a, '')};\n"


def header_text(v: GoldenVectors, prefix: str = "pam") -> str:
    """The text of ``<prefix>_golden_vectors.h``."""
    P, PU = prefix, prefix.upper()
    n_state = len(sg.CONTROLLER_STATE)
    pad = np.zeros((len(v.init_case_in), 1))
    parts = [
        f"/*\n * {P}_golden_vectors.h: golden vectors of the generated controller step.\n"
        " *\n * Written by `pamgen vectors` from the Python reference (pamgen.verify.golden) for\n"
        f" * {P}_default_params and {P}_default_gains. Do not edit.\n"
        f" * Checked by {P}_golden_runner.c.\n"
        " * Records: the init state, the recorded trajectory (state carried), single-step cases\n"
        " * with non-finite/out-of-range inputs or state, init cases. Output columns: "
        + ", ".join(COLUMNS)
        + ".\n * Tolerance: |c - e| <= rel |e| + abs (double: rel and abs below; float: abs)."
        "\n */\n",
        f"#ifndef {PU}_GOLDEN_VECTORS_H\n#define {PU}_GOLDEN_VECTORS_H\n\n#include <math.h>\n\n",
        f"#define {PU}_GV_N_IN 6\n#define {PU}_GV_N_STATE {n_state}\n",
        f"#define {PU}_GV_N_COL {1 + n_state}\n#define {PU}_GV_N_STEPS {len(v.steps_in)}UL\n",
        f"#define {PU}_GV_N_CASES {len(v.case_in)}UL\n",
        f"#define {PU}_GV_N_INIT_CASES {len(v.init_case_in)}UL\n\n",
        f"static const double {P}_gv_tol_rel_double = {_num(v.tol_rel_double)};\n",
        _array("double", f"{P}_gv_tol_abs_double", v.tol_abs_double),
        _array("double", f"{P}_gv_tol_abs_float", v.tol_abs_float),
        _array("double", f"{P}_gv_steps_valve_tol_float", v.steps_valve_tol_float),
        _array("double", f"{P}_gv_init_in", v.init_in),
        _array("double", f"{P}_gv_init_state", v.init_state),
        _array("double", f"{P}_gv_steps_in", v.steps_in),
        _array("double", f"{P}_gv_steps_out", v.steps_out),
        _array("unsigned int", f"{P}_gv_steps_status", v.steps_status, lambda s: f"{int(s)}U"),
        "/* cases: " + "; ".join(f"{k}: {w}" for k, w in enumerate(v.what)) + " */\n",
        _array("double", f"{P}_gv_case_state", v.case_state),
        _array("double", f"{P}_gv_case_in", v.case_in),
        _array("double", f"{P}_gv_case_out", v.case_out),
        _array("unsigned int", f"{P}_gv_case_status", v.case_status, lambda s: f"{int(s)}U"),
        _array("double", f"{P}_gv_case_tol_double", v.case_tol_double),
        _array("double", f"{P}_gv_case_tol_float", v.case_tol_float),
        "/* init cases: " + "; ".join(v.init_what) + " */\n",
        _array("double", f"{P}_gv_init_case_in", v.init_case_in),
        _array("double", f"{P}_gv_init_case_state", v.init_case_state),
        _array("double", f"{P}_gv_init_case_tol_double", np.hstack([pad, v.init_case_tol_double])),
        _array("double", f"{P}_gv_init_case_tol_float", np.hstack([pad, v.init_case_tol_float])),
        f"\n#endif /* {PU}_GOLDEN_VECTORS_H */\n",
    ]
    return "".join(parts)


def runner_text(prefix: str = "pam") -> str:
    """The text of ``<prefix>_golden_runner.c``."""
    src = resources.files("pamgen.verify").joinpath(RUNNER_TEMPLATE).read_text(encoding="utf-8")
    meas = [f"    y->{s.name} = ({prefix}_real)in[{i}];" for i, s in enumerate(sg.MEAS)]
    ref = [
        f"    r->{s.name} = ({prefix}_real)in[{len(sg.MEAS) + i}];" for i, s in enumerate(sg.REF)
    ]
    names = ", ".join(f'"{c}"' for c in COLUMNS)
    return (
        src.replace("@TO_INPUTS@", "\n".join(meas + ref))
        .replace("@COLUMN_NAMES@", names)
        .replace("@PU@", prefix.upper())
        .replace("@P@", prefix)
    )


README = """\
Golden vectors of the generated controller (written by `pamgen vectors`; do not edit).

  {P}_golden_vectors.h   inputs, expected outputs and tolerances (static const arrays)
  {P}_golden_runner.c    the check, C99, no stdio/file I/O: int {P}_golden_run(putc_fn)

On the host (double, then float):
  cc -std=c99 -O2 -D{PU}_GOLDEN_HOSTED -I GENERATED_DIR -I . {P}_golden_runner.c \\
     GENERATED_DIR/{P}_controller.c GENERATED_DIR/{P}_params.c GENERATED_DIR/{P}_gains.c -lm
  add -D{PU}_USE_FLOAT for single precision.
On a target: compile {P}_golden_runner.c with your firmware flags (without -D{PU}_GOLDEN_HOSTED)
and call {P}_golden_run(your_putc); it returns the number of failed records and prints
"N passed, M failed" as its last line. The arrays take about {kib} KiB of read-only memory.
"""


def write_vectors(v: GoldenVectors, out: Path, prefix: str = "pam") -> list[Path]:
    """Write the header, the runner and a README into ``out``.

    Parameters
    ----------
    v : GoldenVectors
        The vectors.
    out : Path
        Output directory (created).
    prefix : str
        C symbol prefix of the generated code.

    Returns
    -------
    list of Path
        The written files.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n_doubles = sum(
        np.asarray(a).size
        for a in (
            v.steps_in,
            v.steps_out,
            v.case_state,
            v.case_in,
            v.case_out,
            v.case_tol_double,
            v.case_tol_float,
            v.init_case_in,
            v.init_case_state,
        )
    )
    files = {
        f"{prefix}_golden_vectors.h": header_text(v, prefix),
        f"{prefix}_golden_runner.c": runner_text(prefix),
        "README.txt": README.format(P=prefix, PU=prefix.upper(), kib=int(n_doubles * 8 / 1024) + 1),
    }
    written = []
    for name, text in files.items():
        path = out / name
        tmp = path.with_name(f".{name}.tmp")
        tmp.write_text(text, encoding="utf-8", newline="\n")
        tmp.replace(path)
        written.append(path)
    return written


def runner_sources(vdir: Path, generated: Path, prefix: str = "pam") -> list[Path]:
    """The C sources of a runner program: the runner of ``vdir`` and the generated step.

    Parameters
    ----------
    vdir : Path
        Directory written by :func:`write_vectors` (also an include directory).
    generated : Path
        The generated directory (also an include directory).
    prefix : str
        C symbol prefix of the generated code.

    Returns
    -------
    list of Path
        ``<prefix>_golden_runner.c`` and the generated :data:`STEP_SOURCES`.
    """
    return [
        Path(vdir) / f"{prefix}_golden_runner.c",
        *(Path(generated) / f"{prefix}_{s}.c" for s in STEP_SOURCES),
    ]


@dataclass(frozen=True)
class RunnerOutput:
    """What a runner printed: the compiled precision and the closing line's counts."""

    precision: str | None
    passed: int
    failed: int


def parse_runner_output(text: str) -> RunnerOutput | None:
    """Read a runner's output (hosted ``main`` or a target's ``putc``).

    Parameters
    ----------
    text : str
        Everything the runner printed.

    Returns
    -------
    RunnerOutput or None
        ``None`` without a closing line ``N passed, M failed`` (the runner did not finish).
    """
    m = CLOSING_RE.search(text)
    if m is None:
        return None
    prec = PRECISION_RE.search(text)
    return RunnerOutput(prec.group(1) if prec else None, int(m.group(1)), int(m.group(2)))
