"""Issue 25's figures: sensor faults against the independent plant (``bench_supervision``).

Run as ``python -m benchmarks.bench_supervision``.

For the plant without structural effects (fig5's) and the realistic one, the drawn classes of
:mod:`pamgen.sim.fault_campaign` (more cases than tests/sim/test_sensor_faults.py):

1. pressure stuck (any value in validity), frozen, stuck 10-30 kPa off, a gain of 0.3-0.7 or
   1.3-2, holding or moving at 20-150 mm/s: the worst latency after the reading first differs
   from the truth by 10 kPa, the smallest margin of the rest to v^2/(2 a_max) + 5 mm, the
   largest departure from the rest point over 10 s, the cases latched;
2. the encoder frozen 5-50 ms while cruising at 20-150 mm/s: the largest |z - z_d|, the worst
   flag latency;
3. the encoder frozen for good while cruising at 20-150 mm/s (Z_FAULT): the worst latency, the
   largest rest past v^2/(2 a_max) on the dead-reckoned position, the largest departure from
   the rest point over 10 s, the cases with the brake request at rest;
4. one-sample encoder spikes of 0.05-0.45 mm every 50-200 ms while holding: the largest static
   error, the samples at a valve limit.

Prints a table and writes ``summary.json`` into ``--out`` (default build/bench/supervision), the
source of the figures docs/supervision.md quotes (tools/docs_sources.py).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from pamgen.sim import fault_campaign as fc

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "build" / "bench" / "supervision"


def pressure_class(lr, rig, n: int, seed: int) -> dict[str, float]:
    """Worst figures of ``n`` drawn pressure faults."""
    rows = [fc.run_pressure_case(lr, rig, c) for c in fc.draw_pressure_cases(lr, n, seed)]
    due = [r for r in rows if r["differs"] or r["detected"]]
    det = [r for r in due if r["detected"]]
    return {
        "cases": len(rows),
        "to_detect": len(due),
        "detected": len(det),
        "latency_max_s": max(r["latency_s"] for r in det),
        "rest_margin_min_m": min(r["budget_m"] - r["rest_m"] for r in det),
        "hold_max_m": max(r["hold_m"] for r in det),
        "hold_min_s": min(r["hold_s"] for r in det),
        "latched": sum(int(r["latched"]) for r in det),
        "position_faults": sum(int(r["falls"]) for r in det),
    }


def freeze_class(lr, rig, n: int, seed: int) -> dict[str, float]:
    """Worst figures of ``n`` drawn encoder freezes while cruising."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        v, up = float(rng.uniform(0.02, 0.15)), bool(rng.uniform() < 0.5)
        dur, frac = float(rng.uniform(0.005, 0.05)), float(rng.uniform(0.0, 1.0))
        rows.append(fc.run_freeze_case(lr, rig, v, up, dur, frac, 5000 + i))
    return {
        "cases": n,
        "max_error_max_m": max(r["max_error_m"] for r in rows),
        "flag_latency_max_s": max(r["flag_latency_s"] for r in rows),
        "latched": sum(int(r["latched"]) for r in rows),
    }


def encoder_fault_class(lr, rig, n: int, seed: int) -> dict[str, float]:
    """Worst figures of ``n`` drawn encoders frozen for good while cruising."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        v, up, frac = float(rng.uniform(0.02, 0.15)), bool(rng.uniform() < 0.5), rng.uniform()
        rows.append(fc.run_encoder_fault_case(lr, rig, v, up, float(frac), 7000 + i))
    det = [r for r in rows if r["detected"]]
    return {
        "cases": n,
        "detected": len(det),
        "latency_max_s": max(r["latency_s"] for r in det),
        "overrun_max_m": max(r["overrun_m"] for r in det),
        "hold_max_m": max(r["hold_m"] for r in det),
        "braked": sum(int(r["brake"] and r["latched"]) for r in det),
        "position_faults": sum(int(r["falls"]) for r in det),
    }


def spike_class(lr, rig, n: int, seed: int) -> dict[str, float]:
    """Worst figures of ``n`` drawn spike trains while holding."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        z = float(rng.uniform(fc.Z_LO, fc.Z_HI))
        amp = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.05e-3, 0.45e-3))
        rows.append(fc.run_spike_case(lr, rig, z, amp, float(rng.uniform(0.05, 0.2)), 6000 + i))
    return {
        "cases": n,
        "static_error_max_m": max(r["static_error_m"] for r in rows),
        "saturated": sum(r["saturated"] for r in rows),
        "latched": sum(int(r["latched"]) for r in rows),
    }


