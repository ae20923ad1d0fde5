"""Frequency sweep of the nonlinear C loop at the valve command.

An independent check of :mod:`pamgen.sim.analysis.margins`.
:func:`sweep_loop_gain` runs the generated controller against the truth plant (the harness,
``sim/csim/harness_loop.h``, with the consistent truth, :func:`pamgen.sim.simulate.run_truth`)
along a steady motion through an operating point, injects a small sine at the loop break
(added to the valve command, which the harness delays first) and estimates
L(omega) = -U_ret/U_in from the fundamental of the command returned at the break and of the
plant's input, fitted by least squares over whole periods (with an offset and a linear trend:
the operating point drifts along the motion).  :func:`run_loop` is one run of that loop (also
without injection: where the linearised loop is unstable, the nonlinear one settles into a
limit cycle).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.model.loop_linear import Linearizer, LoopSettings
from pamgen.model.parameters import RigParams, flatten
from pamgen.sim import harness
from pamgen.sim.result import record_columns
from pamgen.sim.simulate import generated_dir_for, library, run_truth, truth_settings

#: the record of a run: the signals, then the command the plant received
_COLUMNS = record_columns((), "plant")


def _generated_gains(gen: Path, prm: np.ndarray) -> np.ndarray:
    """``pam_gains_compute`` of the generated C for ``prm`` (gains and derived constants)."""
    dll = library(gen)
    g = np.zeros(dll.pam_hn_gains_size())
    dll.pam_gains_compute(harness.ptr(prm), harness.ptr(g))
    return g


def _phasor(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    """Complex amplitude of the omega component of y (offset and trend removed)."""
    basis = np.column_stack([np.ones_like(t), t, np.cos(omega * t), np.sin(omega * t)])
    c = np.linalg.lstsq(basis, y, rcond=None)[0]
    return complex(c[2], -c[3])


@dataclass(frozen=True)
class LoopRun:
    """One run of the nonlinear C loop (:func:`run_loop`), per sample.

    Attributes
    ----------
    t_s : numpy.ndarray
        Sample instants, s.
    returned_V : numpy.ndarray
        The command returned at the break (the controller's output after the delay), V.
    plant_in_V : numpy.ndarray
        The plant's input (returned plus injected), V.
    status : numpy.ndarray
        The controller's status word.
    """

    t_s: np.ndarray
    returned_V: np.ndarray
    plant_in_V: np.ndarray
    status: np.ndarray


def run_loop(
    params: RigParams,
    z_m: float,
    v_m_per_s: float,
    inject_V: np.ndarray,
    t_mid_s: float,
    *,
    spool_tau_s: float = 3.0e-3,
    delay_samples: int = 1,
    substeps: int = 10,
    generated_dir: Path | None = None,
) -> LoopRun:
    """Run the nonlinear C loop along a steady motion through an operating point.

    Parameters
    ----------
    params : RigParams
        The rig (controller and plant).
    z_m, v_m_per_s : float
        The reference moves at v (m/s) and passes z (m) at ``t_mid_s``.
    inject_V : numpy.ndarray
        Signal added to the valve command at the break, one value per sample, V (its length
        is the run's).
    t_mid_s : float
        When the reference passes z, s.
    spool_tau_s, delay_samples, substeps : float, int, int
        As :class:`pamgen.model.loop_linear.LoopSettings`.
    generated_dir : Path, optional
        Generated sources of ``params`` (default: generated and cached).

    Returns
    -------
    LoopRun
        The samples of the run.
    """
    gen = Path(generated_dir) if generated_dir else generated_dir_for(params)
    prm = np.asarray(flatten(params), float)
    Ts = params.controller.sample_period_s
    inject = np.ascontiguousarray(inject_V, float)
    n = len(inject)
    t = np.arange(n) * Ts
    z_ref = z_m + v_m_per_s * (t - t_mid_s)
    ref = np.column_stack([z_ref, np.full(n, v_m_per_s), 0 * t, 0 * t])
    lin = Linearizer(params, LoopSettings(spool_tau_s, delay_samples, substeps))
    x0, _, _ = lin.operating_point(float(z_ref[0]), v_m_per_s)
    x0[3] = params.valve.zero_shift_V
    # exact readings (encoder count 0, no noise); the controller's parameters are the plant's
    cfg = harness.config(
        Ts, n, len(_COLUMNS), mass=(params.load.mass_kg, -1.0, 0.0), delay_samples=delay_samples
    )
    rec = run_truth(
        gen,
        prm,
        _generated_gains(gen, prm),
        prm,
        truth_settings(spool_tau_s, 0.0, substeps=substeps),
        x0,
        cfg,
        ref=ref,
        injections=harness.Injections(u_inject_V=inject),
    ).data
    u = rec[:, _COLUMNS.index("valve_V")]
    # the command returned at the break: the delay line's output (before the first command
    # arrives, the first command)
    returned = u[np.maximum(np.arange(n) - delay_samples, 0)]
    status = rec[:, _COLUMNS.index("status")]
    return LoopRun(t, returned, rec[:, _COLUMNS.index("valve_applied_V")], status)


def sweep_loop_gain(
    params: RigParams,
    z_m: float,
    v_m_per_s: float,
    omegas: np.ndarray,
    *,
    amplitude_V: float = 0.01,
    periods: int = 4,
    settle_s: float = 0.4,
    transient_s: float = 0.3,
    spool_tau_s: float = 3.0e-3,
    delay_samples: int = 1,
    substeps: int = 10,
    generated_dir: Path | None = None,
) -> np.ndarray:
    """L(omega) of the nonlinear C loop, one run per frequency.

    Parameters
    ----------
    params : RigParams
        The rig (controller and plant).
    z_m, v_m_per_s : float
        The operating point: the reference moves at v and passes z in the middle of the
        measurement window.
    omegas : numpy.ndarray
        Frequencies, rad/s.
    amplitude_V : float
        Amplitude of the injected sine, V.
    periods : int
        Whole periods of the fit window.
    settle_s : float
        Time before the injection starts, s.
    transient_s : float
        Time from the start of the injection to the start of the fit window, s (the
        closed loop's transient after the sine switches on decays).
    spool_tau_s, delay_samples, substeps, generated_dir
        As :func:`run_loop`.

    Returns
    -------
    numpy.ndarray
        Complex L(omega).
    """
    Ts = params.controller.sample_period_s
    out = []
    for w in np.asarray(omegas, float):
        window = periods * 2.0 * np.pi / w
        start = settle_s + transient_s
        n = int(np.ceil((start + window) / Ts))
        t = np.arange(n) * Ts
        inject = np.where(t >= settle_s, amplitude_V * np.sin(w * (t - settle_s)), 0.0)
        run = run_loop(
            params,
            z_m,
            v_m_per_s,
            inject,
            start + 0.5 * window,
            spool_tau_s=spool_tau_s,
            delay_samples=delay_samples,
            substeps=substeps,
            generated_dir=generated_dir,
        )
        m = t >= start
        out.append(-_phasor(t[m], run.returned_V[m], w) / _phasor(t[m], run.plant_in_V[m], w))
    return np.array(out)
