"""The invariant of a hostile parameter file, checked in-process: exit 0 and usable, or exit 2.

:func:`run_cli` calls ``pamgen.cli.main.main`` in this process (stdout/stderr captured, a thread
with a timeout so that a hang is seen as a hang).  :func:`classify` turns one ``pamgen gains
--json`` run into an outcome:

* ``clean``: exit 2 with ``error:`` and at least one ``- key: rule`` line, no traceback;
* ``usable``: exit 0 with valid JSON (no NaN/Infinity) and every gain finite;
* ``traceback``: any other exception or exit code;
* ``hang``: no answer within the timeout;
* ``silent``: exit 0 but the output is unusable (invalid JSON, a non-finite gain), or
  ``generate`` / the compilers / the closed-loop smoke run fail on a file ``gains`` accepted.

:func:`check_generation` is the expensive half for a usable file: ``pamgen generate``, both
precisions compiled with the strict flags and a closed-loop hold of the generated controller
on the generated truth plant (valve command finite and within limits, state finite).

Only the standard library and ``pamgen.cli.main`` are used, so ``tools/hostile_report.py`` can run
this against an older pamgen too.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path

STRICT = (
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wshadow",
    "-Werror",
)

#: closed-loop hold of the generated controller on the generated truth plant (both builds)
SMOKE_C = r"""
#include <math.h>
#include <stdio.h>
#include "pam_controller.h"
#include "pam_plant.h"

static pam_real area(const pam_params_t *p, pam_real z)
{
    pam_real a = PAM_R(0.0);
    int i;
    for (i = 5; i >= 0; --i) {
        a = a * z + p->muscle_area_coeffs[i];
    }
    return a;
}