def run(
    n_pressure: int, n_freeze: int, n_spike: int, n_fault: int
) -> dict[str, dict[str, dict[str, float]]]:
    """Every class against both plants."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for k, name in enumerate(("fig5", "realistic")):
        lr, rig = fc.runner(name)
        t0 = time.perf_counter()
        out[name] = {
            "pressure": pressure_class(lr, rig, n_pressure, 10 + k),
            "freeze": freeze_class(lr, rig, n_freeze, 20 + k),
            "encoder_fault": encoder_fault_class(lr, rig, n_fault, 40 + k),
            "spikes": spike_class(lr, rig, n_spike, 30 + k),
        }
        out[name]["wall_s"] = {"value": time.perf_counter() - t0}
    return out


def _fmt(x: float, scale: float, unit: str) -> str:
    return "-" if not math.isfinite(x) else f"{x * scale:.3g} {unit}"


def report(s: dict[str, dict[str, dict[str, float]]]) -> str:
    """The printed table."""
    lines = []
    for name, c in s.items():
        p, f, sp, ef = c["pressure"], c["freeze"], c["spikes"], c["encoder_fault"]
        lines += [
            f"{name} (independent plant, 200 Pa noise), {c['wall_s']['value']:.0f} s:",
            f"  pressure faults: {p['cases']} drawn, {p['to_detect']} to detect, {p['detected']} "
            f"detected; latency after 10 kPa <= {_fmt(p['latency_max_s'], 1e3, 'ms')} (aim 50); "
            f"rest within budget by >= {_fmt(p['rest_margin_min_m'], 1e3, 'mm')}; hold "
            f"{p['hold_min_s']:.0f} s within {_fmt(p['hold_max_m'], 1e3, 'mm')} (aim 5); latched "
            f"{p['latched']}; position faults {p['position_faults']}",
            f"  encoder frozen 5-50 ms at 20-150 mm/s: {f['cases']} drawn, |z - z_d| <= "
            f"{_fmt(f['max_error_max_m'], 1e3, 'mm')} (aim 1), flagged within "
            f"{_fmt(f['flag_latency_max_s'], 1e3, 'ms')} (aim 10), latched {f['latched']}",
            f"  encoder frozen for good at 20-150 mm/s: {ef['cases']} drawn, {ef['detected']} "
            f"Z_FAULT within {_fmt(ef['latency_max_s'], 1e3, 'ms')}; rest past v^2/(2 a) <= "
            f"{_fmt(ef['overrun_max_m'], 1e3, 'mm')}; hold 10 s within "
            f"{_fmt(ef['hold_max_m'], 1e3, 'mm')}; brake request {ef['braked']}; position or "
            f"pressure faults {ef['position_faults']}",
            f"  spike trains 0.05-0.45 mm every 50-200 ms: {sp['cases']} drawn, static error <= "
            f"{_fmt(sp['static_error_max_m'], 1e6, 'um')} (aim 20), saturated samples "
            f"{sp['saturated']}, latched {sp['latched']}",
        ]
    return "\n".join(lines)


def main() -> None:
    """Run the benchmark and write summary.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--pressure", type=int, default=40, help="pressure faults per plant (40)")
    ap.add_argument("--freeze", type=int, default=30, help="encoder freezes per plant (30)")
    ap.add_argument("--spikes", type=int, default=20, help="spike trains per plant (20)")
    ap.add_argument("--faults", type=int, default=30, help="encoder faults per plant (30)")
    a = ap.parse_args()
    s = run(a.pressure, a.freeze, a.spikes, a.faults)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps(s, indent=2))
    print(report(s))


if __name__ == "__main__":
    main()
