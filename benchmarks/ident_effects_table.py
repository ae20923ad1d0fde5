"""The table of docs/identification.md: what ``identify`` returns with single effects.

Generates (seeded, cached in the cache dir) the datasets of :mod:`pamgen.identify.simulated_data`:
clean, each effect of the imperfect dataset alone, all together; identifies each and prints the
errors against the known truth.  ``--pythonpath DIR`` runs the identification with another
checkout's code (e.g. main's, for a "before" column) in a subprocess.  ``--json FILE`` writes
every case's figures (tools/docs_sources.py, source ``ident_effects``).

Usage: ``.venv/bin/python -m benchmarks.ident_effects_table [--pythonpath DIR] [--json FILE]``
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

CASES: dict[str, dict[str, Any]] = {
    "clean": {},
    "hysteresis 3 %": {"hysteresis_fraction": 0.03},
    "offset +5 kPa": {"sensor_offset_Pa": 5000.0},
    "ISO 6358 b = 0.3": {"flow": "iso6358", "critical_ratio": 0.3},
    "all together": {
        "hysteresis_fraction": 0.03,
        "sensor_offset_Pa": 5000.0,
        "flow": "iso6358",
        "critical_ratio": 0.3,
    },
}


def datasets() -> dict[str, Path]:
    """Generate (or find) every case's dataset."""
    from pamgen.core.resources import cache_dir, example_data_dir, reference_params_file
    from pamgen.identify.simulated_data import Imperfections, write_dataset
    from pamgen.model import param_io, parameters
    from pamgen.model.derivation_cache import sources_digest

    truth, base = example_data_dir() / "true_params.toml", reference_params_file()
    # a dataset is kept for the sources it was written by: the independent plant, the
    # experiments' simulation, both parameter files and the parameter schema (a stale one
    # cannot be read back)
    import pamgen.identify.simulated_data
    import pamgen.sim.rig

    rig_dir = Path(pamgen.sim.rig.__file__).parent
    sources = [truth, base, *sorted(rig_dir.rglob("*.py")), *sorted(rig_dir.rglob("*.c"))]
    sources += [Path(param_io.__file__), Path(parameters.__file__)]
    sources += [Path(pamgen.identify.simulated_data.__file__)]
    # ... and the controller the friction moves run (the generator's layers)
    from pamgen.codegen.generate import GENERATION_LAYERS, source_digest

    layers = "".join(source_digest(f) for f in GENERATION_LAYERS).encode()
    stamp = hashlib.sha256(sources_digest(sources) + layers).hexdigest()[:12]
    out = {}
    for name, kw in CASES.items():
        tag = "-".join(f"{k}={v}" for k, v in sorted(kw.items())) or "clean"
        d = cache_dir("ident_effects") / f"{tag.replace(' ', '')}-{stamp}"
        if not (d / "friction.csv").exists():
            write_dataset(
                d,
                truth,
                base,
                Imperfections(**kw),
            )
        out[name] = d
    return out


def identify(d: Path) -> dict[str, Any]:
    """Identify one dataset and measure the errors against its truth."""
    from pamgen.core.resources import reference_params_file
    from pamgen.identify import identify_dir
    from pamgen.model.param_io import load_params

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ident = identify_dir(d, load_params(reference_params_file()))
    tp = load_params(d / "true_params.toml")
    eff = tomllib.loads((d / "true_effects.toml").read_text())["effects"]
    p = ident.params
    zz = np.linspace(p.controller.z_min_m, p.controller.z_max_m, 401)
    a_err = npoly.polyval(zz, p.muscle.area_coeffs) / npoly.polyval(zz, tp.muscle.area_coeffs) - 1
    ev = getattr(ident, "effect_values", dict)()
    failed = [f.name for f in getattr(ident, "findings", []) if not f.ok]
    return {
        "A_max_err_pct": 100 * float(np.max(np.abs(a_err))),
        "A_err_zmin_pct": 100 * float(a_err[0]),
        "fc_N": p.load.coulomb_friction_N,
        "fc_true_N": tp.load.coulomb_friction_N,
        "hys": ev.get("effects.hysteresis_fraction"),
        "hys_true": eff["hysteresis_fraction"],
        "offset_Pa": ev.get("effects.pressure_offset_Pa"),
        "offset_true_Pa": eff["pressure_offset_Pa"],
        "flow": ev.get("effects.valve_flow", "saint-venant (only)"),
        "critical_ratio": ev.get("effects.valve_critical_ratio"),
        "c_err_pct": 100 * (p.valve.area_gain_m2_per_V / tp.valve.area_gain_m2_per_V - 1),
        "u0_err_mV": 1e3 * (p.valve.zero_shift_V - tp.valve.zero_shift_V),
        "h_err_mV": 1e3 * (p.valve.deadzone_halfwidth_V - tp.valve.deadzone_halfwidth_V),
        "warnings": len(caught),
        "failed_checks": failed,
        "checks": len(getattr(ident, "findings", [])),
        "area_rms_N_over_noise": next(
            (f.value for f in getattr(ident, "findings", []) if f.name == "area.size"), None
        ),
    }


def _fmt(r: dict[str, Any]) -> str:
    hys = "-" if r["hys"] is None else f"{100 * r['hys']:.3f} %"
    off = "-" if r["offset_Pa"] is None else f"{r['offset_Pa'] / 1e3:+.3f} kPa"
    fc_err = 100 * (r["fc_N"] / r["fc_true_N"] - 1)
    return (
        f"A max {r['A_max_err_pct']:.3f} % (z_min {r['A_err_zmin_pct']:+.2f} %) | "
        f"f_c {r['fc_N']:.2f} N ({fc_err:+.1f} %) | hys {hys} | offset {off} | "
        f"flow {r['flow']} | c {r['c_err_pct']:+.2f} %, u0 {r['u0_err_mV']:+.1f} mV, "
        f"h {r['h_err_mV']:+.1f} mV | warnings {r['warnings']}"
        + (f" [{', '.join(r['failed_checks'])}]" if r["failed_checks"] else "")
    )


def main() -> int:
    """Print the table (see the module docstring)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--pythonpath", help="identify with this code (a subprocess)")
    ap.add_argument("--json", type=Path, help="write every case's figures here")
    ap.add_argument("--identify-json", nargs="*", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.identify_json is not None:
        print(json.dumps({d: identify(Path(d)) for d in args.identify_json}))
        return 0
    ds = datasets()
    if args.pythonpath:
        env = {**os.environ, "PYTHONPATH": args.pythonpath}
        code = (
            "import sys, json; sys.argv = ['x', '--identify-json', *sys.argv[1:]];"
            "from benchmarks.ident_effects_table import main; main()"
        )
        cmd = [sys.executable, "-c", code, *map(str, ds.values())]
        res = json.loads(
            subprocess.run(
                cmd,
                env=env,
                capture_output=True,
                text=True,
                check=True,
                cwd=Path(__file__).resolve().parent.parent,
            ).stdout.splitlines()[-1]
        )
        results = {n: res[str(d)] for n, d in ds.items()}
    else:
        results = {n: identify(d) for n, d in ds.items()}
    for name, r in results.items():
        print(f"| {name:17s} | {_fmt(r)} |")
    if args.json:
        for r in results.values():
            r["fc_err_pct"] = 100 * (r["fc_N"] / r["fc_true_N"] - 1)
            r["failed"] = len(r["failed_checks"])
            r["passed"] = r["checks"] - r["failed"]
        args.json.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
