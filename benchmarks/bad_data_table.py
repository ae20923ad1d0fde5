"""Issue 27's identification inputs that cannot work: what ``pamgen identify`` does with each.

Every case is a copy of ``data/example_rig`` with one defect, or a dataset the independent plant
simulates with one (pressure noise 20 kPa; logged at 50 times the example's rates), cached in
``pamgen.core.resources.cache_dir("bench_bad_data")``.  Each runs ``pamgen identify`` in a
child process (``PYTHONPATH`` = ``--pythonpath`` for another pamgen: the "before") and is
classed:

* ``traceback``: a Python traceback on stderr;
* ``error``: exit 2 with ``error:`` naming a file;
* ``warned``: exit 0 with warnings (listed);
* ``silent wrong``: exit 0, an identified value beyond its aim, no warning naming it;
* ``ok``: exit 0, every value within its aim, no warning.

Usage::

    .venv/bin/python -m benchmarks.bad_data_table [--pythonpath DIR] [--case ID]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.core.resources import example_data_dir, reference_params_file
from pamgen.identify.dataset_cache import cached_dataset
from pamgen.identify.io import write_csv
from pamgen.identify.simulated_data import (
    MOTION,
    Imperfections,
    Sizes,
    area_rows,
    truth_vector,
    valve_rows,
    write_dataset,
)

EXAMPLE = example_data_dir()
TRUTH = EXAMPLE / "true_params.toml"
#: the aims an identified value is judged by (docs/identification.md)
AIMS = {"A": 5e-3, "fc": 0.10, "c": 5e-3, "u0": 5e-3, "h": 5e-3}
SPARSE_BYTES = 16 << 30


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines(keepends=True)


def _copy(d: Path) -> Path:
    out = d / "data"
    shutil.copytree(EXAMPLE, out)
    return out


def _empty_rows(d: Path) -> Path:
    out = _copy(d)
    for name in ("area.csv", "valve.csv", "friction.csv"):
        ln = _lines(out / name)
        width = ln[2].count(",")
        for k in (2000, 500, 5):  # one among the first rows (main's second parser read those)
            ln.insert(k, "," * width + "\n")
        (out / name).write_text("".join(ln), encoding="utf-8")
    return out


def _interleave(path: Path) -> None:
    ln = _lines(path)
    head = [x for x in ln if x.startswith("#")] + [
        ln[[not x.startswith("#") for x in ln].index(True)]
    ]
    rows = ln[len(head) :]
    by_run: dict[str, list[str]] = {}
    for r in rows:
        by_run.setdefault(r.split(",", 1)[0], []).append(r)
    groups = list(by_run.values())
    mixed = []
    for k in range(max(len(g) for g in groups)):
        mixed += [g[k] for g in groups if k < len(g)]
    path.write_text("".join(head + mixed), encoding="utf-8")


def _interleaved(d: Path) -> Path:
    out = _copy(d)
    for name in ("area.csv", "valve.csv", "friction.csv"):
        _interleave(out / name)
    return out


def _column_scaled(name: str, col: str, factor: float) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        out = _copy(d)
        ln = _lines(out / name)
        start = next(i for i, x in enumerate(ln) if not x.startswith("#"))
        cols = ln[start].strip().split(",")
        j = cols.index(col)
        for i in range(start + 1, len(ln)):
            cells = ln[i].rstrip("\n").split(",")
            cells[j] = f"{float(cells[j]) * factor:.6g}"
            ln[i] = ",".join(cells) + "\n"
        (out / name).write_text("".join(ln), encoding="utf-8")
        return out

    return make


def _sparse(name: str) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        out = _copy(d)
        with (out / name).open("r+b") as fh:
            fh.truncate(SPARSE_BYTES)
        return out

    return make


def _heavier_rig(d: Path) -> Path:
    """friction.csv with a 30 kg heavier rig's moves down appended (load_kg unchanged)."""
    out = _copy(d)
    t = tomllib.loads(TRUTH.read_text(encoding="utf-8"))
    area, p0 = t["muscle"]["area_coeffs"], t["gas"]["ambient_pressure_Pa"]
    ln = _lines(out / "friction.csv")
    start = next(i for i, x in enumerate(ln) if not x.startswith("#"))
    rows = [x.rstrip("\n").split(",") for x in ln[start + 1 :]]
    last = max(int(r[0]) for r in rows)
    extra = []
    down = {r[0] for r in rows if int(r[0]) % 2 == 0}  # the example's even runs move down
    for r in (r for r in rows if r[0] in down):
        z, p = float(r[2]), float(r[3])
        dp = 30.0 * 9.81 / npoly.polyval(z, area)  # the heavier trolley's extra weight
        extra.append(f"{int(r[0]) + last},{r[1]},{r[2]},{p + dp:.1f},{r[4]}\n")
    del p0
    (out / "friction.csv").write_text("".join(ln) + "".join(extra), encoding="utf-8")
    return out


def _cached(name: str, build: Callable[[Path], None]) -> Callable[[Path], Path]:
    return lambda _d: cached_dataset("bench_bad_data", name, build, TRUTH)


def _noisy(out: Path) -> None:
    # no friction moves: the supervised controller stops them on a 20 kPa noisy sensor
    no_friction = Sizes(friction_loads_kg=())
    write_dataset(
        out, TRUTH, reference_params_file(), Imperfections(pressure_noise_Pa=2.0e4), no_friction
    )


