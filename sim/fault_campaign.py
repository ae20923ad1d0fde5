"""Sensor faults against the independent plant: drawn cases and the figures of issue 25.

Each case runs the generated controller and planner against the independent plant
(:mod:`pamgen.sim.rig_loop`, the one harness: :class:`pamgen.sim.harness.Injections`) with 200 Pa
of pressure noise, a fault injected from sample ``k_fault`` on, and returns what the issue
measures.  The classes and their ranges (:func:`draw_pressure_cases` ...) are drawn from a
seeded generator; the tests (tests/sim/test_sensor_faults.py) and the benchmark
(``python -m benchmarks.bench_supervision``) run the same cases, the benchmark more of them.

* **pressure**: stuck at any value in validity, frozen, stuck near the truth (10-30 kPa off), or
  a gain change, while holding or while moving at 20-150 mm/s: the latency of P_FAULT with the
  safe reaction after the reading first differs from the truth by 10 kPa, the trolley's rest
  against v^2/(2 a) + 5 mm from its position at detection, its largest departure from the rest
  point over the 10 s after it, and whether the fault stayed latched;
* **encoder freeze** for 5-50 ms while moving at 20-150 mm/s: the largest |z - z_d|, the latency
  of Z_FROZEN, whether anything latched;
* **encoder fault** (frozen for good while cruising): the latency of Z_FAULT, the rest on the
  dead-reckoned position against v^2/(2 a), the hold after it, the brake request;
* **spike trains** while holding (0.05-0.45 mm every 50-200 ms): the static error after the
  first second and the samples at a valve limit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.trajectory import sample_move
from pamgen.sim import harness
from pamgen.sim.result import SimResult
from pamgen.sim.rig.params import RigVector
from pamgen.sim.rig_loop import LoopRunner, pressure_noise, rig_vector
from pamgen.sim.scenario import load_scenario

#: the reading differs from the truth by this much: the clock of the detection starts, Pa
DETECT_FROM_PA = 1.0e4
#: the trolley is at rest once |zdot| stays below this, m/s
REST_SPEED = 2.0e-3
#: the hold after the stop is watched for this long, s
HOLD_S = 10.0
#: the planner's limits of the moves (the paper's), m/s^2 and m/s^3
A_MAX, J_MAX = 0.5, 5.0
#: the operating range the drawn positions and moves use, m
Z_LO, Z_HI = 0.04, 0.28

PF, ZF = sg.status_bit("P_FAULT"), sg.status_bit("Z_FAULT")
FROZEN, STOP = sg.status_bit("Z_FROZEN"), sg.status_bit("SAFE_STOP")


def runner(scenario: str = "fig5") -> tuple[LoopRunner, RigVector]:
    """The loop of a scenario's controller and its independent plant (effects included)."""
    sc = load_scenario(scenario)
    return LoopRunner.for_scenario(sc), rig_vector(sc)


def hold_move(z: float) -> dict[str, float]:
    """A move that holds ``z`` (the planner at rest there)."""
    return {"z0_m": z, "z1_m": z, "t_start_s": 0.0, "v_max_m_per_s": 0.15}


def cruise_move(v: float, up: bool, t_start_s: float = 0.2) -> dict[str, float]:
    """A move over the range at cruise speed ``v`` (m/s), up or down, starting at t_start_s."""
    z0, z1 = (Z_LO, Z_HI) if up else (Z_HI, Z_LO)
    return {"z0_m": z0, "z1_m": z1, "t_start_s": t_start_s, "v_max_m_per_s": v}


def _run(
    lr: LoopRunner,
    rig: RigVector,
    move: dict[str, float],
    n: int,
    seed: int,
    injections: harness.Injections | None,
) -> SimResult:
    mv = {"a_max_m_per_s2": A_MAX, "j_max_m_per_s3": J_MAX, **move}
    mv.pop("retarget", None)
    loop = dataclasses.replace(lr, move=mv, n_steps=n)
    return loop.run(rig, pressure_noise(n, 200.0, seed), injections=injections)


def cruise_samples(lr: LoopRunner, move: dict[str, float], n: int) -> np.ndarray:
    """Sample indices at which a move cruises at its speed (a fault-free run of the planner)."""
    ts = lr.sample_period_s
    ref = sample_move(
        move["z0_m"],
        move["z1_m"],
        (move["v_max_m_per_s"], A_MAX, J_MAX),
        ts,
        (n - 1) * ts,
        move["t_start_s"],
    ).ref
    return np.nonzero(np.abs(ref[:, 1]) >= 0.999 * move["v_max_m_per_s"])[0]


@dataclass(frozen=True)
class PressureCase:
    """One pressure fault: ``kind`` stuck / frozen / near / gain, its value, where, when."""

    kind: str
    value: float
    move: dict[str, float]
    k_fault: int
    seed: int


