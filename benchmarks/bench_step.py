"""make bench: cost of one controller step: generated C against CasADi's own code generation.

Variants, all the same step (the governor -> ctrl_update -> ctrl_output on the update's
effective voltage) on the same recorded input sequence (the state carried from step to step and set
again by each variant's init at the start of every pass of the recording), built
into ONE executable (``bench_step.c``) with the same optimisation flags and timed interleaved:

* ``bench_pam_double`` / ``bench_pam_float``: the generated ``pam_ctrl_step`` (the float one is
  a second copy generated with ``--prefix pamf`` and compiled with ``PAMF_USE_FLOAT``);
* ``bench_casadi_sx`` (**the fair baseline**): ``casadi.CodeGenerator`` over the same kernels
  pamgen prints (``ctrl_update``, ``ctrl_output`` after ``casadi.cse``) called as
  ``pam_ctrl_step`` calls them, its ``fmin``/``fmax`` compiled as compare-select
  (CasADi's own pre-C99 branch of ``casadi_fmin``, as pamgen's ``PAM_FMIN``: ``-include
  cs_minmax.h``).  The ratio measures what pamgen's printer adds to the same graphs;
* ``bench_casadi_sx_cse``: the same, with libm's ``fmin``/``fmax`` (CasADi's C99 default);
* ``bench_casadi_sx_plain``: CodeGenerator on the kernels as the equations build them (without
  ``casadi.cse``) and libm's ``fmin``/``fmax``: the weakest, kept labelled;
* ``bench_casadi_mx``: the earlier baseline, the whole step as one MX function calling the
  kernels (argument copies, the valve's flow in each kernel, no governor restart): not
  like-for-like, kept labelled.

Figures: ns per step (ROUNDS interleaved rounds of BLOCK steps: min and median) and executed
x86 instructions per step (callgrind, by difference of two run lengths: the stable figure).
Writes ``out/bench/bench.json`` (``--json FILE``: there instead; tools/docs_sources.py, source
``step``).
"""

from __future__ import annotations

import argparse
import functools
import json
import re
import shutil
import subprocess
import time
from pathlib import Path

import casadi as ca
import numpy as np

from pamgen.codegen.cbuild import STRICT_FLAGS, compiler
from pamgen.codegen.generate import generate
from pamgen.core.resources import reference_params_file
from pamgen.model import signals as sg
from pamgen.model.controller_kernels import build_kernels, printed_update
from pamgen.model.governor_kernels import build_governor
from pamgen.model.param_io import load_params
from pamgen.model.reference import ReferenceController
from pamgen.model.supervision import NOT_STARTED, TRACKING
from pamgen.verify.trajectory import record

PARAMS_FILE = reference_params_file()
ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "bench"
OUT = ROOT / "out" / "bench"
HERE = Path(__file__).resolve().parent
#: steps per timed block, interleaved rounds
BLOCK, ROUNDS = 200_000, 15
#: optimisation flags of every variant (warning flags do not change the code)
OPT = ("-O2", "-std=c99")
VARIANTS = {
    "bench_pam_double": "generated C, double",
    "bench_pam_float": "generated C, float",
    "bench_casadi_sx": "CasADi CodeGenerator, same cse'd kernels, compare-select (fair)",
    "bench_casadi_sx_cse": "CasADi CodeGenerator, same cse'd kernels, libm fmin/fmax",
    "bench_casadi_sx_plain": "CasADi CodeGenerator, kernels without cse, libm fmin/fmax",
    "bench_casadi_mx": "CasADi MX Function of the whole step (not like-for-like)",
}


@functools.cache
def reference_controller() -> ReferenceController:
    """The Python reference controller of the bundled rig (one per process)."""
    return ReferenceController(load_params(PARAMS_FILE))


@functools.cache
def recorded_trajectory():
    """The realistic measurement sequence the variants are timed on (recorded once)."""
    rc = reference_controller()
    return record(rc, rc.params)


