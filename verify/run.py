"""The sequence of ``pamgen verify``: staleness, SIL per precision, closed loop, PIL, static."""

from __future__ import annotations

import dataclasses
import inspect
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pamgen.verify.report import CheckResult, run_check
from pamgen.verify.staleness import GeneratedDir, check_staleness, params_for, read_generated
from pamgen.verify.static import check_static


@dataclass
class VerifyOptions:
    """Options of ``pamgen verify`` (see its ``--help``)."""

    generated: Path
    params: str | None = None
    precisions: tuple[str, ...] = ("double", "float")
    pil: bool = False
    static: bool = False
    cc: str | None = None
    cflags: str | None = None
    staleness: bool = True
    sil: bool = True
    build_dir: Path | None = None
    deviations: Path | None = None
    firmware: bool = True
    points: int = 10_000
    oracle: object | None = None


Report = Callable[[CheckResult], None]


def print_result(res: CheckResult, stream: object = None) -> None:
    """One line per check: status, name, message, time."""
    out = stream or sys.stdout
    print(f"{res.status:4}  {res.name:34} {res.message}  [{res.seconds:.1f} s]", file=out)


def sil_checks(
    gen: GeneratedDir,
    oracle: object,
    precision: str,
    tc: object,
    build_dir: Path,
    report: Report,
    closed_loop: bool = True,
    points: int = 10_000,
) -> list[CheckResult]:
    """Build the directory with the toolchain in one precision and run every SIL check.

    Parameters
    ----------
    gen : GeneratedDir
        The generated directory.
    oracle : Oracle
        The Python reference of its rig.
    precision : {"double", "float"}
        Real type.
    tc : Toolchain
        The user's compiler and flags.
    build_dir : Path
        Where the library goes.
    report : callable
        Called with each result as it is done.
    closed_loop : bool
        Run the closed-loop check too.
    points : int
        Seeded random points per kernel (at most; a kernel with a smaller default keeps it).

    Returns
    -------
    list of CheckResult
        Build, kernels, golden vectors, closed loop.
    """
    # here, not at the top: the checks and the build load CasADi, NumPy and the Python
    # reference (160 ms measured), which staleness alone or a bad --generated does not need
    from pamgen.codegen.cbuild import BuildError
    from pamgen.verify import kernels, steps
    from pamgen.verify.toolchain import build_sil, value_changing_flags

    results: list[CheckResult] = []

    risky = value_changing_flags(tc.cflags)

    def add(res: CheckResult) -> None:
        if risky and not res.passed and not res.skipped:
            res = dataclasses.replace(
                res,
                message=f"{res.message} (likely cause: {' '.join(risky)} lets the compiler "
                "change the arithmetic the checks compare; build without it, docs/verification.md)",
            )
        results.append(res)
        report(res)

    t0 = time.perf_counter()
    try:
        cc = build_sil(tc, gen.path, build_dir, precision, gen.prefix)
    except BuildError as exc:
        first = str(exc).splitlines()
        msg = next((ln for ln in first if "error" in ln), first[-1] if first else "")
        add(
            CheckResult(
                f"sil.{precision}.build",
                False,
                f"does not compile: {msg}",
                {"cflags": " ".join(tc.cflags)},
                str(exc),
                seconds=time.perf_counter() - t0,
            )
        )
        return results
    add(
        CheckResult(
            f"sil.{precision}.build",
            True,
            tc.describe(),
            {"compiler": tc.version, "target": tc.target, "cflags": " ".join(tc.cflags)},
            seconds=time.perf_counter() - t0,
        )
    )
    for fn in kernels.KERNEL_CHECKS:
        name = fn.__name__.removeprefix("check_")
        n_default = inspect.signature(fn).parameters.get("n")
        kw = {} if n_default is None else {"n": min(points, n_default.default)}
        add(
            run_check(
                f"sil.{precision}.{name}", lambda fn=fn, kw=kw: fn(cc, oracle, precision, **kw)
            )
        )
    vectors = oracle.golden
    got: dict = {}

    def golden_run() -> CheckResult:
        got.update(steps.c_run_golden(cc, vectors, oracle.prm, oracle.gains))
        return steps.check_golden_trajectory(cc, vectors, oracle, precision, got)

    add(run_check(f"sil.{precision}.step_trajectory", golden_run))
    if got:
        add(
            run_check(
                f"sil.{precision}.step_nonfinite",
                lambda: steps.check_golden_nonfinite(cc, vectors, precision, got),
            )
        )
    if closed_loop:
        add(
            run_check(
                f"closed_loop.{precision}", lambda: steps.check_closed_loop(cc, oracle, precision)
            )
        )
    return results


def verify(opts: VerifyOptions, report: Report = print_result) -> list[CheckResult]:
    """Run the checks of ``pamgen verify``.

    Parameters
    ----------
    opts : VerifyOptions
        What to check.
    report : callable
        Called with each result as it is done.

    Returns
    -------
    list of CheckResult
        Every check, in order.

    Raises
    ------
    VerifyInputError
        Bad input (no generated directory, no parameter file, a cross compiler).
    """
    # here, not at the top: parameter loading imports NumPy (100 ms measured), which a bad
    # --generated (exit 2) does not need
    from pamgen.core.resources import cache_dir
    from pamgen.model.param_io import load_params

    gen = read_generated(opts.generated)
    params_path = params_for(gen, opts.params)
    params = load_params(params_path)
    tc = None
    if opts.sil:
        from pamgen.verify.toolchain import resolve_toolchain  # (with the SIL checks, above)

        tc = resolve_toolchain(opts.cc, opts.cflags)  # a cross compiler is refused up front
    results: list[CheckResult] = []

    def add(res: CheckResult) -> None:
        results.append(res)
        report(res)

    if opts.staleness:
        add(run_check("staleness.regeneration", lambda: check_staleness(gen, params_path)))
    oracle = opts.oracle
    if oracle is None and (opts.sil or opts.pil):
        from pamgen.verify.golden import Oracle  # CasADi's reference: 116 ms, only for SIL/PIL

        oracle = Oracle(params)
    build_dir = opts.build_dir or cache_dir("verify")
    if opts.sil:
        for precision in opts.precisions:
            results += sil_checks(gen, oracle, precision, tc, build_dir, report, points=opts.points)
    if opts.pil:
        # deferred, like the imports of the SIL checks: pamgen.verify.pil imports the Python
        # reference (CasADi: 0.25-0.5 s measured), which a bad --generated (exit 2 in 0.3 s)
        # does not need
        from pamgen.verify.pil import check_pil

        add(run_check("pil.m4f.golden", lambda: check_pil(gen, oracle.golden, build_dir)))
    if opts.static:
        for res in check_static(gen.path, opts.deviations, include_firmware=opts.firmware):
            add(res)
    return results


def summary(results: list[CheckResult]) -> str:
    """The closing line ``N passed, N failed`` (``, N skipped`` when some were skipped)."""
    passed = sum(1 for r in results if r.status == "PASS")
    failed = sum(1 for r in results if r.status == "FAIL")
    skipped = sum(1 for r in results if r.status == "SKIP")
    line = f"{passed} passed, {failed} failed"
    return line + (f", {skipped} skipped" if skipped else "")
