"""ctypes binding of the one closed-loop C harness (``sim/csim/harness.h``).

``pam_hn_run`` (``sim/csim/harness_loop.h``) runs the generated controller and planner against
a plant sample by sample; each plant's file instantiates it for its plant and exports one entry
that sets the plant up and calls it:
``pam_sim_run`` (the model-consistent truth, :mod:`pamgen.sim.simulate`) and
``pam_rig_loop_run`` (the independent plant, :mod:`pamgen.sim.rig_loop`).  This module holds
what both share: the run's settings (:class:`Config`), the per-sample inputs and
:class:`Injections` (sensor, state and command faults, against either plant), the check of the
record layout against :mod:`pamgen.sim.result`, and the call (:func:`call`).  Light (numpy,
ctypes): the independent plant's workers import it.
"""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pamgen.core.resources import folder
from pamgen.model.startup_signals import CONFIG as STARTUP_CONFIG
from pamgen.sim.result import harness_layout, record_columns
from pamgen.sim.scenario import MAX_RETARGET  # harness.h PAM_HN_MAX_RETARGET

#: the harness's C: compiled into every plant's library (SOURCE), included by every plant's
#: file (HEADER, and LOOP: the loop, instantiated for the plant)
SOURCE = folder("sim/csim") / "harness.c"
HEADER = folder("sim/csim") / "harness.h"
LOOP = folder("sim/csim") / "harness_loop.h"


class LayoutError(RuntimeError):
    """A harness library and :mod:`pamgen.sim.result` disagree on the record's columns."""


def c_fields(ctype: Any, *names: str) -> list[tuple[str, Any]]:
    """Entries of a ctypes ``_fields_`` list: each name with the one C type."""
    return [(n, ctype) for n in names]


_D, _I = ctypes.c_double, ctypes.c_int


class Config(ctypes.Structure):
    """``pam_hn_config_t``: the settings of one run (harness.h)."""

    _fields_ = [
        *c_fields(_D, "sample_period_s"),
        *c_fields(_I, "n_steps", "n_columns", "control_on"),
        *c_fields(_D, "z0_m", "z1_m", "t_move_s", "v_max", "a_max", "j_max"),
        *c_fields(_I, "n_retarget"),
        *c_fields(_D * MAX_RETARGET, "retarget_t_s", "retarget_z_m"),
        *c_fields(_D, "mass_kg", "mass_step_t_s", "mass_after_kg"),
        *c_fields(_I, "delay_samples"),
        *c_fields(_D, "u_init_V"),
        *c_fields(_I, "startup", "brake"),
        *c_fields(_D * len(STARTUP_CONFIG), "startup_cfg"),
        *c_fields(_D, "stop_after_s"),
    ]


class Result(ctypes.Structure):
    """``pam_hn_result_t``."""

    _fields_ = [
        *c_fields(_I, "n_faults", "plant_status", "handover_k", "startup_status"),
        *c_fields(_D, "z_hold_m"),
    ]


@dataclass(frozen=True)
class Injections:
    """Faults injected per sample, against either plant (each None, a value or one per sample).

    The harness applies them to the plant's readings in this order; the readings the controller
    sees are the recorded ``z_meas_m`` and ``p_meas_Pa``.  The truth is never touched.

    Attributes
    ----------
    z_offset_m : array_like, optional
        Added to the encoder reading, m (a spike: non-zero for one sample).
    z_freeze : array_like, optional
        Non-zero: the encoder repeats the previous sample's reading (from sample 1 on).
    p_gain : array_like, optional
        Multiplies the pressure reading.
    p_freeze : array_like, optional
        Non-zero: the pressure reading repeats the previous sample's (from sample 1 on).
    p_override_Pa : array_like, optional
        Replaces the pressure reading, Pa (NaN: no override); a stuck sensor.
    poison_state : array_like, optional
        Non-zero: the controller state is overwritten with NaN before the step.
    u_inject_V : array_like, optional
        Added to the command the plant receives, V.
    """

    z_offset_m: ArrayLike | None = None
    z_freeze: ArrayLike | None = None
    p_gain: ArrayLike | None = None
    p_freeze: ArrayLike | None = None
    p_override_Pa: ArrayLike | None = None
    poison_state: ArrayLike | None = None
    u_inject_V: ArrayLike | None = None


