"""Closed loop in C: the generated controller and planner against the independent plant.

:func:`run_closed_loop` runs a scenario (its ``[truth]`` selects the effects) through the
harness (``sim/csim/harness_loop.h``) with the independent plant (``sim/rig/csrc/rig_loop.c``);
:class:`LoopRunner` holds a built library and the controller's vectors, so that many plants
(``pamgen robustness``) run without re-preparing anything, with or without injected faults
(:class:`pamgen.sim.harness.Injections`).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.model.parameters import flatten
from pamgen.sim import harness
from pamgen.sim.result import SimResult, record_columns
from pamgen.sim.rig.cplant import loop_library
from pamgen.sim.rig.effects import default_effects
from pamgen.sim.rig.params import N_STATES, RigVector, build_rig, read_rig_file
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.scenario import Scenario

#: the plant's own columns (``rig_loop.c`` PAM_RIG_LOOP_COLUMNS)
RIG_OWN: tuple[str, ...] = ("hys_state", "p_sensor_state_Pa", "spool_rate_V_per_s")
#: the loop's record: the consistent loop's columns, the plant's own, the harness's tail
RIG_COLUMNS: tuple[str, ...] = record_columns(RIG_OWN, "plant")


def rig_vector(sc: Scenario, scale: dict[str, float] | None = None) -> RigVector:
    """The independent plant of a scenario.

    Parameters
    ----------
    sc : Scenario
        The scenario; a consistent-truth scenario gives the plant with every effect off.
    scale : dict, optional
        Factors multiplied into the scenario's ``[truth.scale]`` (robustness draws).

    Returns
    -------
    RigVector
        Parameters of the plant.
    """
    effects = sc.truth.get("effects") or default_effects()
    if scale:
        effects = {**effects, "scale": dict(effects["scale"])}
        for k, f in scale.items():
            effects["scale"][k] *= float(f)
    return build_rig(read_rig_file(sc.params_path), sc.truth, effects)


def record_state(res: SimResult, k: int) -> np.ndarray:
    """The full plant state at the start of sample ``k`` of a :data:`RIG_COLUMNS` record."""
    names = (
        "p_Pa",
        "z_m",
        "zdot_m_per_s",
        "u_spool_V",
        "spool_rate_V_per_s",
        "hys_state",
        "p_sensor_state_Pa",
    )
    return np.array([res.data[k, res.columns.index(n)] for n in names])


def pressure_noise(n: int, sigma: float, seed: int) -> np.ndarray:
    """Seeded Gaussian pressure noise, ``default_rng(seed).normal(0, sigma, n)``, Pa."""
    return np.random.default_rng(seed).normal(0.0, sigma, n)


def loop_dll(lib: str) -> ctypes.CDLL:
    """The loop library ``lib`` (:func:`pamgen.sim.rig.cplant.loop_library`), loaded and checked."""
    return _dll(lib)


@cache
def _dll(lib: str) -> ctypes.CDLL:
    dll = ctypes.CDLL(lib)
    harness.bind(dll, "pam_rig_loop_run", RIG_OWN)
    dll.pam_rig_loop_columns.restype = ctypes.c_char_p
    if tuple(dll.pam_rig_loop_columns().decode().rstrip(",").split(",")) != RIG_OWN:
        raise harness.LayoutError("rig_loop.c and pamgen.sim.rig_loop disagree on the columns")
    return dll


@dataclass
class LoopRunner:
    """A built closed loop: controller vectors, scenario move, library.

    Attributes
    ----------
    library : str
        Path of the loop library (:func:`pamgen.sim.rig.cplant.loop_library`).
    ctrl_params, gains : numpy.ndarray
        The controller's flat parameter and gain vectors.
    move : dict
        The scenario's ``[move]`` (re-targets included).
    sample_period_s : float
        Control period, s.
    n_steps : int
        Samples per run.
    """

    library: str
    ctrl_params: np.ndarray
    gains: np.ndarray
    move: dict[str, float]
    sample_period_s: float
    n_steps: int

    @classmethod
    def for_scenario(cls, sc: Scenario, generated_dir: Path | None = None) -> LoopRunner:
        """Prepare the loop of a scenario (generates the controller if needed)."""
        # here, not at the top: both load CasADi, which the robustness workers never need
        from pamgen.model.gains import gains_function
        from pamgen.sim.simulate import generated_dir_for

        ctrl = sc.controller_params()
        gen = generated_dir_for(ctrl) if generated_dir is None else Path(generated_dir)
        c_prm = np.asarray(flatten(ctrl), float)
        gains = np.asarray(gains_function()(c_prm), float).ravel()
        return cls(
            str(loop_library(gen)),
            c_prm,
            gains,
            dict(sc.move),
            ctrl.controller.sample_period_s,
            sc.n_steps,
        )

    def run(
        self,
        rig: RigVector,
        noise_Pa: np.ndarray,
        control_on: bool = True,
        x0: np.ndarray | None = None,
        injections: harness.Injections | None = None,
        ref: np.ndarray | None = None,
    ) -> SimResult:
        """One closed-loop run.

        Parameters
        ----------
        rig : RigVector
            The plant.
        noise_Pa : numpy.ndarray
            Pressure noise of every sample, Pa (length ``n_steps``).
        control_on : bool
            False: outer loop off (static compensation only).
        x0 : numpy.ndarray, optional
            Initial plant state; default: at rest at the move's start.
        injections : pamgen.sim.harness.Injections, optional
            Sensor, state and command faults per sample.
        ref : numpy.ndarray, optional
            ``(n_steps, 4)`` reference of every sample (z [m], zdot [m/s], zddot [m/s^2],
            zdddot [m/s^3]) fed to the controller as it is, as a motion generator of the
            user's would: it replaces the scenario's planned move (and its re-targets).

        Returns
        -------
        SimResult
            Record (:data:`RIG_COLUMNS`), truncated at the sample where the plant left its
            domain (``plant_status`` then non-zero).
        """
        dll = _dll(self.library)
        mv = self.move
        x = RigPhysics(rig).rest_state(mv["z0_m"]) if x0 is None else np.asarray(x0, float)
        if x.shape != (N_STATES,):
            raise ValueError(f"x0 must have {N_STATES} entries")
        noise = np.ascontiguousarray(noise_Pa, float)
        if noise.shape != (self.n_steps,):
            raise ValueError(f"noise must have {self.n_steps} samples")
        prm = np.ascontiguousarray(rig.values, float)
        cfg = harness.config(
            self.sample_period_s,
            self.n_steps,
            len(RIG_COLUMNS),
            control_on=control_on,
            move=mv,
            mass=(rig.mass, rig.mass_step_t, rig.mass_after),
            delay_samples=int(rig.delay),
            u_init_V=rig.u_zero,  # the valve's own zero before the first command arrives
        )
        head = [harness.ptr(a) for a in (self.ctrl_params, self.gains, prm)]
        x = np.ascontiguousarray(x, float)
        rec = harness.call(
            dll.pam_rig_loop_run, (*head, harness.ptr(x)), cfg, noise_Pa=noise,
            injections=injections, ref=ref,
        )  # fmt: skip
        return SimResult(rec.data, rec.wall_time_s, RIG_COLUMNS, rec.plant_status)


def run_closed_loop(
    sc: Scenario,
    seed: int | None = None,
    noise: bool = True,
    control_on: bool = True,
    rig: RigVector | None = None,
    **kw: Any,
) -> SimResult:
    """Run a scenario with the generated C controller against the independent plant.

    Parameters
    ----------
    sc : Scenario
        The scenario (its ``[truth]`` effects; a consistent-truth scenario runs with none).
    seed : int, optional
        Noise seed; default the scenario's ``truth.seed``.
    noise : bool
        False: no pressure noise (quantisation and every effect stay).
    control_on : bool
        False: outer loop off.
    rig : RigVector, optional
        A plant other than the scenario's (e.g. a robustness draw).
    **kw
        Passed to :meth:`LoopRunner.for_scenario` (``generated_dir``).

    Returns
    -------
    SimResult
        The record (:data:`RIG_COLUMNS`).
    """
    runner = LoopRunner.for_scenario(sc, **kw)
    s = sc.truth["seed"] if seed is None else seed
    sigma = sc.truth["pressure_noise_Pa"] if noise else 0.0
    return runner.run(
        rig_vector(sc) if rig is None else rig,
        pressure_noise(sc.n_steps, sigma, s),
        control_on,
    )
