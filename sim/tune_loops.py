"""The closed-loop checks of ``pamgen tune``: each pole set in the generated C loop.

A pole set changes nothing in the generated C but the default parameter and gain values
(what the parameter file fixes at generation time does not depend on the poles:
``tests/sim/test_tune.py`` compares two generated directories).  The sources are
therefore generated and compiled once, from the parameter file, and every pole set runs in
them with its own parameter and gain vectors:

* **fig5 on the model**: the paper's move (``scenarios/fig5.toml``) in the C controller against
  the model-consistent truth plant (:class:`pamgen.sim.events.EventLoop`: eq. 15, the spool
  lag, RK4 with 10 substeps per sample), with the scenario's pressure noise and encoder;
* **fig5 on the independent plant**: the same move against :mod:`pamgen.sim.rig`, written
  apart from the controller's model (:class:`pamgen.sim.rig_loop.LoopRunner`), its effects off;
* **fig6 on the model**: the hold of ``scenarios/fig6.toml`` with its load step (the mass grows
  by the scenario's factor, 100/90), the disturbance the feedback bandwidth rejects.

Each gives the largest error while the reference moves (fig6: the whole run) and over the
last second, as :func:`pamgen.sim.report.metrics`.
"""

from __future__ import annotations

import math
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.codegen.generate import generate
from pamgen.model.gains import gains_function
from pamgen.model.param_errors import ParameterWarning
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.signals import FAULT_MASK
from pamgen.model.trajectory import KinematicLimits, eval_plan, plan_move
from pamgen.model.truth.setup import equilibrium_state
from pamgen.sim.events import EventLoop
from pamgen.sim.report import STATIC_WINDOW_S, metrics
from pamgen.sim.rig.cplant import loop_library
from pamgen.sim.rig.params import build_rig, read_rig_file
from pamgen.sim.rig_loop import LoopRunner, pressure_noise
from pamgen.sim.scenario import Scenario, load_scenario

#: the closed-loop bounds of a tuned design (the paper's: tests/sim/test_closed_loop.py)
LOOP_BOUNDS = {"dynamic_m": 1.0e-3, "static_m": 10.0e-6}


@dataclass(frozen=True)
class LoopError:
    """Errors of one closed-loop run, m: while the reference moves, over the last second."""

    dynamic_m: float
    static_m: float
    faults: int = 0

    def breaks(self) -> list[str]:
        """The :data:`LOOP_BOUNDS` this run breaks (and faults), as text."""
        out = []
        if not self.dynamic_m <= LOOP_BOUNDS["dynamic_m"]:
            out.append(
                f"dynamic {self.dynamic_m * 1e3:.3g} mm > {LOOP_BOUNDS['dynamic_m'] * 1e3:g} mm"
            )
        if not self.static_m <= LOOP_BOUNDS["static_m"]:
            out.append(
                f"static {self.static_m * 1e6:.3g} um > {LOOP_BOUNDS['static_m'] * 1e6:g} um"
            )
        return out + ([f"{self.faults} fault samples"] if self.faults else [])


def _errors(e: np.ndarray, moving: np.ndarray, Ts: float, faults: int = 0) -> LoopError:
    n_static = int(round(STATIC_WINDOW_S / Ts))
    if not np.all(np.isfinite(e)) or e.size == 0:
        return LoopError(math.inf, math.inf, faults)
    dyn = e[moving] if moving.any() else e
    return LoopError(float(np.max(np.abs(dyn))), float(np.max(np.abs(e[-n_static:]))), faults)


