"""Identification experiments run on the independent truth plant (issue 16).

The same four experiments as the bundled clean dataset (``docs/identification.md``,
``tools/make_example_data.py``), but the rig is the independent plant of :mod:`pamgen.sim.rig`
(its own A(z), valve law, friction, hysteresis and sensor, written apart from the controller's
model) with the structural effects a real rig has:

* muscle-force hysteresis (Dahl, ``F = F_m (1 - alpha h)``), ``alpha`` = :attr:`Imperfections.
  hysteresis_fraction`;
* a constant pressure-sensor offset (the same sensor logs the muscle and the vessel);
* the valve's orifice law: Saint-Venant or ISO 6358 with critical ratio ``b`` and the sonic
  conductance whose choked flow equals Saint-Venant's at the same opening;
* Gaussian pressure noise and a rounding encoder.

:func:`write_dataset` writes ``area.csv``, ``volume.csv``, ``valve.csv``, ``friction.csv``,
``true_params.toml``, ``true_effects.toml`` and a README naming every effect and value.  Every
random draw is seeded.  ``tools/make_imperfect_data.py`` is the command line;
:class:`Sizes` makes smaller datasets for tests.
"""

from __future__ import annotations

import math
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.identify.io import write_csv
from pamgen.identify.reidentify_scenario import friction_move_scenario
from pamgen.model.experiment_keys import KEYS
from pamgen.model.param_io import load_params
from pamgen.model.param_write import dump_params
from pamgen.model.signals import status_bit
from pamgen.sim.rig.cplant import CPlant
from pamgen.sim.rig.effects import validate_effects
from pamgen.sim.rig.params import INDEX, RigVector, build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.rig_loop import LoopRunner, pressure_noise

#: encoder count of every experiment, m
ENCODER_M = 1.0e-6
#: command beyond the true dead-zone edge during the slow ramps, V
RAMP_OFFSET_V = 0.10
RAMP_Z = (0.005, 0.335)
VESSEL_M3 = 10.0e-3
VALVE_VOLTS = (0.30, 0.65, 0.8, 1.2, 2.0, 3.5, 5.0, -0.35, -0.6, -1.0, -2.0, -3.5, -5.0)
VOLUME_SIGMA_M3 = 3.0e-6
FRICTION_Z = (0.04, 0.285)


@dataclass(frozen=True)
class Imperfections:
    """The structural effects and sensor errors of the simulated rig.

    Attributes
    ----------
    hysteresis_fraction : float
        alpha of the Dahl hysteresis: share of the muscle force lost contracting and gained
        extending, 1 (0: off).
    hysteresis_displacement_m : float
        Dahl length: travel over which the hysteresis state reverses, m.
    sensor_offset_Pa : float
        Constant offset added to every pressure reading, Pa.
    flow : str
        ``"saint-venant"`` or ``"iso6358"``.
    critical_ratio : float
        ISO 6358 critical pressure ratio b, 1.
    pressure_noise_Pa : float
        Standard deviation of the pressure reading's noise, Pa.
    spool_tau_s : float
        First-order valve-spool lag, s.
    area_shape_amplitude : float
        Relative amplitude of a sinusoidal A(z) shape error (1.5 periods over the operating
        range), 1 (0: off) -- an effect the identification does not estimate.
    """

    hysteresis_fraction: float = 0.0
    hysteresis_displacement_m: float = 5.0e-4
    sensor_offset_Pa: float = 0.0
    flow: str = "saint-venant"
    critical_ratio: float = 0.3
    pressure_noise_Pa: float = 200.0
    spool_tau_s: float = 0.003
    area_shape_amplitude: float = 0.0

    def effect_tables(self) -> dict[str, dict[str, Any]]:
        """The plant's validated effect tables (:func:`pamgen.sim.rig.effects.validate_effects`)."""
        return validate_effects(
            {
                "hysteresis": {
                    "fraction": self.hysteresis_fraction,
                    "displacement_m": self.hysteresis_displacement_m,
                },
                "pressure_sensor": {"offset_Pa": self.sensor_offset_Pa},
                "valve": {"flow": self.flow, "critical_ratio": self.critical_ratio},
                "area_shape": {"amplitude": self.area_shape_amplitude},
            }
        )


