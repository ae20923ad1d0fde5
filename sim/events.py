"""Closed loop with injected events: the generated C controller against the truth plant.

:class:`EventLoop` compiles ``csim/event_loop.c`` with the generated sources of a controller
parameter set and runs the closed loop against the model-consistent truth plant (eq. 15 plus
the valve-spool lag, :mod:`pamgen.model.truth.plant`) with per-sample events: encoder glitches,
a stuck or wrong pressure reading, reference spikes and steps, a corrupted controller state, a
changing load.  The robustness tests (tests/sim/test_robustness.py) and the robustness study use it.
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.core import resources
from pamgen.model import signals as sg
from pamgen.model.gains import gains_function
from pamgen.model.parameters import RigParams, flatten

SOURCE = resources.folder("sim/csim") / "event_loop.c"
COLUMNS: tuple[str, ...] = (
    ("t_s", "z_m", "zdot_m_per_s", "p_Pa", "u_spool_V", "z_meas_m", "p_meas_Pa")
    + ("valve_V", "status")
    + tuple(d.name for d in sg.DIAG)
    + tuple(f"state_{s.name}" for s in sg.CONTROLLER_STATE)
)


class _Config(ctypes.Structure):
    _fields_ = [
        ("sample_period_s", ctypes.c_double),
        ("spool_tau_s", ctypes.c_double),
        ("encoder_res_m", ctypes.c_double),
        ("substeps", ctypes.c_int),
        ("n_steps", ctypes.c_int),
    ]


class _Inputs(ctypes.Structure):
    _fields_ = [
        (n, ctypes.c_void_p)
        for n in ("ref", "mass_kg", "z_offset_m", "p_override_Pa", "p_noise_Pa", "poison_state")
    ]


@dataclass(frozen=True)
class EventResult:
    """Recorded signals of one run (one row per sample) and the reference it followed.

    Attributes
    ----------
    data : numpy.ndarray
        (n_steps, len(COLUMNS)).
    ref : numpy.ndarray
        (n_steps, 4) reference.
    sample_period_s : float
        Ts, s.
    """

    data: np.ndarray
    ref: np.ndarray
    sample_period_s: float

    def col(self, name: str) -> np.ndarray:
        """One signal by its :data:`COLUMNS` name."""
        return self.data[:, COLUMNS.index(name)]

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
        from pamgen.sim.simulate import generated_dir_for

        self.params = ctrl_params
        gen = Path(generated_dir) if generated_dir else generated_dir_for(ctrl_params)
        h = hashlib.sha256(SOURCE.read_bytes())
        for f in sorted(gen.glob("*.[ch]")):
            h.update(f.read_bytes())
        lib = resources.cache_dir("events") / f"libevents-{h.hexdigest()[:16]}.so"
        if not lib.exists():
            compile_c([SOURCE, *sorted(gen.glob("*.c"))], lib, "double", include=[gen])
        self._dll = ctypes.CDLL(str(lib))
        if self._dll.pam_ev_ncol() != len(COLUMNS):
            raise RuntimeError("event_loop.c and pamgen.sim.events disagree on the columns")
        self.prm = np.asarray(flatten(ctrl_params), float)
        self.gains = np.asarray(gains_function()(self.prm), float).ravel()

    def run(
        self,
        truth: RigParams,
        x0: np.ndarray,
        ref: np.ndarray,
        *,
        mass_kg: np.ndarray | float | None = None,
        z_offset_m: np.ndarray | None = None,
        p_override_Pa: np.ndarray | None = None,
        p_noise_Pa: np.ndarray | None = None,
        poison_state: np.ndarray | None = None,
        spool_tau_s: float = 3.0e-3,
        encoder_res_m: float = 1.0e-6,
        substeps: int = 10,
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
        z_offset_m, p_override_Pa, p_noise_Pa, poison_state : numpy.ndarray, optional
            Per-sample encoder offset (m), pressure reading override (Pa, NaN: none), pressure
            noise (Pa), and non-zero where the state is overwritten with NaN before the step.
        spool_tau_s, encoder_res_m : float
            Valve-spool time constant (s) and encoder count (m) of the truth.
        substeps : int
            RK4 steps per sample.

        Returns
        -------
        EventResult
            The record.
        """
        ref = np.ascontiguousarray(ref, float)
        n = ref.shape[0]

        def arr(v: np.ndarray | float | None, fill: float) -> np.ndarray:
            if v is None:
                return np.full(n, fill)
            a = np.broadcast_to(np.asarray(v, float), (n,))
            return np.ascontiguousarray(a, float)

        mass = arr(mass_kg, truth.load.mass_kg)
        zoff, pov = arr(z_offset_m, 0.0), arr(p_override_Pa, np.nan)
        noise, poison = arr(p_noise_Pa, 0.0), arr(poison_state, 0.0)
        keep = (ref, mass, zoff, pov, noise, poison)
        inputs = _Inputs(*(a.ctypes.data for a in keep))
        cfg = _Config(
            self.params.controller.sample_period_s, spool_tau_s, encoder_res_m, substeps, n
        )
        t_prm = np.asarray(flatten(truth), float)
        x = np.ascontiguousarray(x0, float)
        rec = np.zeros((n, len(COLUMNS)))
        self._dll.pam_ev_run(
            ctypes.c_void_p(self.prm.ctypes.data),
            ctypes.c_void_p(self.gains.ctypes.data),
            ctypes.c_void_p(t_prm.ctypes.data),
            ctypes.byref(cfg),
            ctypes.c_void_p(x.ctypes.data),
            ctypes.byref(inputs),
            ctypes.c_void_p(rec.ctypes.data),
        )
        return EventResult(rec, ref, self.params.controller.sample_period_s)


def hold(z_m: float, n: int) -> np.ndarray:
    """Reference that holds ``z_m`` for ``n`` samples ((n, 4) array)."""
    ref = np.zeros((n, 4))
    ref[:, 0] = z_m
    return ref