def _c_array(values: np.ndarray) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values, float).ravel())


def _inputs_file(path: Path) -> Path:
    tr = recorded_trajectory()
    rows = np.column_stack([tr.meas, tr.ref])
    path.write_text(f"{len(rows)}\n" + "\n".join(" ".join(f"{v:.17g}" for v in r) for r in rows))
    return path


def _first_state(rc: ReferenceController) -> np.ndarray:
    tr = recorded_trajectory()
    ref0 = np.array([tr.ref[0][0], 0.0, 0.0, 0.0])
    return np.asarray(rc.init_state(tr.meas[0], ref0), float)


#: the CodeGenerator baselines: variant -> (casadi.cse applied, fmin/fmax as compare-select)
SX_BASELINES = {
    "bench_casadi_sx": (True, True),
    "bench_casadi_sx_cse": (True, False),
    "bench_casadi_sx_plain": (False, False),
}


def casadi_sx_baseline(
    rc: ReferenceController, out: Path, merge_repeated: bool = True, prefix: str = ""
) -> None:
    """CodeGenerator over the law's SX kernels (``law.c``, ``law.h``) and its data header.

    ``merge_repeated``: the kernels pamgen prints (after ``casadi.cse``); ``False``: exactly
    as the equations build them.  ``prefix`` goes before every exported name of the kernels
    (``ctrl_update`` -> ``<prefix>ctrl_update``, its ``_n_in`` ... too), so that several
    copies link into one executable.
    """
    out.mkdir(parents=True, exist_ok=True)
    k = build_kernels(rc.params, merge_repeated=merge_repeated)
    # the kernels pam_ctrl_step calls, as pamgen prints them: the valve's flow at the measured
    # pressure once, then the reference governor (its test of being idle; its test at rest and
    # its outputs there, or its step) and the update reading it
    gov = build_governor(rc.params, merge_repeated=merge_repeated)
    fns = (k.init, printed_update(k), k.output, gov.step_with_flow, gov.init, k.valve_flow)
    fns += (gov.idle, gov.rest, gov.at_rest)
    cg = ca.CodeGenerator("law.c", {"with_header": True, "prefix": prefix or "law"})
    for f in fns:
        cg.add(f)
    cg.generate(str(out) + "/")
    for name in ("law.c", "law.h"):
        f = out / name
        f.write_text(re.sub(KERNEL_NAMES, prefix + r"\1", f.read_text()))
    (out / "law_data.h").write_text(
        "/* law_data.h: sizes, parameters and gains of the fair baseline */\n"
        f"#define LAW_N_STATE {len(sg.STATE)}\n#define LAW_N_DIAG {len(sg.DIAG)}\n"
        f"#define LAW_I_SUP_MODE {sg.index(sg.STATE, 'sup_mode')}\n"
        f"#define LAW_I_Z_REF_PREV {sg.index(sg.STATE, 'z_ref_prev_m')}\n"
        f"#define LAW_N_GOV {len(sg.GOVERNOR_STATE)}\n"
        f"#define LAW_MODE_TRACKING {TRACKING!r}\n#define LAW_MODE_NOT_STARTED {NOT_STARTED!r}\n"
        f"#define LAW_SAFE_VOLTAGE {rc.params.valve.safe_voltage_V!r}\n"
        + "".join(
            f"#define LAW_BIT_{b} {sg.status_bit(b)}u\n" for b in ("SAFE_STOP", "REF_LIMITED")
        )
        + f"#define LAW_I_U_CMD {sg.index(sg.STATE, 'u_cmd_V')}\n"
        f"#define LAW_SZ_ARG {max(f.sz_arg() for f in fns)}\n"
        f"#define LAW_SZ_RES {max(f.sz_res() for f in fns)}\n"
        f"#define LAW_SZ_IW {max(f.sz_iw() for f in fns)}\n"
        f"#define LAW_SZ_W {max(f.sz_w() for f in fns)}\n"
        f"static const casadi_real law_prm[] = {{{_c_array(rc.prm)}}};\n"
        f"static const casadi_real law_gains[] = {{{_c_array(rc.gains)}}};\n"
    )


