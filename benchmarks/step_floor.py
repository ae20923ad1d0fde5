"""The floor of the lean law on the Cortex-M4F, from an operation count of the printed step.

``python -m benchmarks.step_floor [--generated DIR]`` reads the generated
``<prefix>_controller.c`` (``pam_kernel_valve_flow``, ``pam_kernel_ctrl_update`` and
``pam_kernel_ctrl_output``, the law; ``pam_kernel_ref_governor``, the reference governor the
step runs before the law, apart: the
printer writes one operation per statement) and counts, for the code that runs every sample
and for the rest (the guarded ``if`` blocks of the rare paths) apart:

* the operations by kind, and the distinct values read from memory (parameters, gains and
  derived constants, state, measurement, reference) and the values stored;
* a *floor* in instructions: each operation at the fewest Cortex-M4F (FPv4-SP, Thumb-2)
  instructions that can compute it, whatever the compiler does:

  ========================  ====  ==========================================================
  kind                      min   why
  ========================  ====  ==========================================================
  ``+ - * /``, neg, fabs    1     ``VADD`` ... ``VDIV``, ``VNEG``, ``VABS``; a ``*`` whose
                                  only use is one ``+``/``-`` fuses into ``VFMA``/``VMLA``: 0
  ``sqrt``                  1     ``VSQRT``
  comparison (a flag)       2     ``VCMP`` and ``VMRS``: the FPU's flags reach the core's
                                  condition flags only through ``VMRS``
  ``fmin``/``fmax``         3     a comparison and a conditional ``VMOV`` (FPv4 has no
                                  ``VMINNM``/``VMAXNM``; an ``IT`` may cover four moves: 0)
  select                    1     one conditional ``VMOV`` (the flag is there already)
  ``&&``, ``||``, ``!``     0     they can fold into the condition codes of later moves
  status bit / its ``|``    1/0   ``f ? 2^k : 0`` is one ``ORR`` of the flag shifted by k,
                                  which is also the ``|`` (codegen/printer_bits)
  read of a value           1     ``VLDR`` (``VLDM`` may load consecutive fields in one
                                  instruction: the floor counts each distinct value once)
  store                     1     ``VSTR``
  ========================  ====  ==========================================================

  plus the hand-written runtime per sample (``pam_ctrl_step``'s mode tests, status words and
  the command kept for the next sample) at the same rule, :data:`RUNTIME_FLOOR`:
  ``pam_ctrl_step`` inlines the kernels (PAM_FLATTEN), so no call is counted (the update's
  effective voltage reaches the output by value), and the governor and the law count as one
  function (a value both read is read once).

A statement runs *every sample* when it ran in at least half of the fig5 run's samples: the
host firmware's fig5 loop (``firmware_c/app/fig5_main.c``, float) is compiled with gcov's
counters and run, and each line's count is taken against its function's calls.  A block's
syntax does not tell: ``if (c)`` may guard a fault path, ``if (!c)`` the normal one.

The floor is what this law costs at the least; the measured count (``make target-report``)
adds the compiler's spills, the logic's branches and the ``IT`` blocks.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: fewest instructions per operation kind (module docstring)
MIN_INSTRUCTIONS = {
    "add": 1,
    "mul": 1,
    "div": 1,
    "neg": 1,
    "fabs": 1,
    "sqrt": 1,
    "compare": 2,
    "minmax": 3,
    "select": 1,
    "logic": 0,
    "convert": 1,
    "bits": 1,
    "bitor": 0,
    "other": 1,
    "move": 0,
}
#: the hand-written runtime of a tracking sample (codegen/runtime/controller_runtime.c, the
#: kernels inlined into it: PAM_FLATTEN) at the same rule, by its statements: the mode's read
#: and its two tests; the status words (the kernels' two real statuses converted, or-ed,
#: SAFE_STOP tested and REF_LIMITED cleared, converted for ctrl_output and back); the
#: set-point voltage stored into the state; the test of the governor's idle flag (a
#: comparison: where it holds, the caller's sample is the governed one, its values the law's
#: reads of it, and the governor's status a constant 0; elsewhere the test of its flag at rest
#: follows, off the usual sample).  The update's effective voltage ``e_V`` is handed to
#: ctrl_output by value (its store is counted with the update's)
RUNTIME_FLOOR = {
    "mode": 1 + 2 * 2,
    "status": 2 + 1 + 2 + 2,
    "u_cmd": 1,
    "governor_idle": 2,
}
RUNTIME_INSTRUCTIONS = sum(RUNTIME_FLOOR.values())
#: the law's kernels: the valve's flow at the measured pressure (which the governor reads too),
#: the update and the output
KERNELS = ("kernel_valve_flow", "kernel_ctrl_update", "kernel_ctrl_output")
#: the reference governor's kernels, which pam_ctrl_step runs before the law every sample: its
#: test of being idle, else its test at rest, then its outputs at rest or its step; the whole
#: step counts them with the law as one function (PAM_FLATTEN inlines them into pam_ctrl_step:
#: a value both read is read once)
GOVERNOR_KERNELS = (
    "kernel_ref_governor_idle",
    "kernel_ref_governor_rest",
    "kernel_ref_governor_at_rest",
    "kernel_ref_governor",
)

#: the most single-precision registers one VLDM/VSTM moves (FPv4-SP: s0-s31)
BLOCK_MOVE_MAX = 32

_READ = re.compile(r"\b(?:prm|gains|state|meas|ref)->\w+(?:\[\d+\])?")
_STMT = re.compile(r"^\s*(?:const\s+)?(?:\w+\s+){0,2}(\**[\w>\-\[\].]+)\s*=\s*(.+);$")
_NAME = re.compile(r"\bw\d+\b|\b[a-z][a-z0-9_]*_(?:m|N|Pa|V|s|m2|m3|kg_per_s|Pa_per_s)\b")


@dataclass
class Part:
    """Counts of one part of the step (every sample, or the guarded blocks)."""

    ops: Counter = field(default_factory=Counter)
    reads: set = field(default_factory=set)
    stores: int = 0
    fused: int = 0
    #: stores per base (``state_next``, ``out``, ``status`` ...)
    stored: Counter = field(default_factory=Counter)

    def op_floor(self) -> int:
        """Fewest instructions of the operations alone (no memory access)."""
        return sum(MIN_INSTRUCTIONS[k] * n for k, n in self.ops.items()) - self.fused

    def floor(self) -> int:
        """Fewest instructions (module docstring)."""
        return self.op_floor() + len(self.reads) + self.stores

    def memory_ideal_floor(self) -> int:
        """The floor with every read and store of a base grouped into ``VLDM``/``VSTM``.

        One instruction moves at most :data:`BLOCK_MOVE_MAX` consecutive single-precision
        registers: per base pointer (``prm``, ``gains``, ``state`` ...) the distinct values
        read, and the values stored, cost at least ``ceil(n / 32)`` instructions whatever the
        layout of the fields and whatever the register pressure.  A lower bound of the floor.
        """
        bases = Counter(r.split("->")[0] for r in self.reads)
        moves = sum(-(-n // BLOCK_MOVE_MAX) for n in (*bases.values(), *self.stored.values()))
        return self.op_floor() + moves


def _kind(expr: str) -> str:
    e = expr.strip()
    for macro, kind in (
        ("FMIN(", "minmax"),
        ("FMAX(", "minmax"),
        ("SELECT", "select"),
        ("AND(", "logic"),
        ("OR(", "logic"),
        ("FABS(", "fabs"),
        ("SQRT(", "sqrt"),
        ("FLOOR(", "convert"),
    ):
        if re.match(rf"^\w+_{re.escape(macro)}", e):
            return kind
    if e.startswith("!"):
        return "logic"
    if re.fullmatch(r"\w+ \? \d+u : 0u", e):
        return "bits"
    if re.fullmatch(r"\w+ \| \w+", e):
        return "bitor"
    if re.search(r"\s(<=|<|==|!=|>=|>)\s", e):
        return "compare"
    if e.startswith("(") and ")" in e and re.match(r"^\((?:int|\w+_real)\)", e):
        return "convert"
    for op, kind in ((" / ", "div"), (" * ", "mul"), (" + ", "add"), (" - ", "add")):
        if op in e:
            return kind
    if e.startswith("-"):
        return "neg"
    return "move"


def _body(text: str, name: str) -> tuple[int, list[str]]:
    """The body of ``*_name`` and the 1-based line number of its opening brace."""
    start = re.search(rf"^void \w+_{name}\(", text, re.M)
    if start is None:
        raise ValueError(f"no function *_{name} in the generated controller")
    first = text.count("\n", 0, start.start())  # 0-based line of the signature
    lines = text[start.start() :].splitlines()
    open_at = next(i for i, ln in enumerate(lines) if ln == "{")
    close_at = next(i for i, ln in enumerate(lines) if ln == "}" and i > open_at)
    return first + open_at + 1, lines[open_at + 1 : close_at]


#: the host firmware's sources around the generated C (the fig5 demo loop): embedded.mk's
#: ``HOST_SRC`` less the generated files.  Built here, not with ``codegen.cbuild.compile_c``:
#: its object cache would keep the ``.gcda`` counters of every earlier run beside the shared
#: objects, and gcov would add them up
_FIG5_SOURCES = ("app/loop.c", "hal/hal_sim.c", "app/fig5_main.c", "port/posix/timebase.c")


def line_runs(generated: Path) -> dict[int, int]:
    """How often each line of the generated controller ran over the host fig5 loop (gcov).

    Compiles the host firmware (float, ``-O0 --coverage``: one line, one statement) with
    ``generated``'s C, runs its fig5 loop free-running and reads gcov's counts of
    ``<prefix>_controller.c``: ``{line (1-based): executions}``, executable lines only.
    """
    cc, gcov = shutil.which("gcc"), shutil.which("gcov")
    if cc is None or gcov is None:
        raise RuntimeError("step_floor needs gcc and gcov (the host firmware's line counts)")
    fw = ROOT / "firmware_c"
    gen = Path(generated).resolve()
    src = next(gen.glob("*_controller.c"))
    with tempfile.TemporaryDirectory(prefix="step_floor_") as tmp:
        exe = Path(tmp) / "pamfw"
        cmd = [cc, "-std=c99", "-O0", "--coverage", "-DPAM_USE_FLOAT", f"-I{gen}"]
        cmd += [f"-I{fw / 'app'}", f"-I{fw / 'hal'}", *(str(fw / f) for f in _FIG5_SOURCES)]
        cmd += [*(str(p) for p in sorted(gen.glob("*.c"))), "-o", str(exe), "-lm"]
        subprocess.run(cmd, cwd=tmp, check=True, capture_output=True)
        subprocess.run([str(exe), "--free-run"], cwd=tmp, check=True, capture_output=True)
        note = next(Path(tmp).glob(f"*{src.stem}.gcno"))
        subprocess.run(
            [gcov, "-o", str(note.parent), str(note)], cwd=tmp, check=True, capture_output=True
        )
        report_text = (Path(tmp) / f"{src.name}.gcov").read_text()
    runs: dict[int, int] = {}
    for ln in report_text.splitlines():
        m = re.match(r"^\s*([0-9#=]+)\*?:\s*(\d+):", ln)
        if m:
            count = m.group(1)
            runs[int(m.group(2))] = int(count) if count.isdigit() else 0
    return runs


def count(
    text: str, kernels: tuple[str, ...] = KERNELS, runs: dict[int, int] | None = None
) -> tuple[Part, Part]:
    """Every-sample and guarded counts of ``kernels`` in a generated ``_controller.c``.

    With ``runs`` (:func:`line_runs`) a statement counts every sample when it ran in at least
    half of the samples (the most calls of any of ``kernels``: pam_ctrl_step runs the
    governor's step only off rest, its at-rest outputs only at rest); without, when it is
    outside every ``if`` block.
    """
    every, guarded = Part(), Part()
    bodies = {name: _body(text, name) for name in kernels}
    # the calls: the most any line of a body ran (the kernels have no loops)
    calls = (
        max(
            (
                runs.get(opening + i + 1, 0)
                for opening, body in bodies.values()
                for i in range(len(body))
            ),
            default=0,
        )
        if runs
        else 0
    )
    for name in kernels:
        opening, body = bodies[name]
        depth = 0
        stmts: list[tuple[Part, str, str, str]] = []
        for i, ln in enumerate(body):
            line_no = opening + i + 1
            s = ln.strip()
            if s.startswith("if (") and s.endswith("{"):
                depth += 1
                continue  # the branch on a flag computed before: counted 0
            if s == "}":
                depth -= 1
                continue
            m = _STMT.match(s)
            if not m:
                continue
            if runs is None:
                part = every if depth == 0 else guarded
            else:
                part = every if 2 * runs.get(line_no, 0) >= calls > 0 else guarded
            lhs, expr = m.group(1), m.group(2)
            kind = _kind(expr)
            if s.startswith(("const ", "pam_real ", "bool ")) and " = " in s:
                declared = s.split("=")[0].split()[-1]
                if (
                    not s.startswith("const")
                    and kind == "move"
                    and re.fullmatch(r"\w+_R\(0\.0\)|false", expr)
                ):
                    continue  # a guarded block's variable, declared before it
            else:
                declared = lhs
            if lhs.startswith("valve_flow"):
                continue  # handed from one inlined kernel to the next in a register
            part.reads |= set(_READ.findall(expr))
            if "->" in lhs or lhs.startswith("*"):  # state_next->..., out->..., *e_V ...
                part.stores += 1
                part.stored[re.split(r"->|\[", lhs.lstrip("*"))[0]] += 1
                if kind != "move":
                    part.ops[kind] += 1
            else:
                part.ops[kind] += 1
            stmts.append((part, declared, kind, expr))
        # a product read once, by a sum: fused into a multiply-add
        uses: Counter = Counter()
        for _, _, _, expr in stmts:
            uses.update(_NAME.findall(expr))
        users = {}
        for _, _, kind, expr in stmts:
            for n in _NAME.findall(expr):
                users.setdefault(n, []).append(kind)
        for part, declared, kind, _ in stmts:
            if kind == "mul" and uses[declared] == 1 and users[declared] == ["add"]:
                part.fused += 1
    return every, guarded


def report(generated: Path) -> dict:
    """The counts and floors of the generated step (``main`` prints them)."""
    text = next(generated.glob("*_controller.c")).read_text()
    runs = line_runs(generated)
    every, guarded = count(text, runs=runs)
    gov, gov_guarded = count(text, GOVERNOR_KERNELS, runs)
    step, _ = count(text, (*GOVERNOR_KERNELS, *KERNELS), runs)
    return {
        "every_sample": {
            "ops": dict(every.ops),
            "reads": len(every.reads),
            "stores": every.stores,
            "fused": every.fused,
            "floor": every.floor(),
        },
        "guarded": {
            "ops": dict(guarded.ops),
            "reads": len(guarded.reads - every.reads),
            "stores": guarded.stores,
            "floor": guarded.floor(),
        },
        "runtime": RUNTIME_INSTRUCTIONS,
        "floor_every_sample": every.floor() + RUNTIME_INSTRUCTIONS,
        "guarded_ops_total": sum(guarded.ops.values()),
        "governor": {
            "ops": sum(n for k, n in gov.ops.items() if k != "move"),
            "reads": len(gov.reads),
            "floor": gov.floor(),
            "guarded_ops": sum(gov_guarded.ops.values()),
        },
        "floor_step": step.floor() + RUNTIME_INSTRUCTIONS,
        "shared_reads": len(every.reads & gov.reads),
        "memory_ideal": {
            "law": every.memory_ideal_floor() + RUNTIME_INSTRUCTIONS,
            "governor": gov.memory_ideal_floor(),
            "step": step.memory_ideal_floor() + RUNTIME_INSTRUCTIONS,
            "governor_tracker": gov_guarded.memory_ideal_floor(),
            "guarded": guarded.memory_ideal_floor(),
        },
        "rows": _rows(every),
    }


def _rows(every: Part) -> dict[str, dict[str, int]]:
    """docs/embedded.md's table: per row the operations and their fewest instructions."""
    ops = Counter(every.ops)

    def row(*kinds: str) -> dict[str, int]:
        n = sum(ops[k] for k in kinds)
        return {"ops": n, "floor": sum(ops[k] * MIN_INSTRUCTIONS[k] for k in kinds)}

    mul = row("mul")
    return {
        "add": row("add"),
        "mul": {"ops": mul["ops"], "fused": every.fused, "floor": mul["floor"] - every.fused},
        "compare": row("compare"),
        "minmax": row("minmax"),
        "select": row("select"),
        "fabs_neg": row("fabs", "neg"),
        "div_sqrt": {**row("div", "sqrt"), "div": ops["div"], "sqrt": ops["sqrt"]},
        "logic": row("logic"),
        "reads": {"ops": len(every.reads), "floor": len(every.reads)},
        "stores": {"ops": every.stores, "floor": every.stores},
        "other": row("convert", "bits", "bitor", "other"),
    }


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generated", type=Path, default=ROOT / "generated")
    ap.add_argument("--json", type=Path, help="also write the counts to this JSON file")
    args = ap.parse_args()
    r = report(args.generated)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=1, sort_keys=True) + "\n")
    e = r["every_sample"]
    print("| kind | every sample | min instructions | floor |")
    print("|---|---|---|---|")
    for k in sorted(e["ops"], key=lambda k: -e["ops"][k]):
        n = e["ops"][k]
        print(f"| {k} | {n} | {MIN_INSTRUCTIONS[k]} | {n * MIN_INSTRUCTIONS[k]} |")
    print(f"| products fused into a multiply-add | {e['fused']} | -1 | {-e['fused']} |")
    print(f"| distinct values read | {e['reads']} | 1 | {e['reads']} |")
    print(f"| values stored | {e['stores']} | 1 | {e['stores']} |")
    print(f"| runtime (pam_ctrl_step; its statements) | | | {r['runtime']} |")
    print(f"| **floor, every sample** | | | **{r['floor_every_sample']}** |")
    v = r["governor"]
    print(
        f"| reference governor's kernel: {v['ops']} operations, {v['reads']} values read | | | "
        f"{v['floor']} |"
    )
    print(
        f"| **floor of the whole step** (one function: {r['shared_reads']} values read by both "
        f"read once) | | | **{r['floor_step']}** |"
    )
    m = r["memory_ideal"]
    print(
        f"\nwith every read and store grouped into VLDM/VSTM of up to {BLOCK_MOVE_MAX} values: "
        f"law {m['law']}, governor {m['governor']}, whole step {m['step']} every sample; the "
        f"governor's tracker adds {m['governor_tracker']} while it acts, the law's guarded "
        f"blocks {m['guarded']} on their paths"
    )
    g = r["guarded"]
    print(
        f"\nthe rest (rare paths, not every sample): {sum(g['ops'].values())} operations, "
        f"{g['reads']} more values read, {g['stores']} stores: floor {g['floor']}"
    )


if __name__ == "__main__":
    main()
