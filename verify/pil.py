"""Processor-in-the-loop on the emulated Cortex-M4F: golden vectors and the closed loop.

The one PIL module: ``pamgen verify --pil`` (:func:`check_pil`), ``make pil`` (:func:`main`: both
parts) and ``tests/firmware/`` go through it.

1. **Golden vectors** (:func:`check_pil`): the header and the portable runner of
   :mod:`pamgen.verify.vectors_c` (the files ``pamgen vectors`` exports) are built for the M4F
   with the generated controller of the directory under test
   (:func:`pamgen.firmware_c.tools.fwtools.build_m4_image`: float, hard FP, the flags of
   ``make firmware-m4``, strict warnings, the firmware's bare-metal start-up with semihosting
   stdio) and run on QEMU ``mps2-an386``.  Every record is checked (the init, each sample of the
   recorded trajectory, each non-finite/out-of-range case, each init case); the runner's exit
   status, its first line ``golden precision: float`` and its closing line
   ``N passed, N failed`` (all records accounted for) are the verdict.  Without the cross
   toolchain or QEMU the check is skipped, saying what to install.
   The check does not need the repository: it works from an installed package.
2. **Closed loop** (``make pil``; needs the repository's firmware builds of
   ``firmware_c/embedded.mk``): the fig5 firmware (``app/fig5_main.c``: loop, simulated rig,
   SysTick time base) on the emulated M4F against the host build of the same sources in float;
   the trajectories, logged every 10 ms, are compared sample by sample.

Tolerance of the closed-loop comparison (:data:`PIL_TOL`, :data:`METRIC_TOL`): both sides run
identical C in IEEE single precision (``-std=c99`` implies ``-ffp-contract=off``: neither side
fuses multiply-adds), but they link different math libraries (glibc, newlib) whose
``tanhf``/``powf`` may round differently in the last bit (``sqrtf``, ``floorf``, ``fminf``,
``fmaxf`` are exact in both). ``firmware_c/test/ulp_wrap.c`` moves every one of those calls by
one ulp on the host (upwards, and up/down in :data:`SENSITIVITY_SEEDS` pseudo-random patterns):
the largest effect over fig5 is what a different libm can do (:func:`sensitivity`). The loop is
robust while the reference moves (the error metrics change by < 0.1 um) but where the load comes
to rest, dead zone, Coulomb friction and the 1 um encoder decide between neighbouring rest
positions, so pointwise positions can differ by a few encoder counts. The tolerances are about
2.5-5x the worst case seen: position 10 um (the static-error regression bound of the closed-loop
tests), pressure 1 kPa, dynamic error 0.5 um, static error 2 um. This bounds arithmetic or
library drift; the precision itself (float on the target) is checked separately (run banner,
golden runner, no double soft-float in the step).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import BuildError
from pamgen.firmware_c.tools.fwtools import (
    CSV_COLUMNS,
    FW_BUILD,
    ROOT,
    Fig5Run,
    build_m4_image,
    cross_toolchain_missing,
    run_host,
    run_qemu,
    run_target,
)
from pamgen.model.param_io import load_params
from pamgen.verify.golden import GoldenVectors, Oracle
from pamgen.verify.report import CheckResult
from pamgen.verify.staleness import GeneratedDir, params_for, read_generated
from pamgen.verify.vectors_c import parse_runner_output, runner_sources, write_vectors

#: name of the golden-vector check (JUnit testcase of ``pamgen verify --pil``)
CHECK_NAME = "pil.m4f.golden"
#: what the check says of the target
TARGET = "Cortex-M4F (QEMU mps2-an386, float, hard FP)"
#: max |target - host| per logged column (the valve voltage is reported, not bounded: at the
#: dead-zone crossing a sub-ulp change of the desired flow can move it by tenths of a volt
#: for one sample without any effect on the trajectory)
PIL_TOL = {"z_ref_m": 1e-7, "z_m": 10e-6, "z_meas_m": 10e-6, "p_Pa": 1000.0}
#: max |target - host| of the run's error metrics
METRIC_TOL = {"max_dyn_err_m": 0.5e-6, "static_err_m": 2e-6, "final_err_m": 10e-6}
#: seeds of the pseudo-random one-ulp patterns of the sensitivity runs
SENSITIVITY_SEEDS = (1, 2, 3, 4, 5, 6, 7, 8)


# ---------------------------------------------------------------- golden vectors on the target


def check_pil(
    gen: GeneratedDir, vectors: GoldenVectors, build_dir: Path, timeout: float = 120.0
) -> CheckResult:
    """Run golden vectors on the emulated Cortex-M4F (module docstring, part 1).

    Parameters
    ----------
    gen : GeneratedDir
        The generated directory under test.
    vectors : GoldenVectors
        The vectors (the Python reference's, :attr:`pamgen.verify.golden.Oracle.golden`).
    build_dir : Path
        The exported files go to ``build_dir/pil/vectors``, the image is
        ``build_dir/pil/golden_m4f.elf``.
    timeout : float
        Seconds before the QEMU run is killed.

    Returns
    -------
    CheckResult
        ``pil.m4f.golden``, passed when the runner exits 0, reports float and passes every
        record; properties ``qemu_exit``, ``image``, ``records_passed``, ``records_failed``; the
        runner's output in ``details``.  Skipped without the toolchain.
    """
    why = cross_toolchain_missing()
    if why is not None:
        return CheckResult(CHECK_NAME, True, f"skipped: Cortex-M4F toolchain {why}", skipped=True)
    vdir = build_dir / "pil" / "vectors"
    elf = build_dir / "pil" / "golden_m4f.elf"
    write_vectors(vectors, vdir, gen.prefix)
    try:
        build_m4_image(
            runner_sources(vdir, gen.path, gen.prefix),
            elf,
            include=(gen.path, vdir),
            defines=(f"{gen.prefix.upper()}_GOLDEN_HOSTED",),  # main() printing with putchar
            prefix=gen.prefix,
        )
    except BuildError as exc:
        lines = str(exc).splitlines()
        first = next((ln for ln in lines if "error" in ln), lines[-1] if lines else "")
        msg = f"does not build for the M4F: {first}"
        return CheckResult(CHECK_NAME, False, msg, details=str(exc))
    res = run_qemu(elf, timeout=timeout)
    out = res.stdout + res.stderr
    got = parse_runner_output(out)
    props: dict[str, float | int | str] = {"qemu_exit": res.returncode, "image": str(elf)}
    if got is None:
        msg = f"no closing line from the target (QEMU exit {res.returncode})"
        return CheckResult(CHECK_NAME, False, msg, props, out)
    props.update({"records_passed": got.passed, "records_failed": got.failed})
    msg = f"{TARGET}: {got.passed} passed, {got.failed} failed"
    if got.passed + got.failed != vectors.n_records:
        msg += f" of {vectors.n_records} records"
    ok = (
        res.returncode == 0
        and got.precision == "float"
        and got.failed == 0
        and got.passed == vectors.n_records
    )
    return CheckResult(CHECK_NAME, ok, msg, props, out)


# ---------------------------------------------------------------- closed loop, target vs host


def compare(host: Fig5Run, target: Fig5Run) -> dict[str, float]:
    """Max |difference| of every logged column and of the metrics; rows that differ at all."""
    if host.csv.shape != target.csv.shape:
        raise ValueError(f"logs differ in shape: host {host.csv.shape}, target {target.csv.shape}")
    d = {name: float(np.max(np.abs(host.col(name) - target.col(name)))) for name in CSV_COLUMNS}
    for k in METRIC_TOL:
        d[k] = abs(host.summary[k] - target.summary[k])
    d["rows_differing"] = float(np.sum(np.any(host.csv != target.csv, axis=1)))
    d["rows"] = float(host.csv.shape[0])
    return d


def violations(diff: dict[str, float]) -> list[str]:
    """Entries of ``diff`` above their tolerance."""
    tol = {**PIL_TOL, **METRIC_TOL}
    return [f"{k}: {diff[k]:.3g} > {t:.3g}" for k, t in tol.items() if diff[k] > t]


def sensitivity(build: Path = FW_BUILD) -> dict[str, dict[str, float]]:
    """Host float with every tanhf/powf moved by one ulp vs the plain host float build.

    Returns the differences for the upward pattern ("up"), each pseudo-random pattern
    ("seed N") and their per-entry maximum ("worst").
    """
    args = ("float", "--free-run", "--csv")
    plain = run_host(*args)
    out = {"up": compare(plain, run_host(*args, exe=build / "host-float-ulp-up" / "pamfw"))}
    for seed in SENSITIVITY_SEEDS:
        exe = build / "host-float-ulp-random" / "pamfw"
        run = run_host(*args, exe=exe, env={"PAM_ULP_SEED": str(seed)})
        out[f"seed {seed}"] = compare(plain, run)
    out["worst"] = {k: max(d[k] for d in out.values()) for k in out["up"]}
    return out


def fmt_diff(d: dict[str, float]) -> str:
    """One line of the differences."""
    return (
        f"z {d['z_m'] * 1e6:.3f} um, z_meas {d['z_meas_m'] * 1e6:.3f} um, p {d['p_Pa']:.1f}"
        f" Pa, valve {d['valve_V']:.3f} V, z_ref {d['z_ref_m']:.2g} m, max_dyn_err "
        f"{d['max_dyn_err_m'] * 1e6:.3f} um, static_err {d['static_err_m'] * 1e6:.3f} um; "
        f"{d['rows_differing']:.0f} of {d['rows']:.0f} rows differ"
    )


def _golden_on_target(gen: GeneratedDir, oracle: Oracle, build: Path) -> bool:
    """Part 1 of ``make pil``: print the verdict of :func:`check_pil`."""
    res = check_pil(gen, oracle.golden, build)
    p = res.properties
    print(
        f"PIL golden vectors on the Cortex-M4F (QEMU mps2-an386, float): "
        f"{p.get('records_passed', -1)} passed, {p.get('records_failed', -1)} failed, "
        f"exit status {p.get('qemu_exit', '-')}"
    )
    if res.status != "PASS":
        print(f"{res.status}: {res.message}\n{res.details}")
    return res.status == "PASS"


def _closed_loop(build: Path) -> bool:
    """Part 2 of ``make pil``: the fig5 firmware on the target vs the host, and the tolerance."""
    host = run_host("float", "--free-run", "--csv")
    target = run_target("--csv")
    print(f"PIL closed loop fig5: target {target.banner} {target.summary}")
    print(f"                      host   {host.banner} {host.summary}")
    diff = compare(host, target)
    bad = violations(diff)
    print(f"target vs host (float): {fmt_diff(diff)}")
    sens = sensitivity(build)
    print(f"1-ulp libm sensitivity, worst of {len(sens) - 1} patterns: {fmt_diff(sens['worst'])}")
    print("tolerance: " + ", ".join(f"{k} {v:g}" for k, v in {**PIL_TOL, **METRIC_TOL}.items()))
    ok = True
    if target.returncode != 0 or target.summary.get("faults", 1) != 0:
        print(f"target run failed: exit {target.returncode}")
        ok = False
    if bad:
        print("PIL closed loop OUTSIDE tolerance: " + "; ".join(bad))
        ok = False
    return ok


def main(argv: list[str] | None = None) -> int:
    """Command line entry point of ``make pil``: golden vectors, then the closed loop."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, default=FW_BUILD, help="the firmware build directory")
    ap.add_argument(
        "--generated", type=Path, default=ROOT / "generated", help="the firmware's generated C"
    )
    ap.add_argument("--params", help="its parameter file (default: the one its manifest names)")
    a = ap.parse_args(argv)
    gen = read_generated(a.generated)
    oracle = Oracle(load_params(params_for(gen, a.params)))
    ok = _golden_on_target(gen, oracle, a.build)
    ok = _closed_loop(a.build) and ok
    print("PIL: " + ("pass" if ok else "FAIL"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
