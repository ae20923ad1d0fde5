#!/usr/bin/env python3
"""Target cost report of the generated controller on the Cortex-M4F (``make target-report``).

Prints, for the float, hard-FP build of ``firmware_c/embedded.mk``:

* flash and RAM: ``arm-none-eabi-size`` of the controller objects (generated ``.c`` files) and
  the part of the linked image the step needs (the functions reachable from ``pam_ctrl_step``
  plus the tables and default instances it reads);
* worst-case stack of ``pam_ctrl_step`` including callees (``stack_usage.py``: GCC's
  ``-fstack-usage``/``-fcallgraph-info=su`` data, library code from its disassembly);
* executed instructions per step over the ``fig5`` closed loop, measured deterministically
  under QEMU (``-icount shift=0``: 1 instruction = 1 ns, SysTick at 25 MHz = 40 instructions
  per count, each step repeated REPS times from the same state: ``port/cortex_m4/bench.c``),
  validated against an exact count from QEMU's exec trace on the first samples;
* every path of the step (``target_paths.py``, ``port/cortex_m4/paths.c``): normal, first
  sample, re-initialisation, range return, each fault, plausibility rejections (and whatever
  status bits the generated header adds), each forced by injected measurements; per path the
  instructions, the exact count and the cycles of its worst sample (from the executed trace and
  the Cortex-M4's documented cycle counts, ``cycles.py``) and the painted stack; the worst
  case is taken over all of them;
* ``pam_traj_replan`` over 20,648 seeded cases of its documented input domain
  (``target_plan.py``) and its static worst case (``static_path.py``: the longest path of its
  loop-free code, a bound for every input);
* the CPU load at 1 kHz on a 168 MHz Cortex-M4F, and what the step spends its instructions on.

QEMU counts instructions, not cycles (it models no pipeline, wait states or the 14-cycle
VDIV/VSQRT): cycles are priced from the executed trace with the documented cycle counts, as a
range (pipeline refill 1 to 3 cycles, with and without the pairing of neighbouring loads).

Layout: the measurement primitives are in ``target_measure.py``, ``target_paths.py``,
``target_plan.py``, the text rendering in ``target_format.py``; this script combines them and
re-exports the first and the last.

Figures are written as JSON to ``build/firmware/target_report.json`` and
``out/target/report.json`` (or only to ``--json FILE``).

usage: target_report.py [--build build/firmware] [--ticks N] [--json FILE] [--no-trace]
                        [--plan-cases N]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools import stack_usage
from pamgen.firmware_c.tools.exec_trace import trace_profile
from pamgen.firmware_c.tools.fwtools import FW_BUILD, ROOT, read_elf, run_qemu
from pamgen.firmware_c.tools.static_path import longest_path
from pamgen.firmware_c.tools.target_experiments import experiments_report, format_experiments
from pamgen.firmware_c.tools.target_format import format_report
from pamgen.firmware_c.tools.target_measure import (
    CONTROLLER_OBJS,
    LIB_CALLS,
    SIM_OBJS,
    STEP_DATA,
    code_figures,
    count_mnemonics,
    image_size,
    instructions,
    lib_call_sites,
    object_sizes,
    parse_bench,
    plan_instructions,
    sizes,
)
from pamgen.firmware_c.tools.target_paths import measure_paths
from pamgen.firmware_c.tools.target_plan import measure_plans

__all__ = [
    "AIMS",
    "CONTROLLER_OBJS",
    "CPU_HZ",
    "LIB_CALLS",
    "RATE_HZ",
    "SIM_OBJS",
    "STEP_DATA",
    "build_report",
    "count_mnemonics",
    "format_report",
    "image_size",
    "instructions",
    "lib_call_sites",
    "main",
    "object_sizes",
    "parse_bench",
    "trace_profile",
]

#: the report's JSON besides build/firmware/target_report.json (make target-report)
REPORT_JSON = ROOT / "out" / "target" / "report.json"
#: issue 31: the step's median and its maximum on every path, its stack; issue 12: the
#: planner per tick (pam_traj_eval) and per move (pam_traj_replan, worst case over its
#: documented domain); the step's flash
AIMS = {
    "instructions_median": 900,
    "instructions_max": 1000,
    "stack_B": 320,
    "traj_eval": 250,
    "replan": 3000,
    "flash_B": 16 * 1024,
}
CPU_HZ = 168e6
RATE_HZ = 1000.0


def _fig5(elf: Path, funcs: dict, ticks: int | None, trace: bool) -> dict:
    """The fig5 closed loop of bench.elf: instructions per step and per reference, libm."""
    res = run_qemu(elf, ("--ticks", str(ticks)) if ticks else (), timeout=300)
    if res.returncode != 0:
        raise RuntimeError(f"bench failed ({res.returncode}):\n{res.stdout[-3000:]}{res.stderr}")
    bench = parse_bench(res.stdout)
    step, traj = instructions(bench, len(funcs["empty_step"].insns), len(funcs["empty_traj"].insns))
    none_reps, none_counts = bench["micro"]["none"]
    ipc = bench["hdr"]["instr_per_count"]
    per_call = {
        k: (c - none_counts) * ipc / r for k, (r, c) in bench["micro"].items() if k != "none"
    }
    validation = profile = None
    if trace:
        prof = trace_profile(elf, funcs, "pam_ctrl_step", 3)
        validation = {
            "exact": [p["total"] for p in prof],
            "systick": [float(x) for x in step[: len(prof)]],
        }
        profile = prof[0] if prof else None
    return {
        "samples": int(len(step)),
        "reps": bench["hdr"]["reps"],
        "resolution": ipc / bench["hdr"]["reps"],
        "min": float(step.min()),
        "median": float(np.median(step)),
        "max": float(step.max()),
        "traj_min": float(traj.min()),
        "traj_median": float(np.median(traj)),
        "traj_max": float(traj.max()),
        "plan_cases": plan_instructions(bench, len(funcs["empty_replan"].insns)),
        "library_per_call": per_call,
        "validation": validation,
        "profile_sample0": profile,
        "bench_summary": bench["summary"],
        "sizes": bench["sizes"],
    }


def build_report(
    build: Path,
    ticks: int | None,
    trace: bool,
    plan_counts: dict[str, int] | None = None,
    generated: str = "generated",
) -> dict:
    """Measure everything; return the figures (``plan_counts``: fewer planner cases).

    ``generated`` is the generated sources' directory the build was made from (``make``'s
    ``GEN``, relative to the project's root or absolute).
    """
    m4 = build / "m4"
    obj = m4 / "obj"
    elf = m4 / "bench.elf"
    funcs, symbols = read_elf(elf)
    flash, step_funcs, gen_funcs = sizes(m4, funcs, symbols, generated)
    worst = stack_usage.analyse(obj, elf, ["pam_ctrl_step", "pam_fw_compute", "pam_ctrl_init"])
    fig5 = _fig5(elf, funcs, ticks, trace)
    code = code_figures(funcs, step_funcs, gen_funcs, fig5["library_per_call"])
    paths_elf, plans_elf = m4 / "paths.elf", m4 / "plans.elf"
    paths_funcs = read_elf(paths_elf)[0]
    header = ROOT / generated / "pam_controller.h"  # an absolute GEN stays itself
    paths = measure_paths(paths_elf, paths_funcs, header, trace)
    plans_funcs = read_elf(plans_elf)[0]
    plan = measure_plans(plans_elf, plans_funcs, trace, counts=plan_counts)
    plan["static_bound"] = longest_path(plans_funcs["pam_traj_replan"])
    traj_bound = longest_path(paths_funcs["pam_traj_eval"])
    step_max = max(fig5["max"], paths["worst"]["instructions"])
    per_ms = CPU_HZ / RATE_HZ
    load = {"cpu_hz": CPU_HZ, "rate_hz": RATE_HZ, "instr_median": fig5["median"] / per_ms,
            "instr_max": step_max / per_ms}  # fmt: skip
    load["step_plus_traj_instr_max"] = (step_max + traj_bound) / per_ms
    if trace:
        wc = paths["worst_cycles"]
        load["cycles_worst_low"] = wc["min"] / per_ms
        load["cycles_worst_high"] = wc["max"] / per_ms
    return {
        "flash": flash,
        "ram": {
            "controller_static_data_bss": sum(r["data"] + r["bss"] for r in flash["objects"]),
            "sizes": fig5.pop("sizes"),
        },
        "stack": {
            r: {"total": w.total, "path": w.path, "unknown": w.unknown, "unbounded": w.unbounded}
            for r, w in worst.items()
        },
        "stack_painted": {
            "pam_ctrl_step": paths["stack_painted_max"],
            "per_path": {p["path"]: p["stack_painted_max"] for p in paths["paths"]},
        },
        "instructions": {
            **fig5,
            **code,
            "traj_static_bound": traj_bound,
            "every_path_max": step_max,
        },  # fmt: skip
        "paths": paths,
        "replan": plan,
        "load": load,
        "experiments": experiments_report(build),  # make experiments-m4
        "aims": AIMS,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=FW_BUILD)
    ap.add_argument(
        "--generated", default="generated", help="the generated sources the build used (GEN)"
    )
    ap.add_argument("--ticks", type=int, default=None, help="measure the first N samples only")
    ap.add_argument("--json", type=Path, default=None, help="write the JSON to FILE only")
    ap.add_argument("--no-trace", action="store_true", help="skip the exec traces (no cycles)")
    ap.add_argument(
        "--plan-cases",
        type=int,
        default=None,
        help="draw N planner cases per class instead of model.traj_domain's default (a check)",
    )
    a = ap.parse_args(argv)
    counts = dict.fromkeys(("uniform", "log", "rig"), a.plan_cases) if a.plan_cases else None
    rep = build_report(a.build, a.ticks, not a.no_trace, counts, a.generated)
    print(format_report(rep))
    print(format_experiments(rep["experiments"]))
    text = json.dumps(rep, indent=1, default=str) + "\n"
    outs = [a.json] if a.json else [a.build / "target_report.json", REPORT_JSON]
    for out in outs:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    print(f"\n(figures written to {', '.join(str(o) for o in outs)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