def pressure_injection(case: PressureCase, n: int) -> harness.Injections:
    """The injection of a pressure case (the near-truth stuck value is set by the run)."""
    on = np.arange(n) >= case.k_fault
    if case.kind == "stuck":
        return harness.Injections(p_override_Pa=np.where(on, case.value, np.nan))
    if case.kind == "gain":
        return harness.Injections(p_gain=np.where(on, case.value, 1.0))
    return harness.Injections(p_freeze=on.astype(float))


def run_pressure_case(lr: LoopRunner, rig: RigVector, case: PressureCase) -> dict[str, Any]:
    """Run one pressure fault and measure it (see the module docstring).

    A ``near`` case is stuck at the reading at ``k_fault`` plus ``value`` (10-30 kPa): it needs
    the run's own reading, so it runs twice (the first run finds the reading).
    """
    ts = lr.sample_period_s
    n = int(round((case.k_fault * ts + 1.0 + HOLD_S + 0.5) / ts))
    inj = pressure_injection(case, n)
    if case.kind == "near":
        probe = _run(lr, rig, case.move, case.k_fault + 1, case.seed, None)
        stuck = float(probe.col("p_meas_Pa")[case.k_fault]) + case.value
        on = np.arange(n) >= case.k_fault
        inj = harness.Injections(p_override_Pa=np.where(on, stuck, np.nan))
    r = _run(lr, rig, case.move, n, case.seed, inj)
    return pressure_figures(r, case.k_fault, ts)


def pressure_figures(r: SimResult, k_fault: int, ts: float) -> dict[str, Any]:
    """Latency, rest against its budget, hold and latch of a pressure-fault run."""
    st = r.col("status").astype(np.int64)
    z, zdot = r.col("z_m"), r.col("zdot_m_per_s")
    diff = np.abs(r.col("p_meas_Pa") - r.col("p_Pa"))
    after = np.arange(len(z)) >= k_fault
    off = np.nonzero(after & (diff >= DETECT_FROM_PA))[0]
    det = np.nonzero(after & ((st & (PF | STOP)) == (PF | STOP)))[0]
    out: dict[str, Any] = {"differs": bool(off.size), "detected": bool(det.size)}
    if not det.size:
        return out
    kd = int(det[0])
    v = float(zdot[kd])
    moving = np.abs(zdot[kd:]) >= REST_SPEED
    last = np.nonzero(moving)[0]
    kr = kd + (int(last[-1]) + 1 if last.size else 0)
    n_hold = int(round(HOLD_S / ts))
    hold = z[kr : kr + n_hold]
    out.update(
        latency_s=(kd - int(off[0])) * ts if off.size else -math.inf,
        v_detect_m_per_s=v,
        rest_m=abs(float(z[kr]) - float(z[kd])) if kr < len(z) else math.inf,
        budget_m=v * v / (2.0 * A_MAX) + 5.0e-3,
        hold_s=len(hold) * ts,
        hold_m=float(np.max(np.abs(hold - hold[0]))) if hold.size else math.inf,
        latched=bool(np.all(st[kd:] & PF)),
        falls=bool(np.any(st & sg.FAULT_MASK)),
    )
    return out


def draw_pressure_cases(lr: LoopRunner, n: int, seed: int) -> list[PressureCase]:
    """``n`` pressure faults: the kind, the value over its range, holding or moving."""
    rng = np.random.default_rng(seed)
    ts = lr.sample_period_s
    out = []
    for i in range(n):
        kind = str(rng.choice(["stuck", "frozen", "near", "gain"]))
        value = {
            "stuck": rng.uniform(1.0, 1.0e6),
            "frozen": 0.0,
            "near": rng.choice([-1.0, 1.0]) * rng.uniform(1.0e4, 3.0e4),
            "gain": rng.choice([rng.uniform(1.3, 2.0), rng.uniform(0.3, 0.7)]),
        }[kind]
        if rng.uniform() < 0.5:
            move = hold_move(float(rng.uniform(Z_LO, Z_HI)))
            k = int(rng.uniform(0.3, 1.5) / ts)
        else:
            move = cruise_move(float(rng.uniform(0.02, 0.15)), bool(rng.uniform() < 0.5))
            cruise = cruise_samples(lr, move, int(4.0 / ts))
            k = int(rng.choice(cruise[: max(1, len(cruise) - 10)]))
        out.append(PressureCase(kind, float(value), move, k, 1000 + i))
    return out