#: the imperfect example dataset (``data/imperfect_rig``): the issue's effects together
IMPERFECT = Imperfections(
    hysteresis_fraction=0.03, sensor_offset_Pa=5000.0, flow="iso6358", critical_ratio=0.3
)


@dataclass(frozen=True)
class Sizes:
    """How much of each experiment is simulated (smaller for tests).

    Attributes
    ----------
    loads_kg : tuple of float
        Loads of the slow ramps.
    ramp_rate_Hz, valve_rate_Hz, friction_every : float, float, int
        Logging rates (the friction moves are logged every n-th control sample).
    friction_loads_kg : tuple of float
        Loads of the constant-velocity moves (empty: no ``friction.csv``, which is optional).
    friction_speeds_m_per_s : tuple of float
        Cruise speeds.
    """

    loads_kg: tuple[float, ...] = (30.0, 45.0, 60.0, 75.0, 90.0, 105.0, 120.0)
    ramp_rate_Hz: float = 100.0
    valve_rate_Hz: float = 200.0
    friction_loads_kg: tuple[float, ...] = (60.0, 120.0)
    friction_speeds_m_per_s: tuple[float, ...] = (0.02, 0.05, 0.10, 0.15)
    friction_every: int = 5


def truth_vector(truth_file: Path, imp: Imperfections) -> RigVector:
    """The independent plant of a parameter file with the given imperfections."""
    truth = {"spool_tau_s": imp.spool_tau_s, "encoder_resolution_m": ENCODER_M}
    return build_rig(read_rig_file(truth_file), truth, imp.effect_tables())


def area_rows(
    rig: RigVector, imp: Imperfections, sizes: Sizes, seed: int
) -> list[tuple[float, ...]]:
    """Slow pressure ramps up then down at every load, open-loop valve voltage."""
    plant = CPlant(rig)
    ts = 1.0 / sizes.ramp_rate_Hz
    rows: list[tuple[float, ...]] = []
    u_up = rig.u_zero + rig.u_half + RAMP_OFFSET_V
    u_dn = rig.u_zero - rig.u_half - RAMP_OFFSET_V
    for k, m in enumerate(sizes.loads_kg):
        rng = np.random.default_rng(seed + k)
        x = plant.rest_state(RAMP_Z[0], m)
        for d, u in ((1, u_up), (-1, u_dn)):
            run = 2 * k + (d < 0) + 1
            t = 0.0
            while True:
                z_m, p_m = plant.measure(x, float(rng.normal(0.0, imp.pressure_noise_Pa)))
                rows.append((run, t, z_m, p_m, m))
                top = x[1] >= RAMP_Z[1] or x[0] >= 0.93 * rig.ps
                if (d > 0 and top) or (d < 0 and x[1] <= RAMP_Z[0]) or t > 80.0:
                    break
                x, rc, _ = plant.advance(x, u, m, ts)
                if rc:
                    raise RuntimeError(f"plant integration failed (code {rc}) at load {m} kg")
                t += ts
    return rows


def volume_rows(rig: RigVector, seed: int) -> list[tuple[float, float]]:
    """Muscle volume at 35 clamped positions, measurement noise 3 mL."""
    rng = np.random.default_rng(seed)
    z = np.round(np.linspace(0.0, 0.34, 35) / ENCODER_M) * ENCODER_M
    ph = RigPhysics(rig)
    vol = np.array([ph.volume(float(zz))[0] for zz in z]) + rng.normal(0, VOLUME_SIGMA_M3, z.size)
    return list(zip(z.tolist(), vol.tolist(), strict=True))


#: RK4 step of the vessel's pressure, s (the fill's time constant is about a second)
VESSEL_STEP_S = 2.5e-3


