"""Closed-loop simulation speed and truth accuracy (part of ``make bench``).

* speed: ``pam_sim_run`` (the harness ``sim/csim/harness.c`` against the consistent truth,
  ``sim/csim/sim_loop.c``: the generated controller, planner and truth plant in one C loop)
  for each scenario, built outside Python (``bench_sim.c``) with the same flags as ``pamgen
  simulate``; wall time (best of REPS) and executed instructions
  (callgrind) per simulated second; for the adaptive Dormand-Prince 5(4) truth and for the
  fixed RK4 with 10 substeps it replaced;
* accuracy: per-sample error of the truth integration against scipy's DOP853 at rtol 1e-10
  (:mod:`pamgen.model.truth.accuracy`) over every sample of fig5, for both integrators.

``--scenarios``, ``--integrators`` and ``--no-accuracy`` choose what is measured; ``--json
FILE`` writes the figures (tools/docs_sources.py, source ``sim``: fig5, DP5(4), speed only).

Usage: ``.venv/bin/python -m benchmarks.bench_sim [--scenarios fig5 ...] [--integrators dp54
...] [--no-accuracy] [--json FILE]``
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.model.truth.accuracy import sample_errors
from pamgen.sim.build import sim_flags
from pamgen.sim.scenario import Scenario, load_scenario
from pamgen.sim.simulate import HEADERS, SIM_SOURCE, SOURCES, run_c, sim_inputs

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "bench" / "sim"
HERE = Path(__file__).resolve().parent
REPS = 7
STATES = ("p_Pa", "z_m", "zdot_m_per_s", "u_spool_V")


def _with(sc: Scenario, integrator: str) -> Scenario:
    return replace(sc, truth={**sc.truth, "integrator": integrator, "substeps": 10})


def _input_file(sc: Scenario, path: Path) -> Path:
    si = sim_inputs(sc)
    head = np.array([len(si.ctrl_prm), sc.n_steps], dtype=np.int32).tobytes()
    body = b"".join(a.astype(float).tobytes() for a in (si.ctrl_prm, si.truth_prm, si.x0))
    tail = si.noise.astype(float).tobytes() + bytes(si.truth) + bytes(si.config)
    path.write_bytes(head + body + tail)
    return path


def _executable(gen: Path) -> Path:
    flags = sim_flags()  # those of pamgen simulate's library
    h = hashlib.sha256(" ".join(flags).encode())
    for f in (HERE / "bench_sim.c", *SOURCES, *HEADERS):  # a changed harness builds again
        h.update(f.read_bytes())
    tag = h.hexdigest()[:8]
    exe = BUILD / f"bench_sim-{gen.name}-{tag}"
    if not exe.exists():
        compile_c([HERE / "bench_sim.c", *SOURCES, *sorted(gen.glob("*.c"))], exe, "double",
                  shared=False, include=[gen, SIM_SOURCE.parent], extra=flags)  # fmt: skip
    return exe


def _instructions(exe: Path, inp: Path) -> float | None:
    if shutil.which("valgrind") is None:
        return None
    counts = []
    for reps in (1, 2):
        cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe)]
        res = subprocess.run(
            [*cmd, str(inp), str(reps)], capture_output=True, text=True, check=True
        )
        counts.append(
            int(next(ln for ln in res.stderr.splitlines() if "Collected" in ln).split()[-1])
        )
    return float(counts[1] - counts[0])


def speed(name: str, integrators: tuple[str, ...] = ("dp54", "rk4")) -> dict[str, dict[str, float]]:
    """Wall time and instructions of one scenario's C loop, per integrator."""
    out = {}
    BUILD.mkdir(parents=True, exist_ok=True)
    for integ in integrators:
        sc = _with(load_scenario(name), integ)
        inp = _input_file(sc, BUILD / f"{name}-{integ}.bin")
        exe = _executable(sim_inputs(sc).generated)
        best = min(run_c(sc).wall_time_s for _ in range(REPS))
        ins = _instructions(exe, inp)
        out[integ] = {
            "wall_s": best,
            "realtime_factor": sc.duration_s / best,
            "instructions_per_simulated_s": ins / sc.duration_s if ins else None,
            "instructions_per_sample": ins / sc.n_steps if ins else None,
        }
    return out


def accuracy(name: str = "fig5", every: int = 1) -> dict[str, dict[str, list[float]]]:
    """Per-sample integration errors (max and 99th percentile per state) over a scenario."""
    out = {}
    for integ in ("dp54", "rk4"):
        sc = _with(load_scenario(name), integ)
        res = run_c(sc)
        x = np.column_stack([res.col(c) for c in ("p_Pa", "z_m", "zdot_m_per_s", "u_spool_V")])
        mass = np.full(len(x), sc.truth_params().load.mass_kg)
        if sc.truth["mass_step_time_s"] is not None:
            t = res.col("t_s") + 0.5 * sc.truth_params().controller.sample_period_s
            mass[t >= sc.truth["mass_step_time_s"] - 1e-9] = sc.truth["mass_step_kg"]
        e = sample_errors(
            sim_inputs(sc).truth_prm, x, res.col("valve_V"), mass, sc.truth["spool_tau_s"],
            sc.truth_params().controller.sample_period_s, np.arange(0, len(x) - 1, every),
        )  # fmt: skip
        out[integ] = {
            "max": e.max_abs.tolist(),
            "p99": np.percentile(e.abs_err, 99, axis=0).tolist(),
            "steps": res.integrator.get("steps", 10.0 * len(x)),
        }
    return out


def main(argv: list[str] | None = None) -> dict[str, object]:
    """Print and return the figures (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["fig5", "fig6"])
    ap.add_argument("--integrators", nargs="+", default=["dp54", "rk4"])
    ap.add_argument("--no-accuracy", action="store_true", help="speed only")
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)
    rep: dict[str, object] = {}
    print("closed-loop C simulation (pam_sim_run), best of", REPS)
    for name in args.scenarios:
        sp = speed(name, tuple(args.integrators))
        rep[f"speed_{name}"] = sp
        for integ, v in sp.items():
            ins = v["instructions_per_simulated_s"]
            ins_s = f", {ins / 1e6:.1f} M instructions per simulated s" if ins else ""
            print(f"  {name} {integ:5s}: {v['wall_s'] * 1e3:6.1f} ms, real-time factor "
                  f"{v['realtime_factor']:6.0f}{ins_s}")  # fmt: skip
    if not args.no_accuracy:
        acc = accuracy("fig5")
        rep["accuracy_fig5"] = acc
        print("truth per-sample error vs DOP853 rtol 1e-10, fig5, every sample (max / p99):")
        for integ, v in acc.items():
            cells = ", ".join(
                f"{s} {m:.1e} / {q:.1e}" for s, m, q in zip(STATES, v["max"], v["p99"], strict=True)
            )
            print(f"  {integ:5s}: {cells}")
    if args.json:
        args.json.write_text(json.dumps(rep, indent=1, sort_keys=True) + "\n")
    return rep


if __name__ == "__main__":
    main()