#: the kernels of a CodeGenerator baseline, renamed per copy (with their ``_n_in`` ... too)
BASELINE_KERNELS = (
    "ctrl_init",
    "ctrl_update",
    "ctrl_output",
    "ref_governor",
    "ref_governor_init",
    "ref_governor_idle",
    "ref_governor_rest",
    "ref_governor_at_rest",
    "valve_flow",
)
KERNEL_NAMES = r"\b(" + "|".join(sorted(BASELINE_KERNELS, key=len, reverse=True)) + ")"


def casadi_mx_baseline(rc: ReferenceController, out: Path) -> None:
    """The whole step as one MX function calling the kernels (``baseline.c``)."""
    k = rc.kernels
    prm, gains = ca.MX.sym("prm", len(rc.prm)), ca.MX.sym("gains", len(rc.gains))
    n = len(sg.STATE)
    st = ca.MX.sym("state", len(sg.CONTROLLER_STATE))
    y, r = ca.MX.sym("meas", len(sg.MEAS)), ca.MX.sym("ref", len(sg.REF))
    # the governor first, as pam_ctrl_step (its restart during a safe stop left out)
    r_gov, gst_next, gov_status = rc.governor.step(prm, gains, st[n:], y, r)
    e_V, st_next, _diag, status, direct, u_direct = k.update(prm, gains, st[:n], y, r_gov)
    u, stat = k.output(prm, e_V, status + gov_status, direct, u_direct)
    # as pam_ctrl_step: the command is stored for the next sample's pressure prediction
    i_u = sg.index(sg.STATE, "u_cmd_V")
    st_next = ca.vertcat(st_next[:i_u], u, st_next[i_u + 1 :], gst_next)
    f = ca.Function("baseline_step", [prm, gains, st, y, r], [u, st_next, stat])
    cg = ca.CodeGenerator("baseline.c")
    cg.add(f)
    cg.generate(str(out) + "/")
    (out / "baseline_data.h").write_text(
        "/* baseline_data.h: sizes and data of the MX baseline */\n"
        "#ifndef casadi_real\n#define casadi_real double\n#endif\n"
        "#ifndef casadi_int\n#define casadi_int long long int\n#endif\n"
        f"#define BASE_N_STATE {len(sg.CONTROLLER_STATE)}\n"
        f"#define BASELINE_SZ_ARG {f.sz_arg()}\n#define BASELINE_SZ_RES {f.sz_res()}\n"
        f"#define BASELINE_SZ_IW {f.sz_iw()}\n#define BASELINE_SZ_W {f.sz_w()}\n"
        f"static const casadi_real base_prm[] = {{{_c_array(rc.prm)}}};\n"
        f"static const casadi_real base_gains[] = {{{_c_array(rc.gains)}}};\n"
        f"static const casadi_real base_state0[] = {{{_c_array(_first_state(rc))}}};\n"
    )