def valve_rows(
    rig: RigVector, imp: Imperfections, sizes: Sizes, seed: int
) -> list[tuple[float, ...]]:
    """A rigid isothermal vessel filled from ambient or emptied from near supply.

    ``dp/dt = R T / V mdot(p, s)`` with the plant's valve law (:meth:`RigPhysics.valve_flow`);
    the spool follows its first-order lag exactly (``s = u + (s_0 - u) exp(-t / tau)``), the
    pressure by RK4 at :data:`VESSEL_STEP_S` or finer.  The reading has the sensor's offset and
    noise.  A run ends when the vessel is within 2 % of the supply (filling) or 3 % of ambient
    (emptying), but lasts at least 2 s.
    """
    ph = RigPhysics(rig)
    rng = np.random.default_rng(seed)
    rt_v = rig.R * rig.T / VESSEL_M3
    tau = rig.spool_tau
    ts = 1.0 / sizes.valve_rate_Hz
    sub = max(1, int(np.ceil(ts / VESSEL_STEP_S - 1e-9)))
    h = ts / sub
    n = int(round(12.0 / ts))
    rows: list[tuple[float, ...]] = []
    for run, u in enumerate(VALVE_VOLTS, start=1):
        fill = u > rig.u_zero
        p, s0 = (rig.p0 if fill else 0.97 * rig.ps), rig.u_zero
        for k in range(n):
            noise = float(rng.normal(0.0, imp.pressure_noise_Pa))
            rows.append((run, k * ts, u, p + rig.sens_offset + noise, VESSEL_M3))
            if k >= int(2.0 / ts) and (p >= 0.98 * rig.ps if fill else p <= 1.03 * rig.p0):
                break
            for j in range(sub):
                t0 = (k * sub + j) * h

                sa, sm, sb = (u + (s0 - u) * math.exp(-t / tau) for t in (t0, t0 + 0.5 * h, t0 + h))
                k1 = rt_v * ph.valve_flow(p, sa)
                k2 = rt_v * ph.valve_flow(p + 0.5 * h * k1, sm)
                k3 = rt_v * ph.valve_flow(p + 0.5 * h * k2, sm)
                k4 = rt_v * ph.valve_flow(p + h * k3, sb)
                p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return rows


#: the supervision's allowances the generated experiments widen for their friction moves
#: (``[limits]`` of the experiment file, model/experiment_keys.py): limit -> supervision key
FRICTION_ALLOWANCES = {
    "start_hold_band": "hold_band",
    "flow_uncertainty": "flow_uncertainty",
    "pressure_drift_Pa_per_s": "pressure_drift_Pa_per_s",
    "jerk_uncertainty_m_per_s3": "jerk_uncertainty_m_per_s3",
}


def friction_controller(controller_file: Path, mass_kg: float, out: Path) -> Path:
    """The controller file of the moves at one load, as ``pamgen experiments`` runs it.

    The operating load is the load moved (the experiments recompute the gains per load) and the
    supervision has the experiment file's default allowances for a first guess
    (:data:`FRICTION_ALLOWANCES`): with the file's own, a controller whose area or valve is a
    few per cent off the rig's stops the slowest move on a pressure fault, and one whose load
    is another stops at the start.
    """
    p = load_params(controller_file)
    limits = {k.key: k.default(p, {}) for k in KEYS if k.table == "limits"}
    changes = {f"supervision__{sup}": limits[lim] for lim, sup in FRICTION_ALLOWANCES.items()}
    out.write_text(
        dump_params(
            p.replace(load__mass_kg=mass_kg, **changes),
            f"{controller_file} at {mass_kg:g} kg with the experiments' supervision allowances",
        ),
        encoding="utf-8",
    )
    return out


