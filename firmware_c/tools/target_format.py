"""Text rendering of the target report's figures (``target_report.py``).

:func:`format_report` turns the dictionary of :func:`target_report.build_report` into the
printed report; :mod:`target_report` re-exports it.
"""

from __future__ import annotations


def _ok(value: float, aim: float) -> str:
    return "meets aim" if value <= aim else "MISSES aim"


def format_report(r: dict) -> str:
    """Human-readable report."""
    f, ram, st, ins, ld, aims = (
        r[k] for k in ("flash", "ram", "stack", "instructions", "load", "aims")
    )
    out = [
        "pamgen target report: Cortex-M4F (mps2-an386 under QEMU), float, -O2, "
        "-mfpu=fpv4-sp-d16 -mfloat-abi=hard",
        "",
    ]
    out.append("Flash / RAM (arm-none-eabi-size of the generated controller objects)")
    out.append(f"  {'object':<16}{'text':>8}{'data':>8}{'bss':>8}")
    for row in f["objects"] + f["simulation_objects"]:
        tag = "   (simulated rig, not controller)" if row in f["simulation_objects"] else ""
        out.append(f"  {row['object']:<16}{row['text']:>8}{row['data']:>8}{row['bss']:>8}{tag}")
    out.append(
        f"  controller objects text+data: {f['objects_total_text_data']} B "
        "(every exported function, incl. pam_gains_compute and the SIL kernels)"
    )
    out.append(
        f"  linked, needed by pam_ctrl_step: {f['step_total']} B = generated code "
        f"{f['step_code_generated']} B + library code {f['step_code_library']} B + "
        f"tables/instances {f['step_tables']} B  [{_ok(f['step_total'], aims['flash_B'])}"
        f" <= {aims['flash_B'] // 1024} KiB]"
    )
    out.append("    tables: " + ", ".join(f"{k} {v} B" for k, v in f["step_table_objects"].items()))
    out.append(
        "    library: "
        + ", ".join(
            f"{k} {v} B" for k, v in f["step_functions"].items() if not k.startswith("pam_")
        )
    )
    out.append(
        f"  linked, init + step + planner: {f['controller_total']} B "
        f"({f['controller_functions']} functions)"
    )
    out.append(
        "  images: "
        + ", ".join(
            f"{k} text {v['text']} data {v['data']} bss {v['bss']}" for k, v in f["images"].items()
        )
    )
    s = ram["sizes"]
    out.append(
        f"  RAM: controller static data+bss {ram['controller_static_data_bss']} B "
        f"(all const, in flash); caller-owned state {s['state']} B (persistent), "
        f"meas {s['meas']} + ref {s['ref']} + out {s['out']} B per call; firmware "
        f"pam_fw_t {s['fw']} B"
    )
    out.append("")
    out.append(
        "Worst-case stack including callees (-fstack-usage, -fcallgraph-info=su; "
        "library frames from disassembly)"
    )
    for root, w in st.items():
        tag = (
            f"  [{_ok(w['total'], aims['stack_B'])} <= {aims['stack_B']} B]"
            if root == "pam_ctrl_step"
            else ""
        )
        flags = " UNBOUNDED" if w["unbounded"] else ""
        flags += f" unknown: {w['unknown']}" if w["unknown"] else ""
        out.append(f"  {root}: {w['total']} B{flags}{tag}")
        out.append("    " + " -> ".join(f"{n} {b}" for n, b, _ in w["path"]))
    out.append("  (in the SysTick interrupt add the exception frame with FP context: 104 B)")
    out.append("")
    out.append(
        f"Executed instructions per pam_ctrl_step, fig5 closed loop ({ins['samples']} "
        f"samples, QEMU -icount shift=0, {ins['reps']} repetitions per sample, "
        f"resolution {ins['resolution']:.1f} instruction)"
    )
    out.append(
        f"  min {ins['min']:.0f}  median {ins['median']:.0f}  max {ins['max']:.0f}  "
        f"[{_ok(ins['max'], aims['instructions'])} <= {aims['instructions']} (issue 6); "
        f"issue 14: median {_ok(ins['median'], aims['instructions_median'])} <= "
        f"{aims['instructions_median']}, max {_ok(ins['max'], aims['instructions_max'])} <= "
        f"{aims['instructions_max']}; the law's floor: docs/embedded.md]"
    )
    out.append(
        f"  pam_traj_eval (planner, once per tick): min {ins['traj_min']:.0f}  median "
        f"{ins['traj_median']:.0f}  max {ins['traj_max']:.0f} (aim <= 250)\n"
        f"  pam_traj_replan (per move or re-target), worst of its bench cases: "
        f"{ins['plan_max']:.0f} (aim <= 3000; "
        + ", ".join(f"{k} {v:.0f}" for k, v in ins["plan_cases"].items())
        + ")"
    )
    if ins.get("paths"):
        out.append(
            "  pam_ctrl_step per path (from fig5's sample 1500, one thing changed; "
            "bench.c measure_paths): " + ", ".join(f"{k} {v:.0f}" for k, v in ins["paths"].items())
        )
    v = ins["validation"]
    if v:
        out.append(
            "  validation, exact count from QEMU exec trace (first samples): "
            + ", ".join(
                f"{e} (SysTick method {s:.1f})"
                for e, s in zip(v["exact"], v["systick"], strict=False)
            )
        )
    prof = ins.get("profile_sample0")
    if prof:
        out.append(
            "  where the instructions go (exact, exec trace of sample 0: instructions "
            "executed in each function, calls):"
        )
        lib = 0
        for name, n in sorted(prof["by_function"].items(), key=lambda kv: -kv[1]):
            calls = prof["entries"].get(name, 0)
            out.append(f"    {name:<26}{n:>6}  ({calls} call{'s' if calls != 1 else ''})")
            if not name.startswith("pam_"):
                lib += n
        out.append(
            f"    library (newlib libm) total {lib} of {prof['total']} "
            f"({100 * lib / prof['total']:.0f} %)"
        )
    out.append(
        "  measured cost per call incl. call overhead: "
        + ", ".join(f"{k} {v:.0f}" for k, v in ins["library_per_call"].items())
    )
    out.append(
        f"  generated step code: {ins['generated_insns_static']} instructions, of which "
        f"{ins['generated_sp_loadstore_static']} are stack loads/stores (register spills "
        "and stack arguments)"
    )
    out.append(
        f"  VDIV/VSQRT in the step's code: {ins['vdiv_vsqrt_static']} "
        f"({ins['vdiv_vsqrt_generated']} in generated code); double-precision "
        f"soft-float calls: {ins['soft_double_calls'] or 'none'}"
    )
    out.append("")
    out.append(
        f"CPU load at {ld['rate_hz']:.0f} Hz on a {ld['cpu_hz'] / 1e6:.0f} MHz "
        "Cortex-M4F (QEMU counts instructions, not cycles)"
    )
    out.append(
        f"  1 cycle/instruction: median {100 * ld['cpi1_median']:.2f} %, "
        f"max {100 * ld['cpi1_max']:.2f} %; with 14-cycle VDIV/VSQRT "
        f"{100 * ld['cpi1_div_max']:.2f} %; conservative 2 cycles/instruction "
        f"{100 * ld['cpi2_max']:.2f} %"
    )
    out.append(
        f"  step + planner, 1 cycle/instruction: {100 * ld['step_plus_traj_cpi1_max']:.2f} %"
    )
    return "\n".join(out)
