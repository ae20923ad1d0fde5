"""Measurement primitives of the target report (``target_report.py``) on the Cortex-M4F.

Object and image sizes (``arm-none-eabi-size``), the raw counts of ``bench.elf`` and the
instructions per call derived from them, and static counts over the disassembly (exact traces:
:mod:`exec_trace`).  :mod:`target_report` combines them and re-exports them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pamgen.firmware_c.tools.fwtools import M4_IMAGES, Function, closure, tool_output

#: controller objects (generated); pam_plant is the simulated rig, not part of the controller
CONTROLLER_OBJS = ("pam_controller", "pam_params", "pam_gains", "pam_traj")
SIM_OBJS = ("pam_plant",)
#: what the step reads besides code: the default instances passed to it
STEP_DATA = ("pam_default_params", "pam_default_gains")
#: library calls whose cost the report breaks out
LIB_CALLS = ("tanhf", "fminf", "fmaxf", "floorf", "sqrtf")


def object_sizes(
    obj_dir: Path, names: tuple[str, ...], generated: str = "generated"
) -> list[dict[str, int | str]]:
    """``arm-none-eabi-size`` (Berkeley: text incl. rodata, data, bss) of generated objects.

    ``generated`` is the generated sources' directory as the build was given it (``GEN``):
    the build puts their objects under the same path inside ``obj_dir``.
    """
    paths = [obj_dir / generated.lstrip("/") / f"{n}.o" for n in names]
    out = tool_output("arm-none-eabi-size", *map(str, paths)).splitlines()[1:]
    rows = []
    for line in out:
        text, data, bss, _dec, _hex, fname = line.split()
        rows.append(
            {"object": Path(fname).stem, "text": int(text), "data": int(data), "bss": int(bss)}
        )
    return rows


def image_size(elf: Path) -> dict[str, int]:
    """text/data/bss of a linked image."""
    line = tool_output("arm-none-eabi-size", str(elf)).splitlines()[1].split()
    return {"text": int(line[0]), "data": int(line[1]), "bss": int(line[2])}


def parse_bench(text: str) -> dict[str, object]:
    """Raw counts of ``bench.elf`` output."""
    lines = text.splitlines()
    head = next(ln for ln in lines if ln.startswith("bench "))
    hdr = {k: int(v) for k, v in (kv.split("=") for kv in head.split()[1:])}
    sizes_line = next(ln for ln in lines if ln.startswith("sizes "))
    sizes = {k: int(v) for k, v in (kv.split("=") for kv in sizes_line.split()[1:])}
    micro = {}
    for ln in lines:
        if ln.startswith("micro "):
            parts = ln.split()
            kv = dict(x.split("=") for x in parts[2:])
            micro[parts[1]] = (int(kv["reps"]), int(kv["counts"]))
    plans = {}
    for ln in lines:
        if ln.startswith("plan ") or ln.startswith("plan_empty "):
            parts = ln.split()
            name = "<empty>" if parts[0] == "plan_empty" else parts[1]
            kv = dict(x.split("=") for x in parts[1 if name == "<empty>" else 2 :])
            plans[name] = (int(kv["reps"]), int(kv["counts"]))
    ticks = np.array([[int(x) for x in ln.split()[1:]] for ln in lines if ln.startswith("tick ")])
    summary = next(ln for ln in lines if ln.startswith("summary "))
    return {
        "hdr": hdr,
        "sizes": sizes,
        "micro": micro,
        "plans": plans,
        "ticks": ticks,
        "summary": summary,
    }


def plan_instructions(bench: dict, body_empty: int) -> dict[str, float]:
    """Instructions per ``pam_traj_replan`` call for each bench case."""
    ipc = bench["hdr"]["instr_per_count"]
    er, ec = bench["plans"]["<empty>"]
    return {
        k: (c - ec * r / er) * ipc / r + body_empty
        for k, (r, c) in bench["plans"].items()
        if k != "<empty>"
    }


def instructions(bench: dict, body_step: int, body_traj: int) -> tuple[np.ndarray, np.ndarray]:
    """Instructions per call of pam_ctrl_step and pam_traj_eval at every sample."""
    h = bench["hdr"]
    reps, ipc, er = h["reps"], h["instr_per_count"], h["empty_reps"]
    t = bench["ticks"]
    step = (t[:, 1] - h["empty_counts"] * reps / er) * ipc / reps + body_step
    traj = (t[:, 2] - h["empty_traj_counts"] * reps / er) * ipc / reps + body_traj
    return step, traj


def lib_call_sites(funcs: dict, names: list[str]) -> dict[str, int]:
    """Static number of direct calls to each library function in ``names``' code."""
    sites = {c: 0 for c in LIB_CALLS}
    for n in names:
        for _, mnem, ops in funcs[n].insns:
            if mnem.startswith("b"):
                for c in LIB_CALLS:
                    if f"<{c}>" in ops:
                        sites[c] += 1
    return sites