#: the injections' names, in the order of ``pam_hn_inputs_t``
INJECTIONS: tuple[str, ...] = tuple(f.name for f in fields(Injections))
#: ``pam_hn_inputs_t``: the reference, the mass and the noise, then the injections
_INPUTS = ("ref", "mass_kg", "p_noise_Pa", *INJECTIONS)


class _Inputs(ctypes.Structure):
    _fields_ = c_fields(ctypes.c_void_p, *_INPUTS)


def config(
    sample_period_s: float,
    n_steps: int,
    n_columns: int,
    *,
    control_on: bool = True,
    move: Mapping[str, Any] | None = None,
    mass: tuple[float, float, float] = (0.0, -1.0, 0.0),
    delay_samples: int = 0,
    u_init_V: float = math.nan,
    startup: Sequence[float] | None = None,
    brake: bool = False,
    stop_after_s: float = 0.0,
) -> Config:
    """The settings of one run.

    Parameters
    ----------
    sample_period_s : float
        Ts, s.
    n_steps : int
        Samples.
    n_columns : int
        Record width (:func:`bind` returns the widths of a library).
    control_on : bool
        False: outer loop off.
    move : mapping, optional
        A scenario's ``[move]`` for the planner (re-targets included); None: the caller gives
        the reference.
    mass : tuple of float
        Moving mass (kg), time of its step (s; negative: none) and the mass after it (kg),
        unless the caller gives the mass per sample.
    delay_samples : int
        Samples between the controller's command and the plant (0 to 8).
    u_init_V : float
        What the plant receives before the first command arrives (NaN: the first command).
    startup : sequence of float, optional
        The start-up's settings (:data:`pamgen.model.startup_signals.CONFIG` order): the run
        starts with ``pam_startup_step`` until it hands over, and the planner's move (``z1_m``;
        NaN holds) starts ``t_start_s`` after the hand-over; None: ``pam_ctrl_init`` at k = 0.
    brake : bool
        The plant's holding brake, engaged at the start (the independent plant; needs
        ``startup``).
    stop_after_s : float
        With ``startup``: end the run this long after the hand-over (<= 0: ``n_steps``).

    Returns
    -------
    Config
        ``pam_hn_config_t``.
    """
    mv = move or {}
    rt = list(mv.get("retarget", ()))
    keys = ("z0_m", "z1_m", "t_start_s", "v_max_m_per_s", "a_max_m_per_s2", "j_max_m_per_s3")
    return Config(
        sample_period_s,
        n_steps,
        n_columns,
        int(control_on),
        *(float(mv.get(k, 0.0)) for k in keys),
        len(rt),
        (ctypes.c_double * MAX_RETARGET)(*[t for t, _ in rt]),
        (ctypes.c_double * MAX_RETARGET)(*[z for _, z in rt]),
        *mass,
        delay_samples,
        u_init_V,
        int(startup is not None),
        int(brake),
        (ctypes.c_double * len(STARTUP_CONFIG))(*(startup if startup is not None else ())),
        stop_after_s,
    )


def bind(dll: ctypes.CDLL, entry: str, own: tuple[str, ...]) -> dict[str, int]:
    """Check a plant's harness library against :mod:`pamgen.sim.result`; set ``entry``'s type.

    Parameters
    ----------
    dll : ctypes.CDLL
        The library.
    entry : str
        Its run function (``pam_sim_run``, ``pam_rig_loop_run``).
    own : tuple of str
        The plant's own columns.

    Returns
    -------
    dict
        Record width per :data:`pamgen.sim.result.WIDTHS` name.

    Raises
    ------
    LayoutError
        The library's record layout is not the Python one.
    """
    dll.pam_hn_columns.restype = ctypes.c_char_p
    dll.pam_hn_gains_size.restype = ctypes.c_int
    getattr(dll, entry).restype = ctypes.c_int
    got, want = dll.pam_hn_columns().decode(), harness_layout()
    if got != want:
        raise LayoutError(f"harness.h spells the record {got!r}, pamgen.sim.result {want!r}")
    return {w: len(record_columns(own, w)) for w in ("signals", "plant", "state")}