def friction_rows(
    rig: RigVector,
    truth_file: Path,
    controller_file: Path,
    sizes: Sizes,
    seed: int,
    noise_Pa: float,
) -> list[tuple[float, ...]]:
    """Closed-loop constant-velocity moves: the old controller drives the plant (C loop).

    At each load the controller is :func:`friction_controller`'s: the load moved, the
    experiments' supervision allowances.
    """
    rows: list[tuple[float, ...]] = []
    run = 0
    with tempfile.TemporaryDirectory() as tmp:
        for m in sizes.friction_loads_kg:
            ctrl = friction_controller(controller_file, m, Path(tmp) / f"controller_{m:g}.toml")
            runner: LoopRunner | None = None
            for speed in sizes.friction_speeds_m_per_s:
                for z0, z1 in (FRICTION_Z, FRICTION_Z[::-1]):
                    run += 1
                    sc = friction_move_scenario(truth_file, ctrl, run, z0, z1, speed)
                    if runner is None:  # one controller build per load; a move changes the plan
                        runner = LoopRunner.for_scenario(sc)
                    runner.move, runner.n_steps = dict(sc.move), sc.n_steps
                    plant = rig.replace(mass=m, mass_after=m)
                    res = runner.run(plant, pressure_noise(sc.n_steps, noise_Pa, seed + run))
                    if res.plant_status:
                        raise RuntimeError(f"friction move {run} left the plant's domain")
                    stopped = res.col("status").astype(int) & status_bit("SAFE_STOP")
                    if np.any(stopped):
                        raise RuntimeError(
                            f"friction move {run}: the controller of {controller_file} stopped "
                            f"on a sensor fault at t = "
                            f"{res.col('t_s')[np.argmax(stopped != 0)]:.3f} s (pressure noise "
                            f"{noise_Pa:g} Pa; its supervision expects sensors.pressure_noise_Pa):"
                            " no constant-velocity move to log"
                        )
                    t, z, p = res.col("t_s"), res.col("z_meas_m"), res.col("p_meas_Pa")
                    every = sizes.friction_every
                    rows += [(run, t[k], z[k], p[k], m) for k in range(0, t.size, every)]
    return rows


MOTION = ("run", "t_s", "z_m", "p_Pa", "load_kg")
MOTION_FMT = ("%d", "%.3f", "%.6f", "%.1f", "%.1f")


def choked_equivalent_C(rig: RigVector) -> float:
    """The plant's ISO 6358 sonic conductance per volt, m^3/(s Pa V)."""
    return float(rig.values[INDEX["iso_C"]])


def true_effects(rig: RigVector, imp: Imperfections) -> dict[str, Any]:
    """The true values of the effects, for ``true_effects.toml`` and the recovery tests."""
    return {
        "hysteresis_fraction": imp.hysteresis_fraction,
        "hysteresis_displacement_m": imp.hysteresis_displacement_m,
        "pressure_offset_Pa": imp.sensor_offset_Pa,
        "flow": imp.flow,
        "critical_ratio": imp.critical_ratio if imp.flow == "iso6358" else 0.0,
        "sonic_conductance_m3_per_sPa_per_V": choked_equivalent_C(rig)
        if imp.flow == "iso6358"
        else 0.0,
        "pressure_noise_Pa": imp.pressure_noise_Pa,
        "encoder_resolution_m": ENCODER_M,
        "spool_tau_s": imp.spool_tau_s,
    }


def read_true_effects(path: str | Path) -> Imperfections:
    """The imperfections of a dataset's ``true_effects.toml`` (the inverse of :func:`true_effects`).

    Parameters
    ----------
    path : str or Path
        The file (its ``[effects]`` table).

    Returns
    -------
    Imperfections
        The effects the dataset was made with (the plant's choked-equivalent conductance is
        implied by ``flow``).
    """
    e = tomllib.loads(Path(path).read_text(encoding="utf-8"))["effects"]
    return Imperfections(
        hysteresis_fraction=float(e["hysteresis_fraction"]),
        hysteresis_displacement_m=float(e["hysteresis_displacement_m"]),
        sensor_offset_Pa=float(e["pressure_offset_Pa"]),
        flow=str(e["flow"]),
        critical_ratio=float(e["critical_ratio"]) if e["flow"] == "iso6358" else 0.3,
        pressure_noise_Pa=float(e["pressure_noise_Pa"]),
        spool_tau_s=float(e["spool_tau_s"]),
    )


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    return repr(float(v)) if isinstance(v, float) else str(v)