int main(void)
{
    const pam_params_t *prm = &pam_default_params;
    pam_gains_t g;
    pam_state_t st;
    pam_meas_t y;
    pam_ref_t r = {PAM_R(0.0), PAM_R(0.0), PAM_R(0.0), PAM_R(0.0)};
    pam_output_t out;
    pam_real x[4], xn[4];
    const pam_real ts = prm->controller_sample_period_s;
    const pam_real z = PAM_R(0.5) * (prm->controller_z_min_m + prm->controller_z_max_m);
    const pam_real w = prm->load_mass_kg * prm->load_gravity_m_per_s2;
    int k, n = 2000;

    pam_gains_compute(prm, &g);
    for (k = 0; k < PAM_N_GAINS; ++k) {
        if (!isfinite(((const pam_real *)&g)[k])) {
            printf("gain %d not finite\n", k);
            return 3;
        }
    }
    x[0] = prm->gas_ambient_pressure_Pa + w / area(prm, z);
    x[1] = z;
    x[2] = PAM_R(0.0);
    x[3] = prm->valve_safe_voltage_V;
    r.z_m = z;
    y.z_m = x[1];
    y.p_Pa = x[0];
    (void)pam_ctrl_init(prm, &g, &y, &r, 0u, &st);
    for (k = 0; k < n; ++k) {
        int i;
        y.z_m = x[1];
        y.p_Pa = x[0];
        (void)pam_ctrl_step(prm, &g, &st, &y, &r, &out);
        if (!(out.valve_V >= prm->valve_voltage_min_V && out.valve_V <= prm->valve_voltage_max_V)) {
            printf("step %d: valve %g V outside the limits\n", k, (double)out.valve_V);
            return 4;
        }
        for (i = 0; i < PAM_N_STATE; ++i) {
            if (!isfinite(((const pam_real *)&st)[i])) {
                printf("step %d: state %d not finite\n", k, i);
                return 5;
            }
        }
        pam_truth_rk4_step(prm, x, out.valve_V, prm->load_mass_kg, PAM_R(0.003), ts, xn);
        for (i = 0; i < 4; ++i) {
            x[i] = xn[i];
        }
    }
    printf("ok z = %g m\n", (double)x[1]);
    return 0;
}
"""


@dataclass(frozen=True)
class CliResult:
    """One in-process CLI run."""

    code: int | None  # None: hang
    stdout: str
    stderr: str
    exception: str = ""


def run_cli(argv: list[str], timeout: float = 60.0) -> CliResult:
    """``pamgen.cli.main.main(argv)`` in a thread with captured output; ``code`` None on a hang."""
    from pamgen.cli.main import main

    box: dict[str, object] = {}
    out, err = io.StringIO(), io.StringIO()

    def target() -> None:
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                box["code"] = main(argv)
        except SystemExit as exc:  # argparse
            box["code"] = exc.code if isinstance(exc.code, int) else 1
        except BaseException as exc:  # noqa: BLE001 - the outcome to classify
            box["exc"] = f"{type(exc).__name__}: {str(exc)[:200]}"

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout)
    if t.is_alive():
        return CliResult(None, "", "", "hang")
    if "exc" in box:
        return CliResult(1, out.getvalue(), err.getvalue(), str(box["exc"]))
    return CliResult(int(box["code"]), out.getvalue(), err.getvalue())  # type: ignore[arg-type]


def _strict_json(text: str) -> object:
    def refuse(name: str) -> object:
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def _finite(x: object) -> bool:
    if isinstance(x, list):
        return all(_finite(v) for v in x)
    return isinstance(x, int | float) and math.isfinite(x)


def classify(res: CliResult) -> tuple[str, str]:
    """Outcome of ``pamgen gains --json`` and a one-line reason."""
    if res.code is None:
        return "hang", "no answer"
    if res.exception:
        return "traceback", res.exception
    if res.code == 2:
        lines = res.stderr.splitlines()
        errs = [ln for ln in lines if ln.startswith("error: ")]
        items = [ln for ln in lines if ln.startswith("  - ")]
        if (
            errs
            and "Traceback" not in res.stderr
            and (items or "--" in errs[0] or "argument" in errs[0])
        ):
            return "clean", (items[0].strip() if items else errs[0])[:160]
        return "traceback", f"exit 2 without a clear message: {res.stderr[:160]!r}"
    if res.code != 0:
        return "traceback", f"exit {res.code}: {res.stderr[-160:]!r}"
    try:
        rep = _strict_json(res.stdout)
    except ValueError as exc:
        return "silent", f"invalid JSON: {exc}"
    if not isinstance(rep, dict):
        return "silent", "JSON is not an object"
    bad = [
        k for k in ("K", "V", "H", "obs_phi", "obs_gamma", "vel_gain") if not _finite(rep.get(k))
    ]
    if bad:
        return "silent", f"non-finite gains {', '.join(bad)}"
    return "usable", "gains finite"


def margin_refusal(res: CliResult) -> bool:
    """``generate`` refused the file cleanly because its loop breaks a margin bound."""
    return (
        res.code == 2
        and not res.exception
        and classify(res)[0] == "clean"
        and "breaks a margin bound" in res.stderr
    )


#: smallest normal single-precision number
_FLT_MIN = 1.1754943508222875e-38


def subnormal_float_literals(out: Path) -> list[str]:
    """Literals ``<P>_R(x)`` of the generated files that the float build holds as subnormals.

    (A literal that becomes exactly zero or overflows is a compiler error under ``-Werror``;
    a subnormal one compiles silently and loses its precision.)
    """
    import re

    lit = re.compile(r"[A-Z][A-Z0-9_]*_R\(([0-9.eE+-]+)\)")
    bad = []
    for f in sorted(out.glob("*.[ch]")):
        for m in lit.finditer(f.read_text(encoding="utf-8")):
            x = abs(float(m.group(1)))
            if 0.0 < x < _FLT_MIN:
                bad.append(f"{f.name}: {m.group(1)}")
    return bad


def check_generation(params: Path, work: Path, timeout: float = 120.0) -> tuple[str, str]:
    """``generate`` + strict compile in both precisions + a closed-loop smoke run.

    Returns
    -------
    tuple of str
        ``("usable", ...)``, ``("clean", ...)`` when generate refuses with exit 2 (the gains
        command accepted it: the caller decides), ``("silent", reason)`` or
        ``("traceback", reason)``.
    """
    out = work / "gen"
    res = run_cli(["generate", "--params", str(params), "--out", str(out)], timeout)
    if margin_refusal(res):  # the margin gate (issue 27): this check is about the code itself
        res = run_cli(
            ["generate", "--params", str(params), "--out", str(out), "--warn-margins"], timeout
        )
    kind, why = classify(res) if res.code != 0 else ("ok", "")
    if kind != "ok":
        return kind, f"generate: {why}"
    tiny = subnormal_float_literals(out)
    if tiny:
        return "silent", f"literal(s) subnormal in the float build: {', '.join(tiny[:3])}"
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return "usable", "generated (no C compiler to check further)"
    (work / "smoke.c").write_text(SMOKE_C, encoding="utf-8")
    srcs = [str(p) for p in sorted(out.glob("*.c"))]
    for prec, flags in (("double", []), ("float", ["-DPAM_USE_FLOAT"])):
        exe = work / f"smoke_{prec}"
        cmd = [
            cc,
            *STRICT,
            "-O1",
            *flags,
            f"-I{out}",
            str(work / "smoke.c"),
            *srcs,
            "-o",
            str(exe),
            "-lm",
        ]
        try:
            comp = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=timeout)
        except subprocess.TimeoutExpired:
            return "hang", f"{prec} build did not finish in {timeout:.0f} s"
        if comp.returncode != 0:
            first = next(
                (ln for ln in comp.stderr.splitlines() if "error" in ln), comp.stderr[:160]
            )
            return "silent", f"{prec} build fails: {first.strip()[:160]}"
        try:
            run = subprocess.run(
                [str(exe)], capture_output=True, text=True, check=False, timeout=timeout
            )
        except subprocess.TimeoutExpired:
            return "hang", f"{prec} closed loop did not finish in {timeout:.0f} s"
        if run.returncode != 0:
            return "silent", f"{prec} closed loop: {run.stdout.strip()[:160]}"
    return "usable", "generated, both builds compile, closed-loop hold finite and within limits"
