"""Before/after table of issue 9: the closed loop under the events the issue lists.

Runs each event through :class:`pamgen.sim.events.EventLoop` (the closed-loop harness with the
generated controller + model-consistent truth, 1 kHz, 200 Pa noise, 1 um encoder) for the
current controller and, with ``--before COMMIT``, for the generated C of an earlier commit (its
default parameters and gains, run by the event harness of its time, ``event_loop.c``), and
prints a Markdown table::

    .venv/bin/python -m benchmarks.robustness_table --before 4f5b8df
"""

from __future__ import annotations

import argparse
import ctypes
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.core.resources import reference_params_file
from pamgen.model.param_io import load_params
from pamgen.model.parameters import flatten, runtime_fields
from pamgen.model.truth.plant import equilibrium_state, pressure_noise
from pamgen.sim.events import EventLoop, hold
from pamgen.sim.harness import c_fields

N = 5000
T_EV = 1.0
#: the event harness before the one closed-loop harness replaced it (its API never changed),
#: for a commit that predates it; a later commit's own one is taken from that commit
EVENT_HARNESS = ("sim/csim/event_loop.c", "codegen/csim/event_loop.c")
LAST_EVENT_HARNESS = "38a5491:sim/csim/event_loop.c"


class _Config(ctypes.Structure):  # pam_ev_config_t of event_loop.c
    _fields_ = [
        *c_fields(ctypes.c_double, "sample_period_s", "spool_tau_s", "encoder_res_m"),
        *c_fields(ctypes.c_int, "substeps", "n_steps"),
    ]


class _Inputs(ctypes.Structure):  # pam_ev_inputs_t of event_loop.c
    _fields_ = c_fields(
        ctypes.c_void_p, "ref", "mass_kg", "z_offset_m", "p_override_Pa", "p_noise_Pa",
        "poison_state",
    )  # fmt: skip


def _git_show(spec: str) -> bytes | None:
    res = subprocess.run(["git", "show", spec], capture_output=True, check=False)
    return res.stdout if res.returncode == 0 else None


def _events(P):
    """(row, case label, kwargs for the run, time the event ends, s)."""
    x0 = equilibrium_state(P, 0.15)
    out = []
    for z in (0.10, 0.15, 0.25):
        for d in (6, 8, 10, 12, 15, 18, 21, 24, 27, 30, 40, 60, 100, -20, -50):
            zo = np.zeros(N)
            zo[1000] = d * 1e-3
            out.append(
                (
                    "encoder glitch 6..30, 100, -50 mm (45 cases)",
                    f"{d} mm at {z}",
                    {"z": z, "z_offset_m": zo},
                    T_EV,
                )
            )
    for z, d, dur in ((0.15, 5, 20), (0.12, 7, 45), (0.20, -5, 57), (0.18, 20, 13), (0.2, -16, 14)):
        zo = np.zeros(N)
        zo[1000 : 1000 + dur] = d * 1e-3
        out.append(
            (
                "encoder glitch lasting 13..57 ms, 5..20 mm (5 cases)",
                f"{d} mm {dur} ms at {z}",
                {"z": z, "z_offset_m": zo},
                T_EV + dur * 1e-3,
            )
        )
    ref = hold(0.15, N)
    ref[1000, 1] = 2.0
    out.append(("reference velocity sample 2 m/s", "", {"ref": ref}, T_EV))
    for d in (10e-3, -5e-3):
        ref = hold(0.15, N)
        ref[1000:, 0] += d
        out.append(
            ("reference step 10 mm / -5 mm, no planner", f"{d * 1e3:g} mm", {"ref": ref}, T_EV)
        )
    pov = np.full(N, np.nan)
    pov[1000:1050] = 1e6
    out.append(("pressure stuck at 1e6 Pa for 50 ms", "", {"p_override_Pa": pov}, 1.05))
    for dp in (-2e5, -1e5, -0.5e5, 0.5e5, 1e5, 2e5):
        x = x0.copy()
        x[0] += dp
        out.append(
            ("pam_ctrl_init 0.5-2 bar off equilibrium", f"{dp / 1e5:+g} bar", {"x0": x}, 0.0)
        )
    for what in ("valve gain x0.5", "spool lag 15 ms"):
        ref = hold(0.15, N)
        ref[1000:, 0] += 0.01
        out.append((f"{what} (hold, then a 10 mm step)", what, {"ref": ref, "plant": what}, T_EV))
    out.append(("50 kg on the 90 kg controller", "", {"plant": "50 kg"}, 0.0))
    ref = hold(0.15, N)
    ref[1000, 1] = 7e27
    out.append(("reference velocity sample 7e27 m/s", "", {"ref": ref}, T_EV))
    return out


