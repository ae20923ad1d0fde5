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
* the CPU load at 1 kHz on a 168 MHz Cortex-M4F, and what the step spends its instructions on.

QEMU counts instructions, not cycles (it models no pipeline, wait states or the 14-cycle
VDIV/VSQRT): the load is given for 1 cycle per instruction plus 13 extra cycles per
VDIV/VSQRT, and for a conservative 2 cycles per instruction.

Layout: the measurement primitives are in ``target_measure.py``, the text rendering in
``target_format.py``; this script combines them and re-exports both.

Figures are written as JSON to ``build/firmware/target_report.json`` and
``out/target/report.json`` (or only to ``--json FILE``).

usage: target_report.py [--build build/firmware] [--ticks N] [--json FILE] [--no-trace]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools import stack_usage
from pamgen.firmware_c.tools.fwtools import (
    FW_BUILD,
    M4_IMAGES,
    ROOT,
    closure,
    read_elf,
    run_qemu,
)
from pamgen.firmware_c.tools.target_format import format_report
from pamgen.firmware_c.tools.target_measure import (
    CONTROLLER_OBJS,
    LIB_CALLS,
    SIM_OBJS,
    STEP_DATA,
    count_mnemonics,
    image_size,
    instructions,
    lib_call_sites,
    object_sizes,
    parse_bench,
    path_instructions,
    plan_instructions,
    trace_profile,
)

