"""The identification chain on the full schedule, and what its logging needs.

1. **Chain** (``--seeds N``, default 4): for each seed a parameter file drawn 10-30 % off the
   independent plant with the ``realistic`` effects, then ``pamgen experiments`` (every default)
   -> the experiment C on the host through the simulated board -> log -> ``pamgen log2data`` ->
   ``pamgen identify`` -> ``pamgen generate`` -> fig5 on the plant
   (:func:`pamgen.identify.experiments_chain.run_chain`).  Prints every identified value's error
   against the plant's truth, the fig5 metrics, each experiment's time on the rig and each
   stage's wall time; then the worst over the seeds against docs/identification.md's aims.
2. **Logging rate** (``--rates``): the chain of the first seed again with one experiment's
   logging rate divided by 2, 4 and 8 (the others at their defaults): what each rate needs.
3. **Resolution** (``--resolution``): the first seed's data with the pressure rounded to
   100 Pa, 1 kPa and 5 kPa, the position to 10 um, 100 um and 1 mm, identified again; the
   volume points recomputed from the log's clamped and vessel fills with the pressure rounded.

``--log-only`` stops each seed's chain after the experiments (their times on the rig, no
identification); ``--experiments FILE`` runs another schedule.  ``--json FILE`` writes every
figure (tools/docs_sources.py: sources ``rig_times``, ``rig_times_short`` and ``chain``).
Numbers in docs/identification.md ("Logging rate and resolution") and docs/commissioning.md
come from this script.  Usage::

    .venv/bin/python -m benchmarks.bench_experiments [--seeds N] [--rates] [--resolution]
        [--log-only] [--experiments FILE] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.resources import reference_params_file
from pamgen.identify.exp_log import read_log
from pamgen.identify.exp_log_check import experiment_spans
from pamgen.identify.exp_volume import clamped_volume
from pamgen.identify.experiments_chain import ChainResult, compare, run_chain
from pamgen.identify.io import IdentificationWarning
from pamgen.identify.write import identify_to_file
from pamgen.model.experiment_log import EXPERIMENTS
from pamgen.model.param_io import ParameterWarning, load_params

#: the accuracy docs/identification.md states (effects' aims, clean data's tolerances)
AIMS = {
    "area_rel": (0.005, "A(z), max relative"),
    "volume_rel": (0.005, "V(z), max relative"),
    "area_gain_rel": (0.005, "valve area gain c, relative"),
    "zero_shift_V": (0.005, "shifted zero u_0, V"),
    "deadzone_halfwidth_V": (0.005, "dead-zone half-width h, V"),
    "coulomb_rel": (0.10, "f_c, relative"),
    "viscous_Ns_per_m": (2.0, "f_v, N s/m"),
    "hysteresis_rel": (0.20, "hysteresis alpha, relative"),
    "pressure_offset_Pa": (500.0, "sensor offset, Pa"),
    "critical_ratio": (None, "ISO critical ratio b"),
    "leak_rel": (None, "valve leakage area, relative"),
    "sensor_lag_s": (None, "pressure-sensor lag, s"),
}
RATE_KEYS = {"area": "area", "valve": "valve", "friction": "friction", "volume": "volume"}
DEFAULT_RATES = {"valve": 200.0, "volume": 500.0, "area": 100.0, "friction": 200.0}


def _spans(r: ChainResult) -> dict[str, Any]:
    """Each experiment's time on the rig, its runs and operator steps; the area ramps' length."""
    log = read_log(r.run.log)
    out: dict[str, Any] = {e: dict(sp) for e, sp in experiment_spans(log).items()}
    area = [x.columns(log.period_s) for x in log.runs if x.experiment == "area" and x.complete]
    ramps = [float(c["t_s"][-1] - c["t_s"][0]) for c in area if c["t_s"].size > 1]
    if ramps and "area" in out:
        out["area"]["ramp_min_s"], out["area"]["ramp_max_s"] = min(ramps), max(ramps)
    return out


def _print_chain(seed: int, r: ChainResult) -> dict[str, Any]:
    print(
        f"\nseed {seed}: start file off by "
        + ", ".join(f"{k.split('.')[-1]} {100 * (f - 1):+.0f} %" for k, f in r.factors.items())
    )
    s = r.run.summary
    print(
        f"  experiments: {r.run.rig_time_s:.1f} s on the rig ({r.run.wall_s:.1f} s wall), "
        f"{s['sent']:.0f} log bytes, {s['dropped']:.0f} dropped, most queued {s['max_queued']:.0f}"
    )
    rep: dict[str, Any] = {"rig_time_s": r.run.rig_time_s, "returncode": r.run.returncode}
    if r.run.returncode:
        print("  FAILED:", r.run.output.strip().splitlines()[-1])
        return rep
    rep["experiments"] = _spans(r)
    rep["operator_steps"] = sum(sp["operator_steps"] for sp in rep["experiments"].values())
    for e, sp in rep["experiments"].items():
        print(
            f"  {e:9s} {sp['duration_s']:7.1f} s on the rig, {sp['runs']:.0f} runs, "
            f"{sp['operator_steps']:.0f} operator steps"
        )
    if not r.errors:
        return rep
    rep |= {"errors": r.errors, "fig5": r.fig5, "times_s": r.times}
    print("  errors: " + ", ".join(f"{k} {v:+.4g}" for k, v in r.errors.items()))
    m = r.fig5
    print(
        f"  fig5: max dynamic {1e6 * m['max_dynamic_error_m']:.1f} um, static "
        f"{1e6 * m['static_error_m']:.2f} um, RMS {1e6 * m['rms_error_m']:.1f} um, faults "
        f"{m['fault_steps']:.0f} -> {'PASS' if r.fig5_ok() else 'FAIL'} (1 mm / 10 um)"
    )
    print("  stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in r.times.items()))
    return rep


def _range(seeds: list[dict[str, Any]]) -> dict[str, Any]:
    """Least and largest time on the rig over the seeds: the whole program, each experiment."""
    done = [s for s in seeds if "experiments" in s]
    out: dict[str, Any] = {
        "rig_time_s": {"min": min(s["rig_time_s"] for s in done),
                       "max": max(s["rig_time_s"] for s in done)},
        "operator_steps": max(s["operator_steps"] for s in done),
    }  # fmt: skip
    for e in done[0]["experiments"]:
        for k in ("duration_s", "ramp_min_s", "ramp_max_s", "runs"):
            vals = [s["experiments"][e][k] for s in done if k in s["experiments"].get(e, {})]
            if vals:
                out.setdefault(e, {})[k] = {"min": min(vals), "max": max(vals)}
    return out


def _worst(results: list[ChainResult]) -> dict[str, float]:
    done = [r for r in results if r.errors]
    print(f"\nworst over {len(done)} seeds (aim: docs/identification.md)")
    out: dict[str, float] = {}
    for k, (aim, what) in AIMS.items():
        vals = [r.errors[k] for r in done if k in r.errors]
        if not vals:
            continue
        w = max(vals, key=abs)
        out[k] = w
        verdict = "" if aim is None else ("  within" if abs(w) <= aim else "  BEYOND")
        print(f"  {what:32s} {w:+.4g}" + (f" (aim {aim:g}){verdict}" if aim else ""))
    for k in ("max_dynamic_error_m", "static_error_m"):
        out[f"fig5_{k}"] = max(r.fig5[k] for r in done)
        print(f"  fig5 {k:28s} {out[f'fig5_{k}'] * 1e6:.2f} um")
    return out


#: the values each experiment's rate study reports
RATE_ERRORS = {
    "valve": ("area_gain_rel", "zero_shift_V", "deadzone_halfwidth_V"),
    "volume": ("volume_rel",),
    "area": ("area_rel", "hysteresis_rel", "pressure_offset_Pa"),
    "friction": ("coulomb_rel", "viscous_Ns_per_m", "sensor_lag_s"),
}


def _within_aims(row: dict[str, Any]) -> bool:
    """An identification at one rate: done, and every value of the study within its aim."""
    if row.get("failed", 0.0):
        return False
    return all(abs(v) <= AIMS[k][0] for k, v in row.items() if k in AIMS and AIMS[k][0])


def _rates(work: Path, seed: int, default: dict[str, float]) -> dict[str, dict[str, Any]]:
    """The rate study (module docstring) of the seed whose errors at every default are given.

    Per experiment: each divided rate's errors (or ``failed``), and ``least``: the least rate
    down to which every rate tried keeps the study's values within their aims (the default
    itself when the first division does not), with its errors and ``margin`` = default / it.
    """
    print("\nlogging rate: one experiment's rate divided, the others at their defaults")
    out: dict[str, dict[str, Any]] = {}
    for e, rate in DEFAULT_RATES.items():
        least = {"rate_Hz": rate, "margin": 1.0, **{k: default[k] for k in RATE_ERRORS[e]}}
        for div in (2, 4, 8):
            f = work / f"rate_{e}_{div}.toml"
            f.write_text(f"[{e}]\nlog_rate_Hz = {rate / div:g}\n", encoding="utf-8")
            row: dict[str, Any] = {"rate_Hz": rate / div, "failed": 1.0}
            out.setdefault(e, {})[str(div)] = row
            try:
                r = run_chain(work / f"rate_{e}_{div}", reference_params_file(), seed, f)
            except Exception as exc:  # noqa: BLE001 - a refused dataset is a result here
                print(f"  {e:9s} {rate / div:6g} Hz: identification failed: {exc}")
                continue
            keys = [k for k in RATE_ERRORS[e] if k in r.errors]
            if r.errors:
                row |= {"failed": 0.0, **{k: r.errors[k] for k in keys}}
            errs = ", ".join(f"{k} {r.errors[k]:+.4g}" for k in keys) if r.errors else "failed"
            print(f"  {e:9s} {rate / div:6g} Hz: {errs}")
            shutil.rmtree(work / f"rate_{e}_{div}", ignore_errors=True)
        for div in (2, 4, 8):
            if not _within_aims(out[e][str(div)]):
                break
            least = {**out[e][str(div)], "margin": float(div)}
        out[e]["least"] = least
        print(f"  {e:9s} within the aims down to {least['rate_Hz']:g} Hz")
    margins = [out[e]["least"]["margin"] for e in DEFAULT_RATES]
    out["margin"] = {"min": min(margins), "max": max(margins)}
    return out


def _quantise(src: Path, dst: Path, col: str, lsb: float) -> None:
    shutil.copytree(src, dst, dirs_exist_ok=True)
    for csv in dst.glob("*.csv"):
        lines = csv.read_text(encoding="utf-8").splitlines()
        body = [i for i, ln in enumerate(lines) if ln and not ln.startswith("#")]
        head = lines[body[0]].split(",")
        if col not in head:
            continue
        j = head.index(col)
        for i in body[1:]:
            cells = lines[i].split(",")
            cells[j] = repr(float(np.round(float(cells[j]) / lsb) * lsb))
            lines[i] = ",".join(cells)
        csv.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _resolution(work: Path, first: Path) -> dict[str, Any]:
    print("\nresolution: the first seed's data rounded, identified again")
    truth = reference_params_file()
    out: dict[str, Any] = {}
    for col, lsb, what in (
        ("p_Pa", 100.0, "pressure 100 Pa"),
        ("p_Pa", 1000.0, "pressure 1 kPa"),
        ("p_Pa", 5000.0, "pressure 5 kPa"),
        ("z_m", 1e-5, "position 10 um"),
        ("z_m", 1e-4, "position 100 um"),
        ("z_m", 1e-3, "position 1 mm"),
    ):
        d = work / f"res_{col}_{lsb:g}"
        _quantise(first / "data", d, col, lsb)
        try:
            res = identify_to_file(d, d / "identified.toml", first / "start_params.toml")
        except Exception as exc:  # noqa: BLE001 - a failed identification is a result here
            print(f"  {what:18s} identification failed: {exc}")
            out[f"{col}_{lsb:g}"] = {"failed": 1.0}
            continue
        eff = res.effect_values()
        e = compare(
            d / "identified.toml",
            truth,
            {"offset_Pa": 2000.0, "hysteresis": 0.03, "flow": "iso6358", "critical_ratio": 0.3},
        )
        e["sensor_lag_s"] = eff.get("effects.pressure_sensor_lag_s", 0.0) - 1e-3
        out[f"{col}_{lsb:g}"] = e
        print(f"  {what:18s} " + ", ".join(f"{k} {v:+.4g}" for k, v in e.items()))
    log = read_log(first / "log.bin")
    runs = {e: [r for r in log.runs if r.experiment == e and r.complete] for e in EXPERIMENTS}
    truth_b = load_params(truth).muscle.volume_coeffs
    chi = load_params(truth).gas.polytropic_exponent
    for lsb in (1.0, 100.0, 1000.0, 5000.0):
        worst = 0.0
        for r in runs["volume"]:
            ref = [v for v in runs["valve"] if v.direction > 0 and abs(v.u_V - r.u_V) < 1e-4][-1]
            m, v = r.columns(log.period_s), ref.columns(log.period_s)
            q = np.round(m["p_Pa"] / lsb) * lsb, np.round(v["p_Pa"] / lsb) * lsb
            pt = clamped_volume(m["t_s"], q[0], m["z_m"], v["t_s"], q[1], ref.vessel_m3, chi)
            true = np.polynomial.polynomial.polyval(pt.z_m, truth_b)
            worst = max(worst, abs(pt.V_m3 / true - 1.0))
        out[f"volume_points_p_Pa_{lsb:g}"] = worst
        print(f"  volume points, pressure {lsb:g} Pa: largest error {100 * worst:.3f} %")
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the chosen studies."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--rates", action="store_true")
    ap.add_argument("--resolution", action="store_true")
    ap.add_argument("--log-only", action="store_true", help="the experiments' times only")
    ap.add_argument("--experiments", type=Path, help="experiment file (default: every default)")
    ap.add_argument("--json", type=Path, help="write every figure here")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore", IdentificationWarning)
    warnings.simplefilter("ignore", ParameterWarning)  # the drawn files' own warnings
    print(
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; experiments of "
        f"{', '.join(EXPERIMENTS)} ({a.experiments or 'every default'}), plant: reference rig "
        "+ `realistic`"
    )
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        results, seeds = [], []
        for seed in range(1, a.seeds + 1):
            results.append(
                run_chain(
                    work / f"seed{seed}",
                    reference_params_file(),
                    seed,
                    a.experiments,
                    log_only=a.log_only,
                )
            )
            seeds.append(_print_chain(seed, results[-1]))
        report["seeds"] = seeds
        report["rig"] = _range(seeds)
        if not a.log_only:
            report["worst"] = _worst(results)
            if a.rates:
                report["rates"] = _rates(work, 1, results[0].errors)
            if a.resolution:
                report["resolution"] = _resolution(work, work / "seed1")
    if a.json:
        a.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
