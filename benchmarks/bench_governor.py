"""The reference governor on the independent plant: the figures of its CHANGELOG entry.

``python -m benchmarks.bench_governor`` prints, on the plants of the ``realistic`` and
``fig5_mismatch`` scenarios (pamgen.sim.rig: hysteresis, delay, lagged sensor, ISO 6358 flow,
leakage, Stribeck friction) with 200 Pa pressure noise, references fed sample by sample as a
user's own motion generator would:

* sines of 0.5-5 Hz at +-10-+-100 mm (a grid, around 150 mm or as near as the range allows):
  the largest excursion beyond [z_min, z_max], the worst mean offset over the last 3 s, the
  share of samples with REF_LIMITED, any supervision bit;
* sines that swing 1-30 mm past an end of the range (seeded): the same excursion;
* steps up to the full stroke: the same, and whether REF_LIMITED is set at the jump;
* the 2 Hz +-50 mm sine around 150 mm (mean, valve saturation, range-return samples);
* recovery: an infeasible sine switched to a hold that ``pam_traj_check`` accepts, the largest
  error from 1 s after the switch on;
* the planned scenarios fig5, fig6 and realistic: REF_LIMITED samples and the errors.
"""

from __future__ import annotations

import argparse
import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.move_check import FITS, check_move
from pamgen.model.trajectory import KinematicLimits, plan_move
from pamgen.sim.references import sine_reference
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, rig_vector
from pamgen.sim.scenario import load_scenario

TS = 1e-3
N = 6000
BIT = sg.status_bit("REF_LIMITED")
PLANTS = ("realistic", "fig5_mismatch")


@cache
def _loop(name: str) -> tuple[Any, LoopRunner, Any]:
    sc = load_scenario(name)
    return sc, LoopRunner.for_scenario(sc), rig_vector(sc)


def _run(name: str, ref: np.ndarray, z0: float, seed: int = 1) -> tuple[Any, Any]:
    sc, runner, rig = _loop(name)
    noise = pressure_noise(runner.n_steps, 200.0, seed)
    res = runner.run(rig, noise, x0=RigPhysics(rig).rest_state(z0), ref=ref)
    return sc, res


def sine(
    n: int, center: float, amp: float, freq: float, t0: float = 0.5, phase: float = 0.0
) -> np.ndarray:
    """:func:`pamgen.sim.references.sine_reference` at the loop's sample period, (n, 4)."""
    return sine_reference(n, center, amp, freq, t0, phase, ts=TS)


def _excursion(sc: Any, z: np.ndarray) -> float:
    """How far the trolley went beyond [z_min, z_max], m (0 inside)."""
    c = sc.controller_params().controller
    return float(max(0.0, c.z_min_m - z.min(), z.max() - c.z_max_m))