__all__ = [
    "AIM_FLASH_B",
    "AIM_INSTR",
    "AIM_INSTR_MAX",
    "AIM_INSTR_MEDIAN",
    "AIM_STACK_B",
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
#: aim of issue 6 (the step's maximum), and issue 14's aims for its median and maximum
AIM_INSTR = 1000
AIM_INSTR_MEDIAN = 500
AIM_INSTR_MAX = 600
#: aims of issue 12: per pam_traj_eval (every tick) and per pam_traj_replan (per move)
AIM_TRAJ_INSTR = 250
AIM_PLAN_INSTR = 3000
AIM_STACK_B = 256
AIM_FLASH_B = 16 * 1024
CPU_HZ = 168e6
RATE_HZ = 1000.0


def build_report(build: Path, ticks: int | None, trace: bool) -> dict:
    """Measure everything; return the figures."""
    m4 = build / "m4"
    obj = m4 / "obj"
    elf = m4 / "bench.elf"
    funcs, symbols = read_elf(elf)

    ctrl_objs = object_sizes(obj, CONTROLLER_OBJS)
    sim_objs = object_sizes(obj, SIM_OBJS)
    step_funcs, step_data = closure(funcs, symbols, ("pam_ctrl_step",))
    fw_funcs, fw_data = closure(
        funcs, symbols, ("pam_ctrl_step", "pam_ctrl_init", "pam_traj_eval", "pam_traj_plan")
    )

    def fsize(names: list[str]) -> int:
        return sum(funcs[n].size for n in names)

    def dsize(names: list[str]) -> int:
        return sum(symbols[n][1] for n in names)

    step_tables = sorted(set(step_data) | set(STEP_DATA))
    fw_tables = sorted(set(fw_data) | set(STEP_DATA))
    generated = [n for n in step_funcs if n.startswith("pam_")]
    library = [n for n in step_funcs if not n.startswith("pam_")]

    worst = stack_usage.analyse(obj, elf, ["pam_ctrl_step", "pam_fw_compute", "pam_ctrl_init"])

    args = ("--ticks", str(ticks)) if ticks else ()
    res = run_qemu(elf, args, timeout=300)
    if res.returncode != 0:
        raise RuntimeError(f"bench failed ({res.returncode}):\n{res.stdout[-3000:]}{res.stderr}")
    bench = parse_bench(res.stdout)
    body_step = len(funcs["empty_step"].insns)
    body_traj = len(funcs["empty_traj"].insns)
    step, traj = instructions(bench, body_step, body_traj)
    plan_cost = plan_instructions(bench, len(funcs["empty_replan"].insns))
    path_cost = path_instructions(bench, body_step)
    reps = bench["hdr"]["reps"]
    resolution = bench["hdr"]["instr_per_count"] / reps

    none_reps, none_counts = bench["micro"]["none"]
    ipc = bench["hdr"]["instr_per_count"]
    per_call = {
        k: (c - none_counts) * ipc / r for k, (r, c) in bench["micro"].items() if k != "none"
    }
    sites = lib_call_sites(funcs, generated)
    lib_cost = {c: sites[c] * per_call.get(c, 0.0) for c in LIB_CALLS if sites[c]}

    gen_insns = sum(len(funcs[n].insns) for n in generated)
    gen_sp = sum(
        1
        for n in generated
        for _, m, o in funcs[n].insns
        if m.startswith(("ldr", "str", "vldr", "vstr")) and "[sp" in o
    )
    ndiv = count_mnemonics(funcs, step_funcs, ("vdiv", "vsqrt"))
    ndiv_gen = count_mnemonics(funcs, generated, ("vdiv", "vsqrt"))
    soft_double = [
        n
        for n in step_funcs
        if n.startswith("__aeabi_d")
        or n.startswith("__adddf")
        or n.startswith("__muldf")
        or n.startswith("__divdf")
    ]
    cycles_per_ms = CPU_HZ / RATE_HZ

    validation = None
    profile = None
    if trace:
        prof = trace_profile(elf, funcs, "pam_ctrl_step", 3)
        validation = {
            "exact": [p["total"] for p in prof],
            "systick": [float(x) for x in step[: len(prof)]],
        }
        profile = prof[0] if prof else None

    med = float(np.median(step))
    mx = float(step.max())
    return {
        "flash": {
            "objects": ctrl_objs,
            "objects_total_text_data": sum(r["text"] + r["data"] for r in ctrl_objs),
            "simulation_objects": sim_objs,
            "step_code_generated": fsize(generated),
            "step_code_library": fsize(library),
            "step_tables": dsize(step_tables),
            "step_total": fsize(step_funcs) + dsize(step_tables),
            "step_functions": {n: funcs[n].size for n in step_funcs},
            "step_table_objects": {n: symbols[n][1] for n in step_tables},
            "controller_total": fsize(fw_funcs) + dsize(fw_tables),
            "controller_functions": len(fw_funcs),
            "images": {e: image_size(m4 / f"{e}.elf") for e in M4_IMAGES},
        },
        "ram": {
            "controller_static_data_bss": sum(r["data"] + r["bss"] for r in ctrl_objs),
            "sizes": bench["sizes"],
        },
        "stack": {
            r: {"total": w.total, "path": w.path, "unknown": w.unknown, "unbounded": w.unbounded}
            for r, w in worst.items()
        },
        "instructions": {
            "samples": int(len(step)),
            "reps": reps,
            "resolution": resolution,
            "min": float(step.min()),
            "median": med,
            "max": mx,
            "traj_min": float(traj.min()),
            "traj_median": float(np.median(traj)),
            "traj_max": float(traj.max()),
            "plan_cases": plan_cost,
            "plan_max": max(plan_cost.values()),
            "paths": path_cost,
            "library_per_call": per_call,
            "library_call_sites": sites,
            "library_cost": lib_cost,
            "vdiv_vsqrt_static": ndiv,
            "vdiv_vsqrt_generated": ndiv_gen,
            "generated_insns_static": gen_insns,
            "generated_sp_loadstore_static": gen_sp,
            "soft_double_calls": soft_double,
            "validation": validation,
            "profile_sample0": profile,
            "bench_summary": bench["summary"],
        },
        "load": {
            "cpu_hz": CPU_HZ,
            "rate_hz": RATE_HZ,
            "cpi1_median": med / cycles_per_ms,
            "cpi1_max": mx / cycles_per_ms,
            "cpi1_div_max": (mx + 13 * ndiv) / cycles_per_ms,
            "cpi2_max": 2 * mx / cycles_per_ms,
            "step_plus_traj_cpi1_max": (mx + float(traj.max())) / cycles_per_ms,
        },
        "aims": {
            "instructions": AIM_INSTR,
            "instructions_median": AIM_INSTR_MEDIAN,
            "instructions_max": AIM_INSTR_MAX,
            "stack_B": AIM_STACK_B,
            "flash_B": AIM_FLASH_B,
        },
    }


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=FW_BUILD)
    ap.add_argument("--ticks", type=int, default=None, help="measure the first N samples only")
    ap.add_argument("--json", type=Path, default=None, help="write the JSON to FILE only")
    ap.add_argument("--no-trace", action="store_true", help="skip the exec-trace validation")
    a = ap.parse_args(argv)
    rep = build_report(a.build, a.ticks, not a.no_trace)
    print(format_report(rep))
    text = json.dumps(rep, indent=1, default=str) + "\n"
    outs = [a.json] if a.json else [a.build / "target_report.json", REPORT_JSON]
    for out in outs:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    print(f"\n(figures written to {', '.join(str(o) for o in outs)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
