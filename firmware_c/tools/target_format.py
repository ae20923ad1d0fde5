"""Text rendering of the target report's figures (``target_report.py``).

:func:`format_report` turns the dictionary of :func:`target_report.build_report` into the
printed report; :mod:`target_report` re-exports it.
"""

from __future__ import annotations


def _ok(value: float, aim: float) -> str:
    return "meets aim" if value <= aim else "MISSES aim"


def format_report(r: dict) -> str:
    """Human-readable report."""
    f, ram, aims = r["flash"], r["ram"], r["aims"]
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
    out += _stack(r)
    out.append("")
    out += _instructions(r)
    out.append("")
    out += _paths(r)
    out.append("")
    out += _planner(r)
    out.append("")
    out += _load(r)
    return "\n".join(out)


def _stack(r: dict) -> list[str]:
    st, aims, painted = r["stack"], r["aims"], r["stack_painted"]
    out = [
        "Worst-case stack including callees: static (-fstack-usage, -fcallgraph-info=su; library "
        "frames from disassembly) and painted (every path of the step, see below)"
    ]
    for root, w in st.items():
        tag = (
            f"  [{_ok(w['total'], aims['stack_B'])} <= {aims['stack_B']} B]"
            if root == "pam_ctrl_step"
            else ""
        )
        flags = " UNBOUNDED" if w["unbounded"] else ""
        flags += f" unknown: {w['unknown']}" if w["unknown"] else ""
        out.append(f"  {root}: {w['total']} B static{flags}{tag}")
        out.append("    " + " -> ".join(f"{n} {b}" for n, b, _ in w["path"]))
    pm = painted["pam_ctrl_step"]
    out.append(
        f"  pam_ctrl_step painted: {pm} B overwritten at most, over every path "
        f"(min over paths {min(painted['per_path'].values())} B)  "
        f"[{_ok(pm, aims['stack_B'])} <= {aims['stack_B']} B]"
    )
    out.append("  (in the SysTick interrupt add the exception frame with FP context: 104 B)")
    return out


def _instructions(r: dict) -> list[str]:
    ins, aims = r["instructions"], r["aims"]
    out = [
        f"Executed instructions per pam_ctrl_step, fig5 closed loop ({ins['samples']} "
        f"samples, QEMU -icount shift=0, {ins['reps']} repetitions per sample, "
        f"resolution {ins['resolution']:.1f} instruction)",
        f"  min {ins['min']:.0f}  median {ins['median']:.0f}  max {ins['max']:.0f}  "
        f"[median {_ok(ins['median'], aims['instructions_median'])} <= "
        f"{aims['instructions_median']}; every path below: "
        f"{_ok(ins['every_path_max'], aims['instructions_max'])} <= {aims['instructions_max']}]",
    ]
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
    return out


def _paths(r: dict) -> list[str]:
    p, aims = r["paths"], r["aims"]
    out = [
        f"Every path of pam_ctrl_step (paths.elf: {len(p['scenarios'])} fig5 runs with an "
        f"injected fault each, {p['samples']} samples timed, resolution "
        f"{p['resolution']:.1f}); the worst sample of each path replayed under the exec trace: "
        "exact instructions and Cortex-M4 cycles (documented counts, pipeline refill 1-3)",
        f"  {'path':<48}{'kind':<19}{'samples':>7}{'min':>6}{'median':>7}{'max':>6}"
        f"{'exact':>7}{'cycles':>12}{'VDIV':>5}{'stack':>6}",
    ]
    for e in p["paths"]:
        c = e.get("cycles")
        cyc = f"{c['min']}-{c['max']}" if c else "-"
        out.append(
            f"  {e['path']:<48}{e['category']:<19}{e['samples']:>7}{e['min']:>6.0f}"
            f"{e['median']:>7.0f}{e['max']:>6.0f}{e.get('exact', '-'):>7}{cyc:>12}"
            f"{c['vdiv_vsqrt'] if c else '-':>5}{e['stack_painted_max']:>6}"
        )
    w = p["worst"]
    out.append(
        f"  worst over every path: {w['instructions']:.0f} instructions ({w['path']})  "
        f"[{_ok(w['instructions'], aims['instructions_max'])} <= {aims['instructions_max']}]"
    )
    if "worst_cycles" in p:
        c = p["worst_cycles"]
        out.append(
            f"  worst cycles: {c['min']}-{c['max']} ({c['path']}: {c['instructions']} "
            f"instructions, {c['vdiv_vsqrt']} VDIV/VSQRT, {c['loads_stores']} loads/stores, "
            f"{c['taken']} taken branches)"
        )
    out.append(
        "  status bits no scenario produced: "
        + (", ".join(p["unforced_bits"]) if p["unforced_bits"] else "none")
    )
    return out


