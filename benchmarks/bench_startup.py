"""The start-up's acceptance (issue 30) over 200 drawn plants per class of start.

For each class (deflated, braked, mid-stroke; pamgen.sim.startup_loop.start_state) 200 plants
drawn +-10 % on every factor, with and without the `realistic` scenario's structural effects;
per class how many runs meet all four criteria: the hand-over (pam_ctrl_init) within 10 s,
never faster than range_return_speed_m_per_s, never above z_max (or the start, if higher), the
first 2 s after the hand-over within 0.5 mm of the hold position; how many the start condition
refused at rest (FAULT_PRESSURE_BAND: pam_ctrl_init would refuse them); the worst speed and
height over all runs, the worst hand-over time and hold deviation over those that handed over.

Then why the sequence probes the balance through the brake: a brake released at the model's
hold pressure, on the corner plants of the draws (mass and area 10 % off in opposite
directions), with a valve that knows the imbalance at once and opens fully against it every
0.1 ms (no controller can react sooner or harder): the speed the trolley still reaches.

    .venv/bin/python -m benchmarks.bench_startup [n] [--json FILE]

(``--json``: the summary the docs quote, tools/docs_sources.py source ``startup``.)
"""

from __future__ import annotations

import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from pamgen.core.resources import reference_params_file, scenario_dir
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams
from pamgen.model.startup_signals import CONFIG, status_bit
from pamgen.model.truth.setup import equilibrium_pressure
from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.startup_loop import START_KINDS, StartupRunner, drawn_rig, startup_campaign

#: the criteria of issue 30
T_HANDOVER_S, HOLD_DEV_M = 10.0, 0.5e-3


def _effects(name: str) -> dict:
    data = tomllib.loads((scenario_dir() / f"{name}.toml").read_text(encoding="utf-8"))
    truth = data.get("truth", {})
    return {k: v for k, v in truth.items() if isinstance(v, dict)}


def campaigns(n: int = 200) -> dict:
    """Every class of start with and without the realistic effects; print and return them."""
    params = load_params(reference_params_file())
    c = params.controller
    runner = StartupRunner.for_params(params)
    out: dict = {
        "settings": {sig.name: float(v) for sig, v in zip(CONFIG, runner.config, strict=True)}
    }
    settings = ", ".join(f"{k} {v:.6g}" for k, v in out["settings"].items())
    print(f"default settings (pam_startup_default_config): {settings}")
    print(
        f"{'effects':10} {'start':10} {'plants':>6} {'met':>4} {'band':>4} {'t_handover max':>14} "
        f"{'|v| max':>10} {'z - z_max max':>13} {'hold dev max':>12}"
    )
    took = 0.0
    for effects in ("none", "realistic"):
        eff = None if effects == "none" else _effects(effects)
        for i, kind in enumerate(START_KINDS):
            t0 = time.perf_counter()
            rows = startup_campaign(params, kind, n, 3000 + i, eff, runner)
            t = np.array([r["t_handover_s"] for r in rows])
            v = np.array([r["v_max_m_per_s"] for r in rows])
            top = np.array([r["z_max_m"] - max(c.z_max_m, r["z0_m"]) for r in rows])
            dev = np.array([r["hold_dev_m"] for r in rows])
            band = np.array(
                [int(r["status"]) & status_bit("FAULT_PRESSURE_BAND") != 0 for r in rows]
            )
            met = (
                (t <= T_HANDOVER_S)
                & (v <= c.range_return_speed_m_per_s)
                & (top <= 0.0)
                & (dev <= HOLD_DEV_M)
            )
            handed = np.isfinite(t)
            t_max = float(t[handed].max()) if handed.any() else float("inf")
            dev_max = float(dev[handed].max()) if handed.any() else float("inf")
            out.setdefault(effects, {})[kind] = {
                "plants": n,
                "met": int(met.sum()),
                "band_refused": int(band.sum()),
                "t_handover_max_s": t_max,
                "v_max_m_per_s": float(v.max()),
                "above_z_max_max_m": float(top.max()),
                "hold_dev_max_m": dev_max,
            }
            print(
                f"{effects:10} {kind:10} {n:6d} {int(met.sum()):4d} {int(band.sum()):4d} "
                f"{t_max:12.2f} s {v.max() * 1e3:7.2f} mm/s {top.max() * 1e3:10.3f} mm "
                f"{dev_max * 1e6:9.1f} um"
            )
            took += time.perf_counter() - t0
    print(f"({took:.0f} s for the {6 * n} runs, 1 process)", file=sys.stderr)
    # braked anywhere on [0, z_max], also where pressure_max cannot balance the load
    rows = startup_campaign(params, "braked", n, 3001, None, runner, anywhere=True)
    refused = [r for r in rows if int(r["status"]) & status_bit("FAULT_HOLD")]
    others = [r for r in rows if r not in refused]
    v = max(r["v_max_m_per_s"] for r in rows)
    ok = sum(r["t_handover_s"] <= T_HANDOVER_S and r["hold_dev_m"] <= HOLD_DEV_M for r in others)
    out["braked_anywhere"] = {
        "plants": len(rows),
        "refused": len(refused),
        "others": len(others),
        "met_others": int(ok),
        "v_max_m_per_s": float(v),
    }
    print(
        f"braked anywhere on [0, z_max]: {len(rows)} plants, {len(refused)} refused (FAULT_HOLD: "
        f"the hold pressure there exceeds pressure_max), {ok} of the other {len(others)} met; "
        f"|v| max {v * 1e3:.2f} mm/s"
    )
    out["release"] = release_without_probe(params)
    return out


def release_without_probe(params: RigParams) -> dict[str, float]:
    """Peak speed after releasing the brake at the model's hold pressure (module docstring)."""
    base = drawn_rig(params, np.random.default_rng(0), spread=0.0)
    dt = 1.0e-4
    print("brake released at the model's hold pressure, the valve fully against the imbalance:")
    out: dict[str, float] = {}
    for mass, area in ((1.1, 0.9), (0.9, 1.1)):
        rig = base.replace(
            mass=mass * base.mass, **{f"c{i}": area * getattr(base, f"c{i}") for i in range(6)}
        )
        ph, plant = RigPhysics(rig), CPlant(rig)
        peaks = []
        for z in (0.05, 0.15, 0.25, 0.30):
            x = ph.rest_state(z)
            x[0] = x[6] = equilibrium_pressure(params, z)
            v_peak, v_prev = 0.0, 0.0
            for _ in range(5000):
                short = ph.muscle_force(x[0], x[1], x[5]) < rig.mass * rig.g
                x, _, _ = plant.advance(x, rig.u_max if short else rig.u_min, rig.mass, dt)
                v_peak = max(v_peak, abs(x[2]))
                if v_prev != 0.0 and x[2] * v_prev < 0.0:
                    break  # the first stop
                v_prev = x[2]
            peaks.append(f"z = {z:.2f} m: {v_peak * 1e3:.1f} mm/s")
            out[f"{'heavy' if mass > 1.0 else 'light'}_z{round(z * 100):02d}"] = v_peak
        print(f"  mass x{mass}, area x{area}: " + ", ".join(peaks))
    return out


def main(argv: list[str]) -> None:
    """``[n] [--json FILE]``: the campaigns of n plants per class, their summary into FILE."""
    args = list(argv)
    path = None
    if "--json" in args:
        k = args.index("--json")
        path = Path(args[k + 1])
        del args[k : k + 2]
    summary = campaigns(int(args[0]) if args else 200)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