def run_freeze_case(
    lr: LoopRunner, rig: RigVector, v: float, up: bool, dur_s: float, frac: float, seed: int
) -> dict[str, Any]:
    """An encoder frozen for ``dur_s`` while cruising at ``v``.

    The freeze starts a fraction ``frac`` into the cruise; returns the largest |z - z_d| of the
    run, the latency of Z_FROZEN, and whether anything latched.
    """
    ts = lr.sample_period_s
    move = cruise_move(v, up)
    n = int(round(3.5 / ts))
    cruise = cruise_samples(lr, move, n)
    dur = max(1, int(round(dur_s / ts)))
    k = int(cruise[int(frac * max(1, len(cruise) - dur - 2))])
    freeze = np.zeros(n)
    freeze[k : k + dur] = 1.0
    r = _run(lr, rig, move, n, seed, harness.Injections(z_freeze=freeze))
    st = r.col("status").astype(np.int64)
    flags = np.nonzero(st & FROZEN)[0]
    err = r.col("z_m") - r.col("z_ref_m")
    return {
        "max_error_m": float(np.max(np.abs(err))),
        "flag_latency_s": (int(flags[0]) - k) * ts if flags.size else math.inf,
        "flagged_outside": bool(np.any(flags < k) or np.any(flags >= k + dur + 1)),
        "latched": bool(np.any(st & (ZF | STOP))),
    }


def run_spike_case(
    lr: LoopRunner, rig: RigVector, z: float, amp: float, period_s: float, seed: int
) -> dict[str, Any]:
    """One-sample encoder spikes of ``amp`` every ``period_s`` while holding ``z`` (from 1 s on).

    Returns the static error after 1 s, the samples at a valve limit, whether a fault latched,
    and every status bit the run set.
    """
    ts = lr.sample_period_s
    n = int(round(4.0 / ts))
    per = max(1, int(round(period_s / ts)))
    k = np.arange(n)
    offset = np.where((k >= int(1.0 / ts)) & (k % per == 0), amp, 0.0)
    r = _run(lr, rig, hold_move(z), n, seed, harness.Injections(z_offset_m=offset))
    st = r.col("status").astype(np.int64)
    late = k >= int(1.0 / ts)
    err = r.col("z_m") - r.col("z_ref_m")
    return {
        "static_error_m": float(np.max(np.abs(err[late]))),
        "saturated": int(np.count_nonzero(st[late] & sg.status_bit("VALVE_SATURATED"))),
        "latched": bool(np.any(st & (PF | ZF | STOP))),
        "bits": int(np.bitwise_or.reduce(st)),
    }


def run_encoder_fault_case(
    lr: LoopRunner, rig: RigVector, v: float, up: bool, frac: float, seed: int
) -> dict[str, Any]:
    """An encoder frozen for good while cruising at ``v`` (from a fraction ``frac`` in).

    Frozen longer than encoder_bridge_s it is Z_FAULT: the controller stops the load on the
    dead-reckoned position (the reference's motion with the error it had) and holds it with a
    brake request.  Returns the latency of Z_FAULT after the freeze, the rest against v^2/(2 a)
    from the position at detection (``overrun_m``: the signed excess along the motion, rest
    short of the nominal stop is negative), the largest departure from the rest point over the
    HOLD_S after it, the brake request, and whether a position or pressure fault was set.
    """
    ts = lr.sample_period_s
    move = cruise_move(v, up)
    cruise = cruise_samples(lr, move, int(4.0 / ts))
    k = int(cruise[int(frac * max(1, len(cruise) - 10))])
    n = int(round((k * ts + 1.0 + HOLD_S + 0.5) / ts))
    freeze = (np.arange(n) >= k).astype(float)
    r = _run(lr, rig, move, n, seed, harness.Injections(z_freeze=freeze))
    st = r.col("status").astype(np.int64)
    z, zdot = r.col("z_m"), r.col("zdot_m_per_s")
    det = np.nonzero(st & ZF)[0]
    out: dict[str, Any] = {"detected": bool(det.size)}
    if not det.size:
        return out
    kd = int(det[0])
    vd = float(zdot[kd])
    moving = np.nonzero(np.abs(zdot[kd:]) >= REST_SPEED)[0]
    kr = kd + (int(moving[-1]) + 1 if moving.size else 0)
    hold = z[kr : kr + int(round(HOLD_S / ts))]
    nominal = vd * abs(vd) / (2.0 * A_MAX)
    out.update(
        latency_s=(kd - k) * ts,
        v_detect_m_per_s=vd,
        overrun_m=(float(z[kr]) - float(z[kd]) - nominal) * (1.0 if vd >= 0.0 else -1.0),
        hold_s=len(hold) * ts,
        hold_m=float(np.max(np.abs(hold - hold[0]))) if hold.size else math.inf,
        latched=bool(np.all(st[kd:] & ZF)),
        brake=bool(st[-1] & sg.status_bit("BRAKE_REQUEST")),
        falls=bool(np.any(st & (sg.FAULT_MASK | PF))),
    )
    return out
