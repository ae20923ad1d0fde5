"""Generate the synthetic identification dataset ``data/example_rig`` from a known "true" rig.

The true rig is the reference rig (``params/reference_rig.toml``) with a different A(z) and
V(z), valve (area gain, shifted zero, dead zone) and friction: :data:`TRUE_CHANGES`.  Every
experiment of ``docs/identification.md`` is simulated with the truth plant and the sensors of
``model.truth_plant`` (encoder 1 um rounded, pressure noise 200 Pa standard deviation), seeded:

* ``area.csv``: slow pressure ramps up and down at loads 30..120 kg, open-loop valve voltage just
  beyond the true dead zone, :class:`pamgen.model.truth.plant.TruthPlant`, logged at 100 Hz;
* ``volume.csv``: V(z) at 35 positions, volume measurement noise 3 mL, positions 1 um;
* ``valve.csv``: a 10 L rigid isothermal vessel filled from ambient / emptied from near supply
  by the true valve (with its 3 ms spool lag) at 12 set-point voltages, logged at 200 Hz;
* ``friction.csv``: closed-loop constant-velocity moves (0.02..0.15 m/s, up and down, 90 kg),
  the *old* controller (generated from the reference rig) driving the true rig in the C loop of
  ``codegen.simulate.run_c``, logged at 200 Hz.  This file depends on the reference rig at
  generation time (it is the controller that drives the moves); the others only on the truth.

Usage: ``.venv/bin/python tools/make_example_data.py [--out data/example_rig]`` (about a minute).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.core.resources import reference_params_file
from pamgen.identify.io import write_csv
from pamgen.identify.reidentify_scenario import friction_move_scenario
from pamgen.model.param_io import load_params
from pamgen.model.param_write import dump_params
from pamgen.model.parameters import RigParams
from pamgen.model.symbols import numeric_view
from pamgen.model.truth.plant import TruthConfig, TruthPlant, equilibrium_state
from pamgen.model.valve_flow import valve_mass_flow
from pamgen.sim.simulate import run_c

ROOT = Path(__file__).resolve().parent.parent
#: the true rig: these values differ from the reference rig's
TRUE_CHANGES: dict[str, float | tuple[float, ...]] = {
    "muscle__area_coeffs": (6.85e-3, -1.31e-2, -1.50e-2, 0.0, 5.0e-3, -6.0e-3),
    # dV/dz = 1.10 A(z) (the reference rig: 1.15), V(0) = 1.46 L: cubic fit on [0, 0.36] m
    "muscle__volume_coeffs": (1.4599e-3, 7.54028e-3, -7.26774e-3, -5.27509e-3),
    "valve__area_gain_m2_per_V": 4.2e-6,
    "valve__zero_shift_V": 0.17,
    "valve__deadzone_halfwidth_V": 0.35,
    "valve__safe_voltage_V": 0.17,
    "load__coulomb_friction_N": 14.0,
    "load__viscous_friction_Ns_per_m": 45.0,
}
ENCODER_M = 1.0e-6
PRESSURE_SIGMA_PA = 200.0
LOADS_KG = (30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0)
#: ramps: offset of the open-loop voltage beyond the true dead-zone edge, V
RAMP_OFFSET_V = 0.10
RAMP_Z = (0.005, 0.335)
VESSEL_M3 = 10.0e-3
VALVE_VOLTS = (0.30, 0.65, 0.8, 1.2, 2.0, 3.5, 5.0, -0.35, -0.6, -1.0, -2.0, -3.5, -5.0)
VOLUME_SIGMA_M3 = 3.0e-6
FRICTION_SPEEDS = (0.02, 0.05, 0.10, 0.15)
FRICTION_Z = (0.04, 0.285)


def true_params() -> RigParams:
    """The true rig's parameter set."""
    return load_params(reference_params_file()).replace(**TRUE_CHANGES)


def area_rows(truth: RigParams, seed: int) -> list[tuple[float, ...]]:
    """Slow ramps up and down at every load through the truth plant (100 Hz)."""
    v = truth.valve
    ts, rows = 0.01, []
    for k, m in enumerate(LOADS_KG):
        prm = truth.replace(load__mass_kg=m)
        plant = TruthPlant(
            prm,
            TruthConfig(
                pressure_noise_Pa=PRESSURE_SIGMA_PA, encoder_resolution_m=ENCODER_M, seed=seed + k
            ),
        )
        s = plant.reset(equilibrium_state(prm, RAMP_Z[0]))
        for d, u in (
            (1, v.zero_shift_V + v.deadzone_halfwidth_V + RAMP_OFFSET_V),
            (-1, v.zero_shift_V - v.deadzone_halfwidth_V - RAMP_OFFSET_V),
        ):
            run = 2 * k + (d < 0) + 1
            t0 = plant.t
            while True:
                rows.append((run, plant.t - t0, s.z_meas_m, s.p_meas_Pa, m))
                x = s.state
                up_done = x[1] >= RAMP_Z[1] or x[0] >= 0.93 * truth.gas.supply_pressure_Pa
                if (d > 0 and up_done) or (d < 0 and x[1] <= RAMP_Z[0]) or plant.t - t0 > 80:
                    break
                s = plant.step(u, ts)
    return rows


