"""Closed loop with injected events: the generated C controller against the truth plant.

:class:`EventLoop` runs the harness (``sim/csim/harness_loop.h``) with the model-consistent truth
plant (eq. 15 plus the valve-spool lag, :mod:`pamgen.model.truth.plant`; library of
:func:`pamgen.sim.simulate.library`), the caller's reference and per-sample events: encoder
glitches, frozen readings, a stuck, scaled or wrong pressure reading, reference spikes and
steps, a corrupted controller state, a changing load (:class:`pamgen.sim.harness.Injections`;
against the independent plant: :meth:`pamgen.sim.rig_loop.LoopRunner.run`).  The robustness
tests (tests/sim/test_closed_loop_events.py) and the robustness study use it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.gains import gains_function
from pamgen.model.parameters import RigParams, flatten
from pamgen.sim import harness
from pamgen.sim.result import SimResult, record_columns
from pamgen.sim.simulate import generated_dir_for, run_truth, truth_settings

#: the record: every signal, the command the plant received, the controller state
COLUMNS: tuple[str, ...] = record_columns((), "state")


@dataclass(frozen=True)
class EventResult(SimResult):
    """The record of one run (:data:`COLUMNS`) and the reference it followed.

    A :class:`~pamgen.sim.result.SimResult` with the event analyses.

    Attributes
    ----------
    ref : numpy.ndarray
        (n_steps, 4) reference.
    sample_period_s : float
        Ts, s.
    """

    columns: tuple[str, ...] = COLUMNS
    ref: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    sample_period_s: float = 1e-3

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self.col("t_s")

    @property
    def error(self) -> np.ndarray:
        """True tracking error z - z_d, m."""
        return self.col("z_m") - self.ref[:, 0]

    @property
    def status(self) -> np.ndarray:
        """Status bits per sample."""
        return self.col("status").astype(np.int64)

    def settle_time(self, after_s: float, tol_m: float) -> float:
        """Time after ``after_s`` from which |e| stays <= tol_m to the end (inf if never), s."""
        mask = self.t >= after_s - 1e-12
        bad = np.nonzero(mask & (np.abs(self.error) > tol_m))[0]
        if bad.size == 0:
            return 0.0
        last = bad[-1]
        if last == len(self.t) - 1:
            return float("inf")
        return float(self.t[last + 1] - after_s)

    def saturated_fraction(self, after_s: float) -> float:
        """Fraction of samples after ``after_s`` with the valve at a voltage limit."""
        mask = self.t >= after_s - 1e-12
        sat = (self.status & sg.status_bit("VALVE_SATURATED")) != 0
        return float(np.mean(sat[mask])) if mask.any() else 0.0

    def longest_saturation_s(self, after_s: float = 0.0) -> float:
        """Longest run of consecutive saturated samples after ``after_s``, s."""
        sat = ((self.status & sg.status_bit("VALVE_SATURATED")) != 0) & (self.t >= after_s)
        best = run = 0
        for s in sat:
            run = run + 1 if s else 0
            best = max(best, run)
        return best * self.sample_period_s


class EventLoop:
    """The generated C controller of one parameter set in a closed loop with events.

    Parameters
    ----------
    ctrl_params : RigParams
        The controller's parameters (generated, compiled and cached on first use).
    generated_dir : Path, optional
        Already generated sources of ``ctrl_params``.
    """

    def __init__(self, ctrl_params: RigParams, generated_dir: Path | None = None) -> None:
        self.params = ctrl_params
        self.generated = Path(generated_dir) if generated_dir else generated_dir_for(ctrl_params)
        self.prm = np.asarray(flatten(ctrl_params), float)
        self.gains = np.asarray(gains_function()(self.prm), float).ravel()

    def run(
        self,
        truth: RigParams,
        x0: np.ndarray,
        ref: np.ndarray,
        *,
        mass_kg: np.ndarray | float | None = None,
        p_noise_Pa: np.ndarray | None = None,
        spool_tau_s: float = 3.0e-3,
        encoder_res_m: float = 1.0e-6,
        substeps: int = 10,
        injections: harness.Injections | None = None,
        **faults: Any,
    ) -> EventResult:
        """Run the closed loop for ``len(ref)`` samples.

        Parameters
        ----------
        truth : RigParams
            Parameters of the simulated rig.
        x0 : array_like
            Initial truth state ``[p (Pa), z (m), zdot (m/s), u_spool (V)]``.
        ref : numpy.ndarray
            (n, 4) reference per sample.
        mass_kg : array_like or float, optional
            Moving mass per sample (default: the truth's).
        p_noise_Pa : numpy.ndarray, optional
            Pressure noise per sample, Pa.
        spool_tau_s, encoder_res_m : float
            Valve-spool time constant (s) and encoder count (m) of the truth.
        substeps : int
            RK4 steps per sample.
        injections : pamgen.sim.harness.Injections, optional
            Faults per sample.
        **faults
            Fields of :class:`~pamgen.sim.harness.Injections` given one by one (e.g.
            ``z_offset_m=...``); they replace those of ``injections``.

        Returns
        -------
        EventResult
            The record.
        """
        ref = np.ascontiguousarray(ref, float)
        n = ref.shape[0]
        Ts = self.params.controller.sample_period_s
        cfg = harness.config(Ts, n, len(COLUMNS), mass=(truth.load.mass_kg, -1.0, 0.0))
        rec = run_truth(
            self.generated,
            self.prm,
            self.gains,
            np.asarray(flatten(truth), float),
            truth_settings(spool_tau_s, encoder_res_m, substeps=substeps),
            np.asarray(x0, float),
            cfg,
            ref=ref,
            mass_kg=mass_kg,
            noise_Pa=p_noise_Pa,
            injections=replace(injections or harness.Injections(), **faults),
        )
        return EventResult(rec.data, rec.wall_time_s, ref=ref, sample_period_s=Ts)


def hold(z_m: float, n: int) -> np.ndarray:
    """Reference that holds ``z_m`` for ``n`` samples ((n, 4) array)."""
    ref = np.zeros((n, 4))
    ref[:, 0] = z_m
    return ref