def build(rc: ReferenceController) -> Path:
    """Generate both copies and both baselines; compile everything into one executable."""
    BUILD.mkdir(parents=True, exist_ok=True)
    gen, genf, cas = BUILD / "gen_pam", BUILD / "gen_pamf", BUILD / "casadi"
    generate(PARAMS_FILE, gen)
    generate(PARAMS_FILE, genf, prefix="pamf")
    cas.mkdir(exist_ok=True)
    for variant, (merged, _) in SX_BASELINES.items():
        casadi_sx_baseline(rc, cas / variant, merge_repeated=merged, prefix=f"{variant}_")
    casadi_mx_baseline(rc, cas)
    cc, objs = compiler(), []

    def obj(src: Path, name: str, *flags: str) -> None:
        o = BUILD / "obj" / f"{name}.o"
        o.parent.mkdir(exist_ok=True)
        cmd = [cc, *OPT, f"-I{HERE}", *flags, "-c", str(src), "-o", str(o)]
        subprocess.run(cmd, check=True)
        objs.append(o)

    strict = tuple(f for f in STRICT_FLAGS if f != "-std=c99")
    for f in sorted(gen.glob("*.c")):
        obj(f, f"pam_{f.stem}", *strict)
    for f in sorted(genf.glob("*.c")):
        obj(f, f"pamf_{f.stem}", *strict, "-DPAMF_USE_FLOAT")
    obj(HERE / "bench_pam.c", "v_pam", f"-I{gen}", "-DBP=pam", "-DBP_VARIANT=bench_pam_double",
        '-DBP_HEADER="pam_controller.h"')  # fmt: skip
    obj(HERE / "bench_pam.c", "v_pamf", f"-I{genf}", "-DBP=pamf", "-DPAMF_USE_FLOAT",
        "-DBP_VARIANT=bench_pam_float", '-DBP_HEADER="pamf_controller.h"')  # fmt: skip
    for variant, (_, compare_select) in SX_BASELINES.items():
        # the bench's calls renamed as the copy's kernels (casadi_sx_baseline's prefix)
        rename = [f"-D{f}={variant}_{f}" for f in BASELINE_KERNELS]
        minmax = ["-include", str(HERE / "cs_minmax.h")] if compare_select else []
        law = cas / variant
        obj(law / "law.c", f"law_{variant}", *minmax)
        obj(HERE / "bench_casadi_sx.c", f"v_{variant}", f"-I{law}", *rename,
            f"-DSX_VARIANT={variant}")  # fmt: skip
    obj(cas / "baseline.c", "baseline")
    obj(HERE / "bench_casadi_mx.c", "v_casadi_mx", f"-I{cas}")
    obj(HERE / "bench_list.c", "list")
    obj(HERE / "bench_step.c", "main")
    exe = BUILD / "bench_step"
    subprocess.run([cc, *[str(o) for o in objs], "-o", str(exe), "-lm"], check=True)
    return exe


def timings(
    exe: Path, inputs: Path, block: int = BLOCK, rounds: int = ROUNDS
) -> tuple[dict[str, list[float]], dict[str, float]]:
    """ns per step of every variant over the interleaved rounds, and each one's checksum."""
    res = subprocess.run(
        [str(exe), str(inputs), str(block), str(rounds)], capture_output=True, text=True, check=True
    )
    ns: dict[str, list[float]] = {}
    checksum: dict[str, float] = {}
    for line in res.stdout.splitlines():
        _, name, _round, val, cs = line.split()
        ns.setdefault(name, []).append(float(val))
        checksum[name] = float(cs)
    return ns, checksum


def instructions_per_step(exe: Path, inputs: Path, variant: str) -> float | None:
    """Executed x86 instructions per step (callgrind; deterministic, independent of load).

    By the difference of one and two passes of the recording: per step of the recorded closed
    loop, the variant's init at the start of a pass included.
    """
    if shutil.which("valgrind") is None:
        return None
    n = len(recorded_trajectory().meas)
    counts = []
    for steps in (n, 2 * n):
        cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe)]
        res = subprocess.run(
            [*cmd, str(inputs), str(steps), "1", variant],
            capture_output=True,
            text=True,
            check=True,
        )
        line = next(ln for ln in res.stderr.splitlines() if "Collected" in ln)
        counts.append(int(line.split()[-1]))
    return (counts[1] - counts[0]) / n


def python_step_ns(rc: ReferenceController, n: int = 1000) -> float:
    """Wall ns per step of the Python reference (CasADi function calls)."""
    tr = recorded_trajectory()
    ref = ReferenceController(rc.params, kernels=rc.kernels)
    st = ref.init_state(tr.meas[0], tr.ref[0])
    t0 = time.perf_counter()
    for k in range(n):
        st = ref.step(st, tr.meas[k], tr.ref[k]).state
    return (time.perf_counter() - t0) / n * 1e9