class ClosedLoops:
    """The C loops of one rig, built once, that run any pole set of it.

    Parameters
    ----------
    params_path : Path
        The rig's parameter file (generated once, with its margins only warned about).
    params : RigParams
        Its validated contents.
    generated : Path, optional
        Sources already generated from ``params_path`` (default: generated here).
    fig5, fig6 : str or Path
        The scenarios whose move (fig5) and hold with load step (fig6) are run.
    """

    def __init__(
        self,
        params_path: Path,
        params: RigParams,
        generated: Path | None = None,
        fig5: str | Path = "fig5",
        fig6: str | Path = "fig6",
    ) -> None:
        self.params, self.params_path = params, Path(params_path)
        self.fig5, self.fig6 = load_scenario(fig5), load_scenario(fig6)
        self._tmp = tempfile.TemporaryDirectory(prefix="pamgen-tune-")
        if generated is not None:  # the caller's generated sources of params_path
            self.gen = Path(generated)
        else:
            self.gen = Path(self._tmp.name) / "generated"
            with warnings.catch_warnings():  # the file's own margins: what tune is run to fix
                warnings.simplefilter("ignore", ParameterWarning)
                generate(params_path, self.gen, margins="warn")
        self.library = str(loop_library(self.gen))
        self.Ts = params.controller.sample_period_s
        self._gains = gains_function()

    def close(self) -> None:
        """Remove the generated sources (the compiled libraries stay in the cache)."""
        self._tmp.cleanup()

    def _vectors(self, ctrl: RigParams) -> tuple[np.ndarray, np.ndarray]:
        prm = np.asarray(flatten(ctrl), float)
        return prm, np.asarray(self._gains(prm), float).ravel()

    def _reference(self, sc: Scenario) -> np.ndarray:
        mv = sc.move
        lim = KinematicLimits(mv["v_max_m_per_s"], mv["a_max_m_per_s2"], mv["j_max_m_per_s3"])
        t = np.arange(self._steps(sc)) * self.Ts
        return eval_plan(plan_move(mv["z0_m"], mv["z1_m"], lim), t - mv["t_start_s"])

    def _steps(self, sc: Scenario) -> int:
        return int(round(sc.duration_s / self.Ts))

    def fig5_model(self, ctrl: RigParams) -> LoopError:
        """The fig5 move: the C controller of ``ctrl`` against the model-consistent truth."""
        sc, tr = self.fig5, self.fig5.truth
        ref = self._reference(sc)
        res = EventLoop(ctrl, self.gen).run(
            self.params,
            equilibrium_state(self.params, sc.move["z0_m"]),
            ref,
            p_noise_Pa=pressure_noise(len(ref), tr["pressure_noise_Pa"], tr["seed"]),
            spool_tau_s=tr["spool_tau_s"],
            encoder_res_m=tr["encoder_resolution_m"],
        )
        faults = int(np.sum(res.status & FAULT_MASK != 0))
        return _errors(res.error, ref[:, 1] != 0.0, self.Ts, faults)

    def fig6_model(self, ctrl: RigParams) -> LoopError:
        """The fig6 hold with its load step, the C controller of ``ctrl`` on the model truth."""
        sc, tr = self.fig6, self.fig6.truth
        ref = self._reference(sc)
        n = len(ref)
        m0 = self.params.load.mass_kg
        mass = np.full(n, m0)
        if tr["mass_step_time_s"] is not None:
            factor = tr["mass_step_kg"] / sc.truth_params().load.mass_kg
            mass[int(round(tr["mass_step_time_s"] / self.Ts)) :] = m0 * factor
        res = EventLoop(ctrl, self.gen).run(
            self.params,
            equilibrium_state(self.params, sc.move["z0_m"]),
            ref,
            mass_kg=mass,
            p_noise_Pa=pressure_noise(n, tr["pressure_noise_Pa"], tr["seed"]),
            spool_tau_s=tr["spool_tau_s"],
            encoder_res_m=tr["encoder_resolution_m"],
        )
        faults = int(np.sum(res.status & FAULT_MASK != 0))
        return _errors(res.error, ref[:, 1] != 0.0, self.Ts, faults)

    def ramp_noise(
        self, ctrl: RigParams, v: float, pressure: bool = True, encoder: bool = True
    ) -> float:
        """RMS change of the valve command when the sensors' errors are added, V.

        A cruise at ``v`` through mid-range (1.4 s, the first 0.6 s left out), the C
        controller of ``ctrl`` against the model-consistent truth, run with the pressure
        noise of the rig's ``sensors`` (``pressure``) and its encoder count (``encoder``), and
        without either: what the noise-driven valve activity of
        :func:`pamgen.model.loop_noise.valve_noise` predicts.
        """
        p, n = self.params, 1400
        t = np.arange(n) * self.Ts
        mid = 0.5 * (p.controller.z_min_m + p.controller.z_max_m)
        ref = np.column_stack([mid + v * (t - t[-1] / 2), np.full(n, v), np.zeros((n, 2))])
        x0 = equilibrium_state(p, ref[0, 0])
        x0[2] = v
        loop = EventLoop(ctrl, self.gen)
        noise = pressure_noise(n, p.sensors.pressure_noise_Pa, 7) if pressure else None
        q = p.sensors.encoder_resolution_m if encoder else 1e-12
        u = loop.run(p, x0, ref, p_noise_Pa=noise, encoder_res_m=q).col("valve_V")
        clean = loop.run(p, x0, ref, encoder_res_m=1e-12).col("valve_V")
        settled = t > 0.6  # the start transient gone
        return float(np.sqrt(np.mean((u - clean)[settled] ** 2)))

    def fig5_independent(self, ctrl: RigParams) -> LoopError:
        """The fig5 move against the independent plant of the rig (its effects off)."""
        sc = self.fig5
        prm, gains = self._vectors(ctrl)
        runner = LoopRunner(self.library, prm, gains, dict(sc.move), self.Ts, self._steps(sc))
        rig = build_rig(read_rig_file(self.params_path), sc.truth)
        tr = sc.truth
        res = runner.run(rig, pressure_noise(self._steps(sc), tr["pressure_noise_Pa"], tr["seed"]))
        m = metrics(res, self.Ts, sc.duration_s)
        if m["diverged"]:
            return LoopError(math.inf, math.inf, m["fault_steps"])
        return LoopError(m["max_dynamic_error_m"], m["static_error_m"], m["fault_steps"])