class _OldLoop:
    """The event harness compiled against an earlier commit's generated C (default params)."""

    def __init__(self, commit: str, work: Path) -> None:
        gen = work / "gen"
        gen.mkdir(parents=True)
        names = subprocess.run(
            ["git", "ls-tree", "--name-only", f"{commit}:generated"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        for n in names:
            if n.endswith((".c", ".h")):
                (gen / n).write_bytes(
                    subprocess.run(
                        ["git", "show", f"{commit}:generated/{n}"], capture_output=True, check=True
                    ).stdout
                )
        own = (_git_show(f"{commit}:{p}") for p in EVENT_HARNESS)
        harness = next((b for b in own if b is not None), None) or _git_show(LAST_EVENT_HARNESS)
        source = work / "event_loop.c"
        source.write_bytes(harness or b"")
        lib = work / "libold.so"
        compile_c(
            [source, *sorted(gen.glob("*.c"))], lib, "double", include=[gen], extra=["-Wno-error"]
        )
        self.dll = ctypes.CDLL(str(lib))
        self.ncol = self.dll.pam_ev_ncol()
        self.old_fields = [
            f.dotted
            for f in runtime_fields()
            if not f.dotted.startswith("sensors.") and "range_return" not in f.dotted
        ]

    def run(self, P, truth, x0, ref, **kw):
        vec = dict(zip([f.dotted for f in runtime_fields()], flatten(P), strict=True))
        tvec = dict(zip([f.dotted for f in runtime_fields()], flatten(truth), strict=True))
        prm = np.array([vec[k] for k in self.old_fields])
        tprm = np.array([tvec[k] for k in self.old_fields])
        gains = np.array((ctypes.c_double * 40).in_dll(self.dll, "pam_default_gains")[:40])
        n = len(ref)
        arrs = [
            np.ascontiguousarray(ref, float),
            np.full(n, truth.load.mass_kg),
            kw.get("z_offset_m", np.zeros(n)),
            kw.get("p_override_Pa", np.full(n, np.nan)),
            pressure_noise(n, 200.0, 1),
            np.zeros(n),
        ]
        arrs = [np.ascontiguousarray(a, float) for a in arrs]
        inp = _Inputs(*(a.ctypes.data for a in arrs))
        cfg = _Config(1e-3, kw.get("spool_tau_s", 3e-3), 1e-6, 10, n)
        rec = np.zeros((n, self.ncol))
        x = np.ascontiguousarray(x0, float)
        self.dll.pam_ev_run(
            *(ctypes.c_void_p(a.ctypes.data) for a in (prm, gains, tprm)),
            ctypes.byref(cfg),
            ctypes.c_void_p(x.ctypes.data),
            ctypes.byref(inp),
            ctypes.c_void_p(rec.ctypes.data),
        )
        # columns: t z zdot p u_spool zmeas pmeas valve status diag[8] (dist_est at 9+6)
        return rec


def _figures(rec_z, ref_z, status, fdis, t, t_end):
    e = rec_z - ref_z
    after = t >= t_end - 1e-12
    bad = np.nonzero(after & (np.abs(e) > 50e-6))[0]
    settle = 0.0 if bad.size == 0 else (np.inf if bad[-1] == len(t) - 1 else t[bad[-1] + 1] - t_end)
    sat = (status.astype(int) & 1) != 0
    faults = int(np.sum((status.astype(int) & 28) != 0))
    return {
        "settle_s": settle,
        "max_err_mm": 1e3 * np.abs(e).max(),
        "sat_end": bool(sat[-500:].any()),
        "fdis_max_N": float(np.abs(fdis).max()),
        "faults": faults,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--before", metavar="COMMIT", help="also measure this commit's generated C")
    args = ap.parse_args()
    P = load_params(reference_params_file())
    new = EventLoop(P)
    tmp = Path(tempfile.mkdtemp())
    old = _OldLoop(args.before, tmp) if args.before else None
    rows: dict[str, list[tuple[dict, dict | None]]] = {}
    t = np.arange(N) * 1e-3
    for row, _label, kw, t_end in _events(P):
        z = kw.get("z", 0.15)
        ref = kw.get("ref", hold(z, N))
        truth, tau = P, 3e-3
        plant = kw.get("plant")
        if plant == "valve gain x0.5":
            truth = P.replace(valve__area_gain_m2_per_V=0.5 * P.valve.area_gain_m2_per_V)
        elif plant == "spool lag 15 ms":
            tau = 15e-3
        elif plant == "50 kg":
            truth = P.replace(load__mass_kg=50.0)
        x0 = kw.get("x0", equilibrium_state(truth, z))
        extra = {k: kw[k] for k in ("z_offset_m", "p_override_Pa") if k in kw}
        r = new.run(
            truth, x0, ref, spool_tau_s=tau, p_noise_Pa=pressure_noise(N, 200.0, 1), **extra
        )
        f_new = _figures(r.col("z_m"), ref[:, 0], r.col("status"), r.col("dist_est_N"), t, t_end)
        f_old = None
        if old:
            rec = old.run(P, truth, x0, ref, spool_tau_s=tau, **extra)
            f_old = _figures(rec[:, 1], ref[:, 0], rec[:, 8], rec[:, 9 + 6], t, t_end)
        rows.setdefault(row, []).append((f_new, f_old))

    def cell(fs: list[dict]) -> str:
        ok = sum(1 for f in fs if f["settle_s"] <= 2.0 and not f["sat_end"])
        worst = max(f["max_err_mm"] for f in fs)
        fd = max(f["fdis_max_N"] for f in fs)
        faults = max(f["faults"] for f in fs)
        ts = max(f["settle_s"] for f in fs)
        return (
            f"{ok}/{len(fs)} settle (slowest {ts:.2f} s); max |e| {worst:.3g} mm; "
            f"|F_dis| <= {fd:.3g} N; {faults} fault samples"
        )

    print("| event | before | after |\n|---|---|---|")
    for row, pairs in rows.items():
        before = cell([p[1] for p in pairs]) if old else "-"
        print(f"| {row} | {before} | {cell([p[0] for p in pairs])} |")


if __name__ == "__main__":
    main()
