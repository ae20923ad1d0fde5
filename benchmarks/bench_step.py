"""make bench: ns per controller step — generated C (double, float), CasADi baseline, Python.

The CasADi baseline is the same step (ctrl_update -> linear interpolant of the same inverse
valve table -> ctrl_output) as ONE casadi.Function exported with Function.generate and
compiled with the same flags.  Every variant replays the same recorded input sequence with the
state carried across steps.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import casadi as ca
import numpy as np

from pamgen.cbuild import compile_c, compiler
from pamgen.cmd_generate import generate
from pamgen.model.controller_step import COORDS
from pamgen.model.reference import ReferenceController
from pamgen.model.valve_inverse import flow_coordinate
from tests.sil_support import PARAMS_FILE, recorded_trajectory, reference_controller

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "bench"
N_STEPS = 2_000_000


def _inputs_file(path: Path) -> Path:
    tr = recorded_trajectory()
    rows = np.column_stack([tr.meas, tr.ref])
    path.write_text(f"{len(rows)}\n" + "\n".join(" ".join(f"{v:.17g}" for v in r) for r in rows))
    return path


def _baseline(rc: ReferenceController, out: Path) -> Path:
    k = rc.kernels
    tab = k.table
    rows, cols = tab.shape
    p_grid = tab.p_min_Pa + tab.p_step_Pa * np.arange(rows)
    s_grid = -1.0 + tab.s_step * np.arange(cols)
    lut = ca.interpolant("valve_lut", "linear", [p_grid, s_grid], tab.voltage_V.ravel(order="F"))
    prm, gains = ca.MX.sym("prm", len(rc.prm)), ca.MX.sym("gains", len(rc.gains))
    st, y, r = ca.MX.sym("state", 5), ca.MX.sym("meas", 2), ca.MX.sym("ref", 4)
    _co, st_next, diag, status = k.update(prm, gains, st, y, r)
    p_c = ca.fmin(ca.fmax(y[1], p_grid[0]), p_grid[-1])
    s_c = ca.fmin(ca.fmax(flow_coordinate(diag[4], tab.mdot_max_kg_per_s, tab.knee), -1), 1)
    u_tab = lut(ca.vertcat(p_c, s_c))
    u, stat = k.output(prm, u_tab, status)
    f = ca.Function("baseline_step", [prm, gains, st, y, r], [u, st_next, stat])
    cg = ca.CodeGenerator("baseline.c")
    cg.add(f)
    cg.generate(str(out) + "/")
    defaults = (
        f"#define BASE_N_PRM {len(rc.prm)}\n#define BASE_N_GAINS {len(rc.gains)}\n"
        f"#define BASELINE_SZ_ARG {f.sz_arg()}\n#define BASELINE_SZ_RES {f.sz_res()}\n"
        f"#define BASELINE_SZ_IW {f.sz_iw()}\n#define BASELINE_SZ_W {f.sz_w()}\n"
        '#include "baseline.c"\n'
        "static void base_defaults(casadi_real *p, casadi_real *g, casadi_real *s) {\n"
        + "".join(f"  p[{i}] = {float(v)!r};\n" for i, v in enumerate(rc.prm))
        + "".join(f"  g[{i}] = {float(v)!r};\n" for i, v in enumerate(rc.gains))
        + "".join(f"  s[{i}] = 0.0;\n" for i in range(5))
        + "}\n"
    )
    (out / "baseline.h").write_text(defaults)
    assert len(COORDS) == 4
    return out


def _instructions_per_step(exe: Path, inputs: Path) -> float | None:
    """Executed x86 instructions per step (callgrind; deterministic, independent of load)."""
    import shutil

    if shutil.which("valgrind") is None:
        return None
    counts = []
    for steps in (20_000, 40_000):
        res = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                "--callgrind-out-file=/dev/null",
                str(exe),
                str(inputs),
                str(steps),
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        line = next(ln for ln in res.stderr.splitlines() if "Collected" in ln)
        counts.append(int(line.split()[-1]))
    return (counts[1] - counts[0]) / 20_000


def _run(exe: Path, inputs: Path, steps: int = N_STEPS) -> float:
    res = subprocess.run(
        [str(exe), str(inputs), str(steps)], capture_output=True, text=True, check=True
    )
    return float(res.stdout.split()[1])


def main() -> None:
    """Build every variant, run it, print ns per step and ratios."""
    BUILD.mkdir(parents=True, exist_ok=True)
    gen = BUILD / "generated"
    generate(PARAMS_FILE, gen)
    inputs = _inputs_file(BUILD / "inputs.txt")
    src = ROOT / "benchmarks" / "bench_step.c"
    results, instr = {}, {}
    for prec in ("double", "float"):
        exe = compile_c(
            [src, *sorted(gen.glob("*.c"))],
            BUILD / f"bench_{prec}",
            prec,
            shared=False,
            include=[gen],
        )
        results[f"generated C ({prec})"] = min(_run(exe, inputs) for _ in range(3))
        instr[f"generated C ({prec})"] = _instructions_per_step(exe, inputs)
    rc = reference_controller()
    base_dir = _baseline(rc, BUILD / "casadi")
    exe = BUILD / "bench_casadi"
    subprocess.run(
        [
            compiler(),
            "-O2",
            "-std=c99",
            "-DBENCH_CASADI",
            f"-I{base_dir}",
            str(src),
            "-o",
            str(exe),
            "-lm",
        ],
        check=True,
    )
    results["CasADi Function.generate baseline (double)"] = min(_run(exe, inputs) for _ in range(3))
    instr["CasADi Function.generate baseline (double)"] = _instructions_per_step(exe, inputs)
    tr = recorded_trajectory()
    ref = ReferenceController(rc.params, kernels=rc.kernels)
    st = ref.init_state(tr.meas[0], tr.ref[0])
    n = 1000
    t0 = time.perf_counter()
    for k in range(n):
        st = ref.step(st, tr.meas[k], tr.ref[k]).state
    results["Python reference step"] = (time.perf_counter() - t0) / n * 1e9
    base = results["generated C (double)"]
    print(f"controller step, {N_STEPS} steps per C run (best of 3), host {compiler()}")
    for name, ns in results.items():
        ir = instr.get(name)
        irs = f"   {ir:8.0f} instructions/step (callgrind)" if ir else ""
        print(f"  {name:44s} {ns:12.1f} ns/step   {ns / base:8.2f} x generated double{irs}")
    aim = "met" if base <= 100 else "MISSED"
    print(
        f"aim <= 100 ns/step (double): {aim}; "
        f"generated/CasADi = {base / results['CasADi Function.generate baseline (double)']:.2f}"
    )
    closed_loop()


def closed_loop() -> None:
    """Real-time factor of the fig5 closed loop in C (best of 5 runs of the 6 s scenario)."""
    from pamgen.scenario import load_scenario
    from pamgen.simulate import run_c

    sc = load_scenario("fig5")
    best = min(run_c(sc).wall_time_s for _ in range(5))
    print(
        f"closed loop fig5 ({sc.duration_s:g} s simulated, 1 kHz control, 10 RK4 substeps): "
        f"{best * 1e3:.1f} ms wall, real-time factor {sc.duration_s / best:.0f}"
    )


if __name__ == "__main__":
    main()