def _per_sample(v: ArrayLike | None, n: int, shape: tuple[int, ...] = ()) -> np.ndarray | None:
    if v is None:
        return None
    a = np.asarray(v, float)
    if a.shape != (n, *shape):  # a value for every sample (broadcast_to: ~0.1 ms a call)
        a = np.broadcast_to(a, (n, *shape))
    return np.ascontiguousarray(a)


@dataclass(frozen=True)
class Record:
    """What one harness run returns.

    Attributes
    ----------
    data : numpy.ndarray
        (samples recorded, width) record.
    wall_time_s : float
        Wall time of the C call alone, s.
    cpu_time_s : float
        CPU time of the calling thread in the C call, s (without what other processes took).
    n_faults : int
        Samples with a FAULT status.
    plant_status : int
        0, or the plant's error that ended the run.
    handover_k : int
        The start-up's hand-over sample (-1: none; 0 without a start-up).
    startup_status : int
        The start-up's last status bits (``PAM_STARTUP_*``; 0 without a start-up).
    z_hold_m : float
        The position handed over, m (NaN: none).
    """

    data: np.ndarray
    wall_time_s: float
    cpu_time_s: float
    n_faults: int
    plant_status: int
    handover_k: int = 0
    startup_status: int = 0
    z_hold_m: float = math.nan


def call(
    fn: Any,
    head: Sequence[Any],
    cfg: Config,
    *,
    ref: ArrayLike | None = None,
    mass_kg: ArrayLike | None = None,
    noise_Pa: ArrayLike | None = None,
    injections: Injections | None = None,
) -> Record:
    """One run of a plant's entry: ``fn(*head, &cfg, &inputs, rec, &result)``.

    Parameters
    ----------
    fn : ctypes function
        ``pam_sim_run`` or ``pam_rig_loop_run`` of a library checked by :func:`bind`.
    head : sequence
        The entry's arguments before the configuration (parameters, gains, plant).
    cfg : Config
        Settings (:func:`config`).
    ref : array_like, optional
        (n, 4) reference; default: the planner's move of ``cfg``.
    mass_kg, noise_Pa : array_like, optional
        Moving mass (default: the schedule of ``cfg``) and pressure noise (default: none)
        per sample.
    injections : Injections, optional
        Faults.

    Returns
    -------
    Record
        The record and the run's outcome.
    """
    n = cfg.n_steps
    inj = injections or Injections()
    keep = [
        _per_sample(ref, n, (4,)),
        _per_sample(mass_kg, n),
        _per_sample(noise_Pa, n),
        *(_per_sample(getattr(inj, name), n) for name in INJECTIONS),
    ]
    inputs = _Inputs(*(None if a is None else a.ctypes.data for a in keep))
    rec = np.empty((n, cfg.n_columns))
    rec.fill(0.0)  # its pages mapped here, not inside the timed loop (wall_time_s: the C loop)
    res = Result()
    args = (ctypes.byref(cfg), ctypes.byref(inputs), ctypes.c_void_p(rec.ctypes.data))
    c0, t0 = time.thread_time(), time.perf_counter()
    got = fn(*head, *args, ctypes.byref(res))
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    if got < 0:
        raise LayoutError(f"the harness refused a record of {cfg.n_columns} columns")
    return Record(
        rec[:got],
        wall,
        cpu,
        res.n_faults,
        res.plant_status,
        res.handover_k,
        res.startup_status,
        res.z_hold_m,
    )


def ptr(a: np.ndarray) -> ctypes.c_void_p:
    """The address of a contiguous array, as a C pointer argument."""
    return ctypes.c_void_p(a.ctypes.data)