def closed_loop() -> dict[str, float]:
    """Real-time factor of the fig5 closed loop in C (best of 5 runs of the 6 s scenario)."""
    from pamgen.sim.scenario import load_scenario
    from pamgen.sim.simulate import run_c

    sc = load_scenario("fig5")
    best = min(run_c(sc).wall_time_s for _ in range(5))
    return {"simulated_s": sc.duration_s, "wall_s": best, "realtime_factor": sc.duration_s / best}


def main(argv: list[str] | None = None) -> None:
    """Build, time, count; print the table and write out/bench/bench.json (or ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=OUT / "bench.json", help="the figures' file")
    ap.add_argument("--block", type=int, default=BLOCK, help="steps per timed block")
    ap.add_argument("--rounds", type=int, default=ROUNDS, help="interleaved rounds")
    args = ap.parse_args(argv)
    rc = reference_controller()
    exe = build(rc)
    inputs = _inputs_file(BUILD / "inputs.txt")
    ns, checksum = timings(exe, inputs, args.block, args.rounds)
    instr = {v: instructions_per_step(exe, inputs, v) for v in VARIANTS}
    # the baseline must compute the same step: same valve voltages up to rounding
    rel = abs(checksum["bench_casadi_sx"] - checksum["bench_pam_double"]) / abs(
        checksum["bench_pam_double"]
    )
    if not rel < 1e-9:
        raise RuntimeError(f"fair baseline and generated step disagree (relative {rel:.3g})")
    med = {v: float(np.median(x)) for v, x in ns.items()}
    mins = {v: float(np.min(x)) for v, x in ns.items()}
    py_ns = python_step_ns(rc)
    loop = closed_loop()
    fair, gen_d = "bench_casadi_sx", "bench_pam_double"
    report = {
        "step_ns_double": med[gen_d],
        "step_ns_float": med["bench_pam_float"],
        "step_instr_double": instr[gen_d],
        "step_instr_float": instr["bench_pam_float"],
        "cg_baseline_ns": med[fair],
        "cg_baseline_instr": instr[fair],
        "ratio_time": med[gen_d] / med[fair],
        "ratio_instr": (instr[gen_d] / instr[fair]) if instr[fair] and instr[gen_d] else None,
        "mx_baseline_ns": med["bench_casadi_mx"],
        "mx_baseline_instr": instr["bench_casadi_mx"],
        "ns_min": mins,
        "ns_median": med,
        "ns_rounds": ns,
        "instr": instr,
        "labels": VARIANTS,
        "checksum_relative_difference_fair_vs_generated": rel,
        "block_steps": args.block,
        "rounds": args.rounds,
        "compiler": compiler(),
        "flags": list(OPT),
        "python_reference_step_ns": py_ns,
        "closed_loop_fig5": loop,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    print(f"controller step, host {compiler()} {' '.join(OPT)}; {args.rounds} interleaved rounds")
    print(f"of {args.block} steps (ns: min / median); instructions: callgrind, per step")
    for v, label in VARIANTS.items():
        ir = instr[v]
        irs = f"{ir:7.0f} instr" if ir else "   (no valgrind)"
        print(f"  {label:68s} {mins[v]:7.1f} / {med[v]:7.1f} ns  {irs}")
    if report["ratio_instr"] is not None:
        print(
            f"generated double / fair CasADi baseline: {report['ratio_instr']:.2f}x instructions, "
            f"{report['ratio_time']:.2f}x time (median)"
        )
    print(f"Python reference step: {py_ns / 1e3:.0f} us")
    print(
        f"closed loop fig5 ({loop['simulated_s']:g} s simulated, 1 kHz control): "
        f"{loop['wall_s'] * 1e3:.1f} ms wall, real-time factor {loop['realtime_factor']:.0f}"
    )
    print(f"(figures written to {args.json})")


if __name__ == "__main__":
    main()