def volume_rows(truth: RigParams, seed: int) -> list[tuple[float, float]]:
    """Volume at 35 clamped positions, measurement noise 3 mL."""
    rng = np.random.default_rng(seed)
    z = np.round(np.linspace(0.0, 0.34, 35) / ENCODER_M) * ENCODER_M
    vol = npoly.polyval(z, truth.muscle.volume_coeffs) + rng.normal(0, VOLUME_SIGMA_M3, z.size)
    return list(zip(z, vol, strict=True))


def _vessel_step(truth: RigParams, h: float, sub: int) -> ca.Function:
    """One logging period of the vessel: ``sub`` RK4 steps of [p, u_spool]."""
    prm = numeric_view(truth)
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    rt_v = truth.gas.R_J_per_kgK * truth.gas.T_K / VESSEL_M3
    tau = TruthConfig().spool_tau_s

    def rhs(xx: ca.SX) -> ca.SX:
        return ca.vertcat(rt_v * valve_mass_flow(xx[0], xx[1], prm), (u - xx[1]) / tau)

    xn = x
    for _ in range(sub):
        k1 = rhs(xn)
        k2 = rhs(xn + h / 2 * k1)
        k3 = rhs(xn + h / 2 * k2)
        k4 = rhs(xn + h * k3)
        xn = xn + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("vessel", [x, u], [xn])


def valve_rows(truth: RigParams, seed: int) -> list[tuple[float, ...]]:
    """Fill/empty the vessel at every set-point voltage, 200 Hz, 1 ms RK4 inside."""
    rng = np.random.default_rng(seed)
    n = 2400  # 12 s at 200 Hz
    acc = _vessel_step(truth, 1e-3, 5).mapaccum("acc", n)
    g = truth.gas
    rows = []
    for run, u in enumerate(VALVE_VOLTS, start=1):
        p_start = g.ambient_pressure_Pa if u > v_mid(truth) else 0.97 * g.supply_pressure_Pa
        x0 = ca.DM([p_start, truth.valve.zero_shift_V])
        xs = np.asarray(acc(x0, ca.DM.ones(1, n) * u), float)
        p = np.concatenate([[p_start], xs[0, :-1]]) + rng.normal(0, PRESSURE_SIGMA_PA, n)
        stop = n
        if u > v_mid(truth):
            over = np.flatnonzero(xs[0] >= 0.98 * g.supply_pressure_Pa)
            stop = int(over[0]) if over.size else n
        else:
            under = np.flatnonzero(xs[0] <= 1.03 * g.ambient_pressure_Pa)
            stop = int(under[0]) if under.size else n
        stop = max(stop, 400)
        rows += [(run, k * 5e-3, u, p[k], VESSEL_M3) for k in range(stop)]
    return rows


def v_mid(truth: RigParams) -> float:
    """Centre of the true dead zone (which side of it a run lies on), V."""
    return truth.valve.zero_shift_V


def friction_rows(truth_path: Path, seed: int) -> list[tuple[float, ...]]:
    """Closed-loop constant-velocity moves, old controller on the true rig (C loop), 200 Hz."""
    rows = []
    run = 0
    for speed in FRICTION_SPEEDS:
        for z0, z1 in (FRICTION_Z, FRICTION_Z[::-1]):
            run += 1
            sc = friction_move_scenario(
                truth_path,
                reference_params_file(),
                run,
                z0,
                z1,
                speed,
                truth={**load_scenario_truth(), "seed": seed + run},
            )
            res = run_c(sc)
            t, z, p = res.col("t_s"), res.col("z_meas_m"), res.col("p_meas_Pa")
            m = load_params(truth_path).load.mass_kg
            rows += [(run, t[k], z[k], p[k], m) for k in range(0, t.size, 5)]
    return rows


def load_scenario_truth() -> dict[str, object]:
    """Sensor and integration settings of the fig5 scenario (encoder 1 um, 200 Pa)."""
    from pamgen.sim.scenario import load_scenario

    return dict(load_scenario("fig5").truth)