def sines() -> dict[str, Any]:
    """The sine grid: worst excursion, worst mean offset, REF_LIMITED share."""
    worst_exc, worst_mean, sup, n_cases, beyond = 0.0, 0.0, 0, 0, []
    n_outside, n_offset = 0, 0
    print("sines (plant, f [Hz], amp [mm]): excursion [mm], mean offset [mm], REF_LIMITED [%]")
    for plant in PLANTS:
        for freq in (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0):
            for amp in (0.01, 0.025, 0.05, 0.075, 0.1):
                center = float(np.clip(0.15, 0.02 + amp + 0.005, 0.305 - amp - 0.005))
                ref = sine(N, center, amp, freq)
                sc, res = _run(plant, ref, center)
                z, st = res.col("z_m"), res.col("status").astype(int)
                per = int(round(1.0 / freq / TS))
                k0 = N - (3000 // per) * per
                exc = _excursion(sc, z)
                off = abs(float(np.mean(z[k0:]) - np.mean(ref[k0:, 0])))
                lim = 100.0 * float(np.mean(st & BIT != 0))
                worst_exc, worst_mean = max(worst_exc, exc), max(worst_mean, off)
                alarm = bool(np.any(st & sg.SUPERVISION_MASK))
                sup += int(alarm)
                n_cases += 1
                n_outside += int(exc > 5e-3)
                n_offset += int(off > 5e-3)
                if exc > 5e-3 or off > 5e-3 or alarm:
                    beyond.append(
                        f"{plant} {freq:g} Hz +-{amp * 1e3:g} mm: excursion {exc * 1e3:.2f} mm, "
                        f"mean offset {off * 1e3:.2f} mm, supervision bit {alarm}"
                    )
                if freq in (0.5, 2.0, 5.0) and amp in (0.01, 0.05, 0.1):
                    print(
                        f"  {plant:14s} {freq:3.1f} {amp * 1e3:5.0f}: {exc * 1e3:5.2f}, "
                        f"{off * 1e3:5.2f}, {lim:5.1f}"
                    )
    print(
        f"  {n_cases} sines: largest excursion beyond the range {worst_exc * 1e3:.2f} mm "
        f"(bound 5 mm), worst mean offset {worst_mean * 1e3:.2f} mm; "
        f"runs with a supervision bit: {sup}"
    )
    for line in beyond:
        print(f"  beyond a bound: {line}")
    return {
        "n": n_cases,
        "excursion_mm": worst_exc * 1e3,
        "worst_mean_mm": worst_mean * 1e3,
        "mean_within_5mm": n_cases - n_offset,
        "within_range": n_cases - n_outside,
        "supervision_runs": sup,
    }


def steps() -> dict[str, Any]:
    """Steps up to the full stroke."""
    rng = np.random.default_rng(7)
    cases = [(0.02, 0.305), (0.305, 0.02), (0.05, 0.29), (0.29, 0.05), (0.15, 0.16)]
    cases += [tuple(float(x) for x in rng.uniform(0.02, 0.305, 2)) for _ in range(5)]
    worst, jump_limited, sup, settled, stuck = 0.0, 0, 0, [], []
    for plant in PLANTS:
        for z0, z1 in cases:
            ref = np.zeros((N, 4))
            ref[:, 0] = np.where(np.arange(N) * TS < 0.5, z0, z1)
            sc, res = _run(plant, ref, z0)
            z, st = res.col("z_m"), res.col("status").astype(int)
            worst = max(worst, _excursion(sc, z))
            jump_limited += int(bool(st[501] & BIT))
            sup += int(np.any(st & sg.SUPERVISION_MASK))
            err = float(np.max(np.abs(z[3500:] - z1)))
            settled.append(err)
            if err > 0.5e-3:
                stuck.append(
                    f"{plant} {z0:.3f} -> {z1:.3f} m: {err * 1e3:.1f} mm, at {z[-1]:.4f} m"
                )
    n = 2 * len(cases)
    print(
        f"steps: {n} (full stroke both ways included): largest excursion beyond the range "
        f"{worst * 1e3:.2f} mm; REF_LIMITED at the jump in {jump_limited}/{n}; error 3-5.5 s "
        f"after the jump <= {max(settled) * 1e3:.2f} mm (median {np.median(settled) * 1e3:.3f}); "
        f"runs with a supervision bit: {sup}"
    )
    for line in stuck:
        print(f"  not joined after 3 s: {line}")
    return {
        "n": n,
        "excursion_mm": worst * 1e3,
        "jump_limited": jump_limited,
        "supervision_runs": sup,
    }


def past_end() -> dict[str, Any]:
    """Sines swinging 1-30 mm beyond z_min or z_max (some wholly outside), seeded."""
    rng = np.random.default_rng(555)
    worst, n_out, sup, n_cases = 0.0, 0, 0, 40
    for k in range(n_cases):
        plant = PLANTS[k % 2]
        freq, amp, over = rng.uniform(0.5, 5.0), rng.uniform(0.01, 0.1), rng.uniform(0.001, 0.03)
        low = k % 4 < 2
        # the sine's swing [center - 2 amp, center] passes z_min, or [center, center + 2 amp]
        # passes z_max, by `over` or more
        center = 0.02 - over + amp if low else 0.305 + over - amp
        ref = sine(N, center, amp, freq, phase=(np.pi / 2 if low else -np.pi / 2))
        sc, res = _run(plant, ref, float(np.clip(ref[0, 0], 0.02, 0.305)))
        z, st = res.col("z_m"), res.col("status").astype(int)
        exc = _excursion(sc, z)
        worst = max(worst, exc)
        n_out += int(exc > 5e-3)
        sup += int(np.any(st & sg.SUPERVISION_MASK))
    print(
        f"sines past an end: {n_cases} (0.5-5 Hz, +-10-100 mm, 1-30 mm beyond z_min or z_max): "
        f"{n_cases - n_out} within [z_min - 5 mm, z_max + 5 mm], largest excursion beyond the "
        f"range {worst * 1e3:.2f} mm; runs with a supervision bit: {sup}"
    )
    return {
        "n": n_cases,
        "within_range": n_cases - n_out,
        "excursion_mm": worst * 1e3,
        "supervision_runs": sup,
    }


def two_hertz() -> dict[str, Any]:
    """The issue's case: 2 Hz, +-50 mm around 150 mm."""
    sc, res = _run("realistic", sine(N, 0.15, 0.05, 2.0), 0.15)
    z, st = res.col("z_m"), res.col("status").astype(int)
    print(
        f"2 Hz +-50 mm around 150 mm (realistic): mean of the last 3 s "
        f"{np.mean(z[3000:]) * 1e3:.1f} mm; valve saturated "
        f"{100 * np.mean(st & sg.status_bit('VALVE_SATURATED') != 0):.1f} % of the samples; "
        f"range return in {int(np.sum(st & sg.status_bit('RANGE_RETURN') != 0))} samples; "
        f"REF_LIMITED {100 * np.mean(st[3000:] & BIT != 0):.1f} % of the last 3 s; "
        f"amplitude of the trolley {(np.max(z[3000:]) - np.min(z[3000:])) * 500:.1f} mm"
    )
    return {
        "mean_mm": float(np.mean(z[3000:])) * 1e3,
        "saturated_percent": 100 * float(np.mean(st & sg.status_bit("VALVE_SATURATED") != 0)),
        "range_return_samples": int(np.sum(st & sg.status_bit("RANGE_RETURN") != 0)),
        "ref_limited_percent": 100 * float(np.mean(st[3000:] & BIT != 0)),
        "amplitude_mm": float(np.max(z[3000:]) - np.min(z[3000:])) * 500,
    }


def recovery() -> dict[str, Any]:
    """Infeasible sines switched to an accepted hold: the error from 1 s after the switch."""
    rng = np.random.default_rng(31)
    worst, t_within = 0.0, []
    lim = KinematicLimits(0.15, 0.5, 5.0)
    n_cases = 12
    for k in range(n_cases):
        plant = PLANTS[k % 2]
        amp = rng.uniform(0.03, 0.1)
        freq = rng.uniform(1.75, 5.0)
        center = rng.uniform(0.02 + amp + 0.01, 0.305 - amp - 0.01)
        ks = int(round(rng.uniform(2.0, 3.5) / TS))
        ref = sine(N, center, amp, freq)
        z_hold = (ref[ks, 0], center, rng.uniform(0.04, 0.28))[k % 3]
        sc = load_scenario(plant)
        assert check_move(sc.controller_params(), plan_move(z_hold, z_hold, lim)).verdict == FITS
        ref[ks:] = [z_hold, 0.0, 0.0, 0.0]
        _, res = _run(plant, ref, ref[0, 0])
        e = np.abs(res.col("z_m") - z_hold)
        worst = max(worst, float(np.max(e[ks + 1000 :])))
        after = np.nonzero(e[ks:] > 0.5e-3)[0]
        t_within.append((after[-1] + 1) * TS if len(after) else 0.0)
    print(
        f"recovery: {n_cases} infeasible sines (1.75-5 Hz, +-30-100 mm) switched to a hold "
        f"pam_traj_check accepts: error from 1 s after the switch <= {worst * 1e3:.3f} mm "
        f"(bound 0.5 mm); within 0.5 mm for good after {max(t_within):.3f} s at the latest"
    )
    return {"n": n_cases, "error_mm": worst * 1e3, "within_s": max(t_within)}


def planned() -> dict[str, Any]:
    """The planned scenarios: REF_LIMITED never, the errors."""
    from pamgen.sim.report import metrics
    from pamgen.sim.simulate import run_c

    out: dict[str, Any] = {}
    for name in ("fig5", "fig6", "realistic"):
        sc = load_scenario(name)
        if sc.truth.get("model") == "independent":
            _, runner, rig = _loop(name)
            res = runner.run(rig, pressure_noise(runner.n_steps, 200.0, 1))
            m = metrics(res, runner.sample_period_s, sc.duration_s)
        else:
            res = run_c(sc)
            m = metrics(res, sc.controller_params().controller.sample_period_s, sc.duration_s)
        st = res.col("status").astype(int)
        print(
            f"{name}: REF_LIMITED in {int(np.sum(st & BIT != 0))} samples; dynamic error "
            f"{m['max_dynamic_error_m'] * 1e3:.4f} mm, static {m['static_error_m'] * 1e6:.3f} um"
        )
        out[name] = {
            "ref_limited_samples": int(np.sum(st & BIT != 0)),
            "dynamic_mm": m["max_dynamic_error_m"] * 1e3,
            "static_um": m["static_error_m"] * 1e6,
        }
    return out


def main(argv: list[str] | None = None) -> None:
    """Print every figure (``--json PATH``: and write them as JSON)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    results = {
        "two_hertz": two_hertz(),
        "planned": planned(),
        "steps": steps(),
        "recovery": recovery(),
        "sines": sines(),
        "past_end": past_end(),
    }
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