def write_dataset(
    out: str | Path,
    truth_file: str | Path,
    controller_file: str | Path,
    imp: Imperfections,
    sizes: Sizes | None = None,
    seed: int = 20261216,
    readme: str | None = None,
) -> dict[str, Any]:
    """Simulate every experiment on the independent plant and write the dataset.

    Parameters
    ----------
    out : str or Path
        Directory (created).
    truth_file : str or Path
        Parameter file of the true rig (A(z), V(z), valve, friction); copied as
        ``true_params.toml``.
    controller_file : str or Path
        Parameter file of the controller that drives the friction moves (the old one).
    imp : Imperfections
        The effects.
    sizes : Sizes, optional
        Experiment sizes (default: the full dataset).
    seed : int
        Seed of every random draw.
    readme : str, optional
        README text (default: none written).

    Returns
    -------
    dict
        :func:`true_effects`.
    """
    sizes = Sizes() if sizes is None else sizes
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    truth_file = Path(truth_file)
    rig = truth_vector(truth_file, imp)
    src = "independent plant pamgen.sim.rig, identify/simulated_data.py; effects: true_effects.toml"
    sensors = f"encoder 1 um, pressure noise {imp.pressure_noise_Pa:g} Pa"
    (d / "true_params.toml").write_text(truth_file.read_text(encoding="utf-8"), encoding="utf-8")
    eff = true_effects(rig, imp)
    (d / "true_effects.toml").write_text(
        "# the TRUE effects of this synthetic dataset (identify/simulated_data.py): known, "
        "not identified\n"
        "[effects]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in eff.items()),
        encoding="utf-8",
    )
    write_csv(
        d / "volume.csv",
        ("z_m", "V_m3"),
        volume_rows(rig, seed + 1),
        [f"volume experiment ({src}); V noise 3 mL"],
        ("%.6f", "%.9e"),
    )
    write_csv(
        d / "valve.csv",
        ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3"),
        valve_rows(rig, imp, sizes, seed + 2),
        [f"closed-vessel valve experiment ({src}); {sensors}, isothermal 10 L vessel"],
        ("%d", "%.3f", "%.3f", "%.1f", "%.6g"),
    )
    write_csv(
        d / "area.csv",
        MOTION,
        area_rows(rig, imp, sizes, seed + 100),
        [f"area experiment, slow ramps ({src}); {sensors}"],
        MOTION_FMT,
    )
    if sizes.friction_loads_kg:  # optional experiment
        write_csv(
            d / "friction.csv",
            MOTION,
            friction_rows(
                rig, truth_file, Path(controller_file), sizes, seed + 200, imp.pressure_noise_Pa
            ),
            [f"friction experiment, closed-loop constant-velocity moves ({src}); {sensors}"],
            MOTION_FMT,
        )
    if readme is not None:
        (d / "README.md").write_text(readme, encoding="utf-8")
    return eff


def describe(imp: Imperfections) -> list[tuple[str, str]]:
    """(effect, value) rows of the README."""
    rows = [
        (
            "muscle-force hysteresis (Dahl, F = F_m (1 - alpha h))",
            f"alpha = {imp.hysteresis_fraction:g} ({100 * imp.hysteresis_fraction:g} % of F_m), "
            f"reversal length delta = {imp.hysteresis_displacement_m:g} m"
            if imp.hysteresis_fraction
            else "off",
        ),
        (
            "pressure-sensor offset (every reading, muscle and vessel)",
            f"{imp.sensor_offset_Pa:+g} Pa" if imp.sensor_offset_Pa else "off",
        ),
        (
            "valve orifice law",
            f"ISO 6358, critical ratio b = {imp.critical_ratio:g}, sonic conductance with the "
            "choked flow of Saint-Venant at the same opening"
            if imp.flow == "iso6358"
            else "Saint-Venant (eq. 5)",
        ),
        ("pressure noise", f"Gaussian, standard deviation {imp.pressure_noise_Pa:g} Pa"),
        ("encoder", f"{ENCODER_M:g} m count, rounded"),
        ("valve spool", f"first-order lag {imp.spool_tau_s:g} s"),
    ]
    return rows