README = """# Example identification dataset `example_rig` (SYNTHETIC)

These files are **not measurements**: they were produced by `tools/make_example_data.py` from a
known "true" rig, `true_params.toml`, with the truth simulator of `model/truth/plant.py` (eq. 15
plus a 3 ms valve-spool lag) and simulated sensors:

* encoder: 1 um resolution, rounded to the nearest count;
* pressure sensor: additive Gaussian noise, standard deviation 200 Pa (absolute pressures);
* volume measurement: Gaussian noise 3 mL, positions 1 um;
* all noise seeded (`--seed`, default 20260501): rerunning the script reproduces the files.

The true rig is the reference rig (`params/reference_rig.toml`) with these values changed:

| key | reference rig | true rig |
|---|---|---|
@TABLE@

so a controller generated from the reference rig is a *wrong* model of it; `make reidentify
DATA=data/example_rig` identifies the rig from these files and regenerates the controller.

Files (format and experiments: `docs/identification.md`):

* `area.csv`: slow pressure ramps up and down at 30, 45, ..., 120 kg, open-loop valve voltage
  0.1 V beyond the true dead zone, 100 Hz;
* `volume.csv`: muscle volume at 35 clamped positions 0 .. 0.34 m;
* `valve.csv`: a 10 L rigid vessel (isothermal) filled from ambient or emptied from 97 % of the
  supply pressure at 13 set-point voltages (one inside the dead zone), 200 Hz;
* `friction.csv`: constant-velocity moves 0.04 <-> 0.285 m at 0.02, 0.05, 0.10, 0.15 m/s with
  90 kg, closed loop with the old (reference-rig) controller, 200 Hz (so this file also depends
  on the reference rig at generation time).

Identification with the reference rig as base recovers the true values within the tolerances
stated in `tests/identify/test_identify.py` (see docs/identification.md).
"""


def _fmt(v: float | tuple[float, ...]) -> str:
    return ", ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else f"{v:g}"


def _readme(truth: RigParams) -> str:
    ref = load_params(reference_params_file())
    lines = []
    for dotted in TRUE_CHANGES:
        sec, key = dotted.split("__")
        old, new = getattr(getattr(ref, sec), key), getattr(getattr(truth, sec), key)
        lines.append(f"| `{sec}.{key}` | {_fmt(old)} | {_fmt(new)} |")
    return README.replace("@TABLE@", "\n".join(lines))


SOURCE = "synthetic, tools/make_example_data.py, true rig true_params.toml"
SENSORS = "encoder 1 um, pressure noise 200 Pa"
MOTION = ("run", "t_s", "z_m", "p_Pa", "load_kg")
MOTION_FMT = ("%d", "%.3f", "%.6f", "%.1f", "%.1f")


def write_volume(out: Path, truth: RigParams, seed: int) -> None:
    """``volume.csv``."""
    write_csv(
        out / "volume.csv",
        ("z_m", "V_m3"),
        volume_rows(truth, seed + 1),
        [f"volume experiment ({SOURCE}); V noise 3 mL"],
        ("%.6f", "%.9e"),
    )


def write_valve(out: Path, truth: RigParams, seed: int) -> None:
    """``valve.csv``."""
    write_csv(
        out / "valve.csv",
        ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3"),
        valve_rows(truth, seed + 2),
        [f"closed-vessel valve experiment ({SOURCE}); pressure noise 200 Pa, isothermal vessel"],
        ("%d", "%.3f", "%.3f", "%.1f", "%.6g"),
    )


def write_area(out: Path, truth: RigParams, seed: int) -> None:
    """``area.csv`` (the slow part: about 25 s)."""
    write_csv(
        out / "area.csv",
        MOTION,
        area_rows(truth, seed + 100),
        [f"area experiment, slow ramps ({SOURCE}); {SENSORS}"],
        MOTION_FMT,
    )


def write_friction(out: Path, truth_path: Path, seed: int) -> None:
    """``friction.csv`` (needs ``true_params.toml`` written)."""
    write_csv(
        out / "friction.csv",
        MOTION,
        friction_rows(truth_path, seed + 200),
        [f"friction experiment, closed-loop constant-velocity moves ({SOURCE}); {SENSORS}"],
        MOTION_FMT,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Write the dataset (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "data" / "example_rig"))
    ap.add_argument("--seed", type=int, default=20260501)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    truth = true_params()
    tp = out / "true_params.toml"
    tp.write_text(
        dump_params(
            truth,
            "The TRUE rig of the synthetic dataset (tools/"
            "make_example_data.py): reference rig with different\n"
            "A(z), V(z), valve and friction. Not identified: known.",
        )
    )
    write_volume(out, truth, args.seed)
    write_valve(out, truth, args.seed)
    write_area(out, truth, args.seed)
    write_friction(out, tp, args.seed)
    (out / "README.md").write_text(_readme(truth))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
