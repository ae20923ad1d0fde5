"""The reference governor's requirements on cases drawn from their classes, for any seed.

``python -m benchmarks.governor_classes [--seed S ...] [--sines N] [--steps N] [--recoveries N]``
draws, per seed, cases of the classes the governor is specified on, and runs each on the
independent plant of the ``realistic`` and ``fig5_mismatch`` scenarios (alternately, 200 Pa of
pressure noise), the reference fed sample by sample:

* **sines** of 0.5-5 Hz at +-10-100 mm with a random phase (so some swing partly outside the
  range): the trolley stays within [z_min - 5 mm, z_max + 5 mm]; its mean over whole periods
  of the last 3 s is within 5 mm of the reference's clamped into the range; no fault and no
  supervision bit;
* **steps** between random positions of the stroke: the same band; REF_LIMITED at the jump
  when the jump is more than one sample's plausible motion; an interior target held within
  0.5 mm from 3 s after the jump on, without REF_LIMITED;
* **recoveries**: an infeasible sine (1.75-5 Hz, +-30-100 mm) switched to a hold that
  ``pam_traj_check`` accepts: the error is within 0.5 mm from 1 s after the switch on.

It prints every case that misses a requirement and a count per class; the exit code is 1 when
one does.  The seeded cases of ``tests/sim/test_governor_loop.py`` are one draw of these
classes; this runs others (``benchmarks.bench_governor`` prints the documented grid).
"""

from __future__ import annotations

import argparse
import sys
from functools import cache
from typing import Any

import numpy as np

from benchmarks.bench_governor import BIT, PLANTS, TS, _run, sine
from pamgen.model import signals as sg
from pamgen.model.gains import gains_function, split_gains
from pamgen.model.move_check import FITS, check_move
from pamgen.model.parameters import flatten
from pamgen.model.trajectory import KinematicLimits, plan_move
from pamgen.sim.scenario import load_scenario

N = 6000
BAND_M = 5.0e-3
MEAN_M = 5.0e-3
HOLD_M = 0.5e-3


@cache
def _params(plant: str) -> Any:
    return load_scenario(plant).controller_params()


def _range(plant: str) -> tuple[float, float]:
    c = _params(plant).controller
    return c.z_min_m, c.z_max_m


@cache
def _plausible_velocity(plant: str) -> float:
    """The controller's plausible velocity of the plant's scenario (its gains' ``plaus``), m/s."""
    flat = np.asarray(gains_function()(flatten(_params(plant))), float).ravel()
    return float(split_gains(flat)["plaus"][1])


def _common(plant: str, z: np.ndarray, st: np.ndarray) -> list[str]:
    lo, hi = _range(plant)
    out = []
    if z.min() < lo - BAND_M or z.max() > hi + BAND_M:
        out.append(f"left the band: z in [{z.min() * 1e3:.2f}, {z.max() * 1e3:.2f}] mm")
    if np.any(st & sg.FAULT_MASK):
        out.append("fault bit")
    if np.any(st & sg.SUPERVISION_MASK):
        out.append("supervision bit")
    return out