def _planner(r: dict) -> list[str]:
    ins, pl, aims = r["instructions"], r["replan"], r["aims"]
    out = [
        "Planner",
        f"  pam_traj_eval (once per tick), fig5: min {ins['traj_min']:.0f}  median "
        f"{ins['traj_median']:.0f}  max {ins['traj_max']:.0f}; static bound (longest path) "
        f"{ins['traj_static_bound']}  [{_ok(ins['traj_static_bound'], aims['traj_eval'])} <= "
        f"{aims['traj_eval']}]",
        f"  pam_traj_replan over {pl['cases']} seeded cases of its documented domain (seed "
        f"{pl['seed']}; {pl['reps_scan']} repetitions each, the {pl['exact_candidates']} "
        f"near the top again with {pl['reps_exact']}: exact): median {pl['median']:.0f}, "
        f"99th percentile {pl['p99']:.0f}, worst {pl['max']:.0f}  "
        f"[{_ok(pl['max'], aims['replan'])} <= {aims['replan']}]",
        "    by class: "
        + ", ".join(
            f"{k} {v['cases']} (valid {v['valid']}) median {v['median']:.0f} max {v['max']:.0f}"
            for k, v in pl["by_class"].items()
        ),
    ]
    w = pl["worst"]
    line = f"    worst case: {w['class']} {[float(f'{x:.6g}') for x in w['inputs']]}"
    if "exact" in w:
        c = w["cycles"]
        line += (
            f"; exec trace {w['exact']} instructions, cycles {c['min']}-{c['max']} "
            f"({c['vdiv_vsqrt']} VDIV/VSQRT)"
        )
    out.append(line)
    out.append(
        f"  pam_traj_replan static bound, every input (longest path of its loop-free code): "
        f"{pl['static_bound']}  [{_ok(pl['static_bound'], aims['replan'])} <= {aims['replan']}]"
    )
    out.append(
        f"  float plans on the target: {pl['float_plans_finite']} of {pl['cases']} finite, "
        f"largest |entry| {pl['float_plan_max_abs']:.3g}; valid {pl['valid_float']} "
        f"(double planner {pl['valid_double']}, {pl['valid_disagree']} disagree)"
    )
    out.append(
        "  named bench cases: " + ", ".join(f"{k} {v:.0f}" for k, v in ins["plan_cases"].items())
    )
    return out


def _load(r: dict) -> list[str]:
    ld = r["load"]
    out = [
        f"CPU load at {ld['rate_hz']:.0f} Hz on a {ld['cpu_hz'] / 1e6:.0f} MHz Cortex-M4F",
        f"  1 cycle/instruction: median {100 * ld['instr_median']:.2f} %, worst path "
        f"{100 * ld['instr_max']:.2f} %; step + pam_traj_eval bound "
        f"{100 * ld['step_plus_traj_instr_max']:.2f} %",
    ]
    if "cycles_worst_high" in ld:
        out.append(
            f"  documented cycle counts, worst path: {100 * ld['cycles_worst_low']:.2f} - "
            f"{100 * ld['cycles_worst_high']:.2f} % (zero wait states)"
        )
    return out
