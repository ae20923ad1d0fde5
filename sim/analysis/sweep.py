"""Frequency sweep of the nonlinear C loop at the valve command.

An independent check of :mod:`pamgen.model.loop_margins`.
:func:`sweep_loop_gain` runs the generated controller against the truth plant
(``csim/break_loop.c``) along a steady motion through an operating point, injects a small
sine at the loop break (added to the valve command) and estimates L(omega) = -U_ret/U_in
from the fundamental of the command returned at the break and of the plant's input, fitted by
least squares over whole periods (with an offset and a linear trend: the operating point
drifts along the motion).  :func:`run_loop` is one run of that loop (also without injection:
where the linearised loop is unstable, the nonlinear one settles into a limit cycle).
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import compile_c
from pamgen.core import resources
from pamgen.model.parameters import RigParams, flatten

SOURCE = resources.folder("sim/csim") / "break_loop.c"


class _Config(ctypes.Structure):
    _fields_ = [
        ("sample_period_s", ctypes.c_double),
        ("spool_tau_s", ctypes.c_double),
        ("substeps", ctypes.c_int),
        ("n_steps", ctypes.c_int),
        ("delay_samples", ctypes.c_int),
    ]


def _library(gen: Path) -> ctypes.CDLL:
    h = hashlib.sha256(SOURCE.read_bytes())
    for f in sorted(gen.glob("*.[ch]")):
        h.update(f.read_bytes())
    lib = resources.cache_dir("analysis") / f"libbreak-{h.hexdigest()[:16]}.so"
    if not lib.exists():
        sources = [SOURCE, gen / "pam_controller.c", gen / "pam_gains.c", gen / "pam_params.c"]
        compile_c([*sources, gen / "pam_plant.c"], lib, "double", include=[gen])
    return ctypes.CDLL(str(lib))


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
    from pamgen.model.loop_linear import Linearizer, LoopSettings
    from pamgen.sim.simulate import generated_dir_for

    gen = Path(generated_dir) if generated_dir else generated_dir_for(params)
    dll = _library(gen)
    prm = np.asarray(flatten(params), float)
    Ts = params.controller.sample_period_s
    inject = np.ascontiguousarray(inject_V, float)
    n = len(inject)
    t = np.arange(n) * Ts
    z_ref = z_m + v_m_per_s * (t - t_mid_s)
    ref = np.ascontiguousarray(np.column_stack([z_ref, np.full(n, v_m_per_s), 0 * t, 0 * t]))
    lin = Linearizer(params, LoopSettings(spool_tau_s, delay_samples, substeps))
    x0, _, _ = lin.operating_point(float(z_ref[0]), v_m_per_s)
    x0[3] = params.valve.zero_shift_V
    ret, u_in, status = np.zeros(n), np.zeros(n), np.zeros(n)
    cfg = _Config(Ts, spool_tau_s, substeps, n, delay_samples)
    ptr = ctypes.c_void_p
    dll.pam_bl_run(
        ptr(prm.ctypes.data),
        ctypes.byref(cfg),
        *(ptr(np.ascontiguousarray(a).ctypes.data) for a in (x0, ref, inject, ret, u_in, status)),
    )
    return LoopRun(t, ret, u_in, status)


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
    spool_tau_s, delay_samples, substeps : float, int, int
        As :class:`pamgen.model.loop_linear.LoopSettings`.
    generated_dir : Path, optional
        Generated sources of ``params`` (default: generated and cached).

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