def sine_case(rng: np.random.Generator, k: int) -> tuple[str, list[str]]:
    """One drawn sine; its description and what it missed."""
    plant = PLANTS[k % 2]
    amp, freq = rng.uniform(0.01, 0.1), rng.uniform(0.5, 5.0)
    center = rng.uniform(0.02 + amp + 0.01, 0.305 - amp - 0.01)
    phase = rng.uniform(0.0, 2.0 * np.pi)
    ref = sine(N, center, amp, freq, phase=phase)
    lo, hi = _range(plant)
    _, res = _run(plant, ref, float(np.clip(ref[0, 0], lo, hi)))
    z, st = res.col("z_m"), res.col("status").astype(int)
    miss = _common(plant, z, st)
    per = int(round(1.0 / freq / TS))
    k0 = N - (3000 // per) * per
    off = float(np.mean(z[k0:]) - np.mean(np.clip(ref[k0:, 0], lo, hi)))
    if abs(off) > MEAN_M:
        miss.append(f"mean offset {off * 1e3:+.2f} mm")
    what = f"sine {plant} {freq:.2f} Hz +-{amp * 1e3:.0f} mm at {center * 1e3:.0f} mm"
    what += f", phase {phase:.2f}"
    return what, miss


def step_case(rng: np.random.Generator, k: int) -> tuple[str, list[str]]:
    """One drawn step."""
    plant = PLANTS[k % 2]
    lo, hi = _range(plant)
    z0, z1 = (float(x) for x in rng.uniform(lo, hi, 2))
    ref = np.zeros((N, 4))
    ref[:, 0] = np.where(np.arange(N) * TS < 0.5, z0, z1)
    _, res = _run(plant, ref, z0)
    z, st = res.col("z_m"), res.col("status").astype(int)
    miss = _common(plant, z, st)
    if abs(z1 - z0) > TS * _plausible_velocity(plant) and not st[501] & BIT:
        miss.append("jump not governed")
    if lo + 2e-3 <= min(z0, z1) and max(z0, z1) <= hi - 2e-3:
        e = np.abs(z[3500:] - z1)
        if e.max() > HOLD_M:
            miss.append(f"not held: {e.max() * 1e3:.3f} mm from 3 s after the jump")
        if np.any(st[3500:] & BIT):
            miss.append("REF_LIMITED while holding")
    return f"step {plant} {z0 * 1e3:.1f} -> {z1 * 1e3:.1f} mm", miss


def recovery_case(rng: np.random.Generator, k: int) -> tuple[str, list[str]]:
    """One drawn infeasible sine switched to an accepted hold."""
    plant = PLANTS[k % 2]
    amp, freq = rng.uniform(0.03, 0.1), rng.uniform(1.75, 5.0)
    center = rng.uniform(0.02 + amp + 0.01, 0.305 - amp - 0.01)
    ks = int(round(rng.uniform(2.0, 3.5) / TS))
    ref = sine(N, center, amp, freq)
    z_hold = float((ref[ks, 0], center, rng.uniform(0.04, 0.28))[k % 3])
    lim = KinematicLimits(0.15, 0.5, 5.0)
    if (
        check_move(load_scenario(plant).controller_params(), plan_move(z_hold, z_hold, lim)).verdict
        != FITS
    ):
        return f"recovery {plant}: hold at {z_hold * 1e3:.1f} mm not accepted (skipped)", []
    ref[ks:] = [z_hold, 0.0, 0.0, 0.0]
    _, res = _run(plant, ref, ref[0, 0])
    z, st = res.col("z_m"), res.col("status").astype(int)
    miss = _common(plant, z, st)
    e = np.abs(z[ks + 1000 :] - z_hold)
    if e.max() > HOLD_M:
        miss.append(f"error {e.max() * 1e3:.3f} mm from 1 s after the switch")
    what = f"recovery {plant} {freq:.2f} Hz +-{amp * 1e3:.0f} mm -> hold {z_hold * 1e3:.1f} mm"
    return what, miss


def main(argv: list[str] | None = None) -> int:
    """Run the drawn cases; print the misses and the counts; 1 when any case misses."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, nargs="+", default=[4242])
    ap.add_argument("--sines", type=int, default=40)
    ap.add_argument("--steps", type=int, default=16)
    ap.add_argument("--recoveries", type=int, default=12)
    args = ap.parse_args(argv)
    failed = 0
    for seed in args.seed:
        rng = np.random.default_rng(seed)
        for label, fn, n in (
            ("sines", sine_case, args.sines),
            ("steps", step_case, args.steps),
            ("recoveries", recovery_case, args.recoveries),
        ):
            misses = [(what, miss) for what, miss in (fn(rng, k) for k in range(n)) if miss]
            failed += len(misses)
            print(f"seed {seed}: {label} {n - len(misses)} of {n} meet every requirement")
            for what, miss in misses:
                print(f"  {what}: {'; '.join(miss)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