def _fast(out: Path) -> None:
    """The example's experiments logged at 50 times its rates (area 5 kHz, valve 10 kHz)."""
    imp = Imperfections()
    sizes = Sizes(ramp_rate_Hz=5000.0, valve_rate_Hz=10000.0, friction_loads_kg=())
    rig = truth_vector(TRUTH, imp)
    out.mkdir(parents=True)
    fmt = ("%d", "%.6f", "%.6f", "%.1f", "%.1f")
    write_csv(out / "area.csv", MOTION, area_rows(rig, imp, sizes, 20261316), ["area"], fmt)
    write_csv(
        out / "valve.csv",
        ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3"),
        valve_rows(rig, imp, sizes, 20261218),
        ["valve"],
        ("%d", "%.6f", "%.3f", "%.1f", "%.6g"),
    )
    shutil.copy(EXAMPLE / "volume.csv", out / "volume.csv")
    shutil.copy(TRUTH, out / "true_params.toml")


CASES: dict[str, tuple[str, Callable[[Path], Path]]] = {
    "empty_rows": ("rows of empty cells in area, valve and friction.csv", _empty_rows),
    "interleaved": ("the runs' rows interleaved in every file", _interleaved),
    "valve_mV": ("valve voltage in mV", _column_scaled("valve.csv", "U_V", 1000.0)),
    "valve_ms": ("valve time in ms", _column_scaled("valve.csv", "t_s", 1000.0)),
    "sparse_area": ("16 GiB sparse area.csv", _sparse("area.csv")),
    "sparse_volume": ("16 GiB sparse volume.csv", _sparse("volume.csv")),
    "noise_20kPa": ("20 kPa of pressure noise (independent plant)", _cached("noise20k", _noisy)),
    "heavier_rig": ("friction.csv with a 30 kg heavier rig's moves down appended", _heavier_rig),
    "rate_50x": (
        "logged at 50x the example's rates (area 5 kHz, valve 10 kHz)",
        _cached("rate50x", _fast),
    ),
}


def _errors(out: Path, truth: Path) -> dict[str, float]:
    p, t = tomllib.loads(out.read_text()), tomllib.loads(truth.read_text())
    z = np.linspace(p["controller"]["z_min_m"], p["controller"]["z_max_m"], 201)
    a = npoly.polyval(z, p["muscle"]["area_coeffs"]) / npoly.polyval(z, t["muscle"]["area_coeffs"])
    return {
        "A": float(np.max(np.abs(a - 1.0))),
        "fc": abs(p["load"]["coulomb_friction_N"] / t["load"]["coulomb_friction_N"] - 1.0),
        "c": abs(p["valve"]["area_gain_m2_per_V"] / t["valve"]["area_gain_m2_per_V"] - 1.0),
        "u0": abs(p["valve"]["zero_shift_V"] - t["valve"]["zero_shift_V"]),
        "h": abs(p["valve"]["deadzone_halfwidth_V"] - t["valve"]["deadzone_halfwidth_V"]),
    }


#: address-space limit of a child: a pamgen without a size limit reads a 16 GiB sparse file
#: until memory runs out, which must not take the machine with it
CHILD_BYTES = 6 << 30


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (CHILD_BYTES, CHILD_BYTES))


def run_case(cid: str, pythonpath: str | None) -> str:
    """One case: its class and the first lines that say why."""
    what, make = CASES[cid]
    with tempfile.TemporaryDirectory() as tmp:
        d = make(Path(tmp))
        env = dict(os.environ, PYTHONPATH=pythonpath) if pythonpath else dict(os.environ)
        out = Path(tmp) / "out.toml"
        cmd = [sys.executable, "-m", "pamgen.cli.main", "identify", str(d), "--out", str(out)]
        t0 = time.perf_counter()
        # from the temporary directory: the repository's own pamgen/ would come first on
        # sys.path from its root and hide the --pythonpath one
        res = subprocess.run(
            cmd,
            capture_output=True,
            text=True,
            env=env,
            cwd=tmp,
            check=False,
            preexec_fn=_limit_memory,
        )
        wall = time.perf_counter() - t0
        err = res.stderr
        warns = [ln for ln in err.splitlines() if ln.startswith("warning: ")]
        if "Traceback" in err:
            last = [ln for ln in err.splitlines() if ln.strip()][-1]
            kind, why = "traceback", last
        elif res.returncode == 2:
            kind, why = "error", next(ln for ln in err.splitlines() if ln.startswith("error"))
        elif res.returncode != 0:
            kind, why = f"exit {res.returncode}", err[-200:]
        else:
            errs = _errors(out, d / "true_params.toml")
            beyond = [k for k, v in errs.items() if v > AIMS[k]]
            if beyond and not warns:
                kind = "silent wrong"
            else:
                kind = "warned" if warns else "ok"
            why = "; ".join(f"{k} {v:.3g}" for k, v in errs.items())
            why += (" beyond the aim: " + ", ".join(beyond)) if beyond else ""
        lines = "\n      ".join(
            re.sub(r"/tmp/\S+?/data/|/\S+/bench_bad_data/\S+?/", "", w)[:240] for w in warns[:6]
        )
        return f"{cid:14s} {kind:12s} {wall:6.1f} s  {what}: {why[:300]}" + (
            f"\n      {lines}" if warns else ""
        )


def main() -> int:
    """Print one line per case."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pythonpath", help="a directory with another pamgen (the 'before')")
    ap.add_argument("--case", action="append", help="only these cases")
    args = ap.parse_args()
    for cid in args.case or list(CASES):
        print(run_case(cid, args.pythonpath), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