def count_mnemonics(funcs: dict, names: list[str], prefixes: tuple[str, ...]) -> int:
    """Static count of instructions starting with any of ``prefixes`` in ``names``."""
    return sum(1 for n in names for _, m, _ in funcs[n].insns if m.startswith(prefixes))


def sizes(
    m4: Path, funcs: dict[str, Function], symbols: dict, gen_dir: str = "generated"
) -> tuple[dict, list[str], list[str]]:
    """Flash figures of the report, the functions the step reaches and the generated ones.

    ``arm-none-eabi-size`` of the controller objects, the closure of ``pam_ctrl_step`` (and
    of init + step + planner) in the linked image with the data it reads, the images' sizes.
    """
    obj = m4 / "obj"
    ctrl_objs = object_sizes(obj, CONTROLLER_OBJS, gen_dir)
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
    flash = {
        "objects": ctrl_objs,
        "objects_total_text_data": sum(r["text"] + r["data"] for r in ctrl_objs),
        "simulation_objects": object_sizes(obj, SIM_OBJS, gen_dir),
        "step_code_generated": fsize(generated),
        "step_code_library": fsize(library),
        "step_tables": dsize(step_tables),
        "step_total": fsize(step_funcs) + dsize(step_tables),
        "step_functions": {n: funcs[n].size for n in step_funcs},
        "step_table_objects": {n: symbols[n][1] for n in step_tables},
        "controller_total": fsize(fw_funcs) + dsize(fw_tables),
        "controller_functions": len(fw_funcs),
        "images": {e: image_size(m4 / f"{e}.elf") for e in M4_IMAGES},
    }
    return flash, step_funcs, generated


def code_figures(
    funcs: dict[str, Function], step_funcs: list[str], generated: list[str], per_call: dict
) -> dict:
    """Static figures of the step's code.

    Library call sites and their cost, VDIV/VSQRT, stack loads/stores, double-precision
    soft-float routines reachable from it.
    """
    sites = lib_call_sites(funcs, generated)
    soft = ("__aeabi_d", "__adddf", "__muldf", "__divdf")
    return {
        "library_call_sites": sites,
        "library_cost": {c: sites[c] * per_call.get(c, 0.0) for c in LIB_CALLS if sites[c]},
        "vdiv_vsqrt_static": count_mnemonics(funcs, step_funcs, ("vdiv", "vsqrt")),
        "vdiv_vsqrt_generated": count_mnemonics(funcs, generated, ("vdiv", "vsqrt")),
        "generated_insns_static": sum(len(funcs[n].insns) for n in generated),
        "generated_sp_loadstore_static": sum(
            1
            for n in generated
            for _, m, o in funcs[n].insns
            if m.startswith(("ldr", "str", "vldr", "vstr")) and "[sp" in o
        ),
        "soft_double_calls": [n for n in step_funcs if n.startswith(soft)],
    }
