"""The start-up sequence in closed loop: the generated C against the independent plant.

:class:`StartupRunner` runs the closed-loop harness (``sim/csim/harness_loop.h``, its start-up
phase) with the independent plant (``sim/rig/csrc/rig_loop.c``): ``pam_startup_step`` from a
start state until it hands over, then ``pam_ctrl_step`` holding the hand-over position, against
the plant's end stop and holding brake (:mod:`pamgen.sim.rig`).
:func:`start_state` draws the three classes of start the sequence is made for:

* ``deflated``: the muscle at ambient pressure, the trolley on the end stop z = 0, no brake;
* ``braked``: a brake holds the trolley anywhere on [0, z_max] where the plant's hold pressure
  is within pressure_max (elsewhere the load cannot be balanced within the limits and the
  sequence refuses: FAULT_HOLD), at any pressure in [p0, pressure_max];
* ``mid_stroke``: no brake, the trolley hangs at rest on the muscle anywhere in the operating
  range where the plant holds the load (its hold pressure below the supply's; above
  pressure_max the sequence lowers it on the air it has).

:func:`startup_metrics` measures a run against issue 30's acceptance: the time to the hand-over,
the fastest motion, the highest position, the largest deviation from the hold position in the
first 2 s after the hand-over.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.model import startup_signals as ss
from pamgen.model.gains import gains_function
from pamgen.model.param_write import dump_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.startup_kernels import build_startup_kernels
from pamgen.sim import harness
from pamgen.sim.rig.cplant import loop_library
from pamgen.sim.rig.effects import validate_effects
from pamgen.sim.rig.params import N_STATES, RigVector, build_rig
from pamgen.sim.rig.physics import RigPhysics
from pamgen.sim.rig_loop import RIG_COLUMNS, loop_dll
from pamgen.sim.robustness import FACTORS  # the factors pamgen robustness draws
from pamgen.sim.simulate import generated_dir_for

#: the classes of start
START_KINDS: tuple[str, ...] = ("deflated", "braked", "mid_stroke")
#: the window after the hand-over in which the hold is judged, s
HOLD_WINDOW_S = 2.0
#: the valve spool's time constant of the drawn plants (the scenarios' value), s
SPOOL_TAU_S = 0.003


@dataclass(frozen=True)
class StartupRun:
    """Record of one run.

    Attributes
    ----------
    data : numpy.ndarray
        (samples, len(:data:`pamgen.sim.rig_loop.RIG_COLUMNS`)) record of the harness.
    handover_k : int or None
        Sample of the hand-over (None: none happened).
    plant_status : int
        0, or the plant's error (it left its domain).
    sample_period_s : float
        Ts, s.
    startup_status : int
        The start-up's last status bits (``PAM_STARTUP_*``).
    z_hold_m : float
        The position handed over, m (NaN: none).
    """

    data: np.ndarray
    handover_k: int | None
    plant_status: int
    sample_period_s: float
    startup_status: int
    z_hold_m: float

    def col(self, name: str) -> np.ndarray:
        """One signal by its :data:`pamgen.sim.rig_loop.RIG_COLUMNS` name."""
        return self.data[:, RIG_COLUMNS.index(name)]


@dataclass
class StartupRunner:
    """A built loop: library, controller vectors and start-up settings.

    Attributes
    ----------
    library : str
        The harness's library with the independent plant and the generated sources
        (:func:`pamgen.sim.rig.cplant.loop_library`).
    ctrl_params, gains, config : numpy.ndarray
        The controller's flat parameters and gains, the start-up's default settings.
    sample_period_s : float
        Ts, s.
    """

    library: str
    ctrl_params: np.ndarray
    gains: np.ndarray
    config: np.ndarray
    sample_period_s: float

    @classmethod
    def for_params(cls, params: RigParams, generated_dir: Path | None = None) -> StartupRunner:
        """Prepare the loop of a controller parameter set (generates its C if needed)."""
        gen = generated_dir_for(params) if generated_dir is None else Path(generated_dir)
        prm = np.asarray(flatten(params), float)
        gains = np.asarray(gains_function()(prm), float).ravel()
        cfg = np.asarray(build_startup_kernels(params).config(prm), float).ravel()
        return cls(str(loop_library(gen)), prm, gains, cfg, params.controller.sample_period_s)

    def run(
        self,
        rig: RigVector,
        x0: np.ndarray,
        noise_Pa: np.ndarray,
        brake_fitted: bool,
        after_s: float = HOLD_WINDOW_S,
        config: dict[str, float] | None = None,
        injections: harness.Injections | None = None,
    ) -> StartupRun:
        """One run: the start-up from ``x0``, then ``after_s`` of holding (or until a fault).

        Parameters
        ----------
        rig : RigVector
            The plant.
        x0 : numpy.ndarray
            Its start state (:func:`start_state`).
        noise_Pa : numpy.ndarray
            Pressure noise of every sample, Pa; its length is the longest run.
        brake_fitted : bool
            The plant has the brake (engaged at the start) and, unless ``config`` says
            otherwise, the start-up is told so.
        after_s : float
            Samples after the hand-over, s.
        config : dict, optional
            Start-up settings (:data:`pamgen.model.startup_signals.CONFIG` names) that replace
            the defaults.
        injections : pamgen.sim.harness.Injections, optional
            Sensor faults (per sample, as long as ``noise_Pa``).

        Returns
        -------
        StartupRun
            The record.
        """
        x = np.ascontiguousarray(x0, float)
        if x.shape != (N_STATES,):
            raise ValueError(f"x0 must have {N_STATES} entries")
        cfg = self.config.copy()
        names = [sig.name for sig in ss.CONFIG]
        for key, value in (config or {}).items():
            cfg[names.index(key)] = float(value)
        if "brake_fitted" not in (config or {}):
            cfg[names.index("brake_fitted")] = 1.0 if brake_fitted else 0.0
        noise = np.ascontiguousarray(noise_Pa, float)
        # after the hand-over the controller holds where it handed over (the move's z1 NaN)
        hold = {"z0_m": float(x[1]), "z1_m": math.nan, "t_start_s": 0.0}
        hold.update(v_max_m_per_s=1.0, a_max_m_per_s2=1.0, j_max_m_per_s3=1.0)
        hc = harness.config(
            self.sample_period_s,
            len(noise),
            len(RIG_COLUMNS),
            move=hold,
            mass=(rig.mass, rig.mass_step_t, rig.mass_after),
            delay_samples=int(rig.delay),
            u_init_V=rig.u_zero,
            startup=cfg,
            brake=brake_fitted,
            stop_after_s=after_s,
        )
        dll = loop_dll(self.library)
        prm = np.ascontiguousarray(rig.values, float)
        head = [harness.ptr(a) for a in (self.ctrl_params, self.gains, prm, x)]
        rec = harness.call(dll.pam_rig_loop_run, head, hc, noise_Pa=noise, injections=injections)
        k = rec.handover_k
        return StartupRun(
            rec.data,
            None if k < 0 else k,
            rec.plant_status,
            self.sample_period_s,
            rec.startup_status,
            rec.z_hold_m,
        )


def start_state(
    kind: str,
    rig: RigVector,
    params: RigParams,
    rng: np.random.Generator,
    anywhere: bool = False,
) -> tuple[np.ndarray, bool]:
    """A drawn start state of one class (module docstring) and whether a brake holds it.

    Parameters
    ----------
    kind : str
        One of :data:`START_KINDS`.
    rig : RigVector
        The plant (its true hold pressures decide where a mid-stroke start can rest).
    params : RigParams
        The controller's parameters (the operating range and the pressure limits).
    rng : numpy.random.Generator
        The draws.
    anywhere : bool
        ``braked``: draw the position on all of [0, z_max], also where pressure_max cannot
        balance the plant's load (the sequence refuses those: FAULT_HOLD).

    Returns
    -------
    x0 : numpy.ndarray
        Plant state.
    braked : bool
        The brake holds the trolley.
    """
    ph, c = RigPhysics(rig), params.controller
    r = ph.rig
    if kind == "deflated":
        x = ph.rest_state(r.z_stop)
        x[0] = x[6] = r.p0
        return x, False
    if kind == "braked":
        p_lim = r.ps if anywhere else c.pressure_max_Pa
        x = _holdable_rest(ph, r.z_stop, c.z_max_m, p_lim, rng)
        x[0] = x[6] = float(rng.uniform(r.p0, c.pressure_max_Pa))
        return x, True
    if kind == "mid_stroke":  # hanging at rest: wherever the plant holds the load at all
        return _holdable_rest(ph, c.z_min_m, c.z_max_m, np.nextafter(r.ps, 0.0), rng), False
    raise ValueError(f"kind must be one of {START_KINDS}, got {kind!r}")


def startup_metrics(run: StartupRun, window_s: float = HOLD_WINDOW_S) -> dict[str, float]:
    """The acceptance figures of one run.

    Returns
    -------
    dict
        ``t_handover_s`` (inf without a hand-over), ``v_max_m_per_s`` (largest |zdot| of the
        whole run), ``z_max_m`` (highest position), ``hold_dev_m`` (largest |z - z_hold| in the
        ``window_s`` after the hand-over; inf without one, or when the run ended earlier).
    """
    z, v = run.col("z_m"), run.col("zdot_m_per_s")
    out = {
        "t_handover_s": np.inf,
        "v_max_m_per_s": float(np.max(np.abs(v))),
        "z_max_m": float(np.max(z)),
        "hold_dev_m": np.inf,
    }
    k = run.handover_k
    if k is None:
        return out
    out["t_handover_s"] = k * run.sample_period_s
    n = int(round(window_s / run.sample_period_s))
    after = slice(k, k + n)
    if len(z) >= k + n:
        out["hold_dev_m"] = float(np.max(np.abs(z[after] - run.z_hold_m)))
    return out


def _holdable_rest(
    ph: RigPhysics, lo: float, hi: float, p_max: float, rng: np.random.Generator
) -> np.ndarray:
    """The plant at rest at a position drawn on [lo, hi] where its hold pressure is <= p_max."""
    for _ in range(1000):
        x = ph.rest_state(float(rng.uniform(lo, hi)))
        if x[0] <= p_max:
            return x
    raise ValueError(f"the plant cannot hold its load within {p_max} Pa anywhere on [{lo}, {hi}]")


def drawn_rig(
    params: RigParams,
    rng: np.random.Generator,
    spread: float = 0.1,
    effects: dict | None = None,
) -> RigVector:
    """The independent plant of a parameter set with its factors drawn, ``1 + U(-s, s)`` each.

    Parameters
    ----------
    params : RigParams
        The rig's parameters (the plant reads its constants from them, as from the file).
    rng : numpy.random.Generator
        One draw per factor of :data:`FACTORS`, in that order.
    spread : float
        s.
    effects : dict, optional
        Raw ``[truth.<table>]`` tables besides the scale (validated); default none.

    Returns
    -------
    RigVector
        The plant (its encoder the parameters' encoder, its spool lag :data:`SPOOL_TAU_S`).
    """
    data = tomllib.loads(dump_params(params))
    rig_file = {sec: dict(data[sec]) for sec in ("gas", "muscle", "load", "valve", "controller")}
    scale = {f: 1.0 + float(rng.uniform(-spread, spread)) for f in FACTORS}
    eff = validate_effects({**(effects or {}), "scale": scale})
    truth = {
        "spool_tau_s": SPOOL_TAU_S,
        "encoder_resolution_m": params.sensors.encoder_resolution_m,
    }
    return build_rig(rig_file, truth, eff)


def startup_campaign(
    params: RigParams,
    kind: str,
    n: int,
    seed: int,
    effects: dict | None = None,
    runner: StartupRunner | None = None,
    spread: float = 0.1,
    anywhere: bool = False,
) -> list[dict[str, float]]:
    """Run ``n`` drawn plants from drawn starts of one class; their :func:`startup_metrics`.

    Plant ``i`` and its start come from ``numpy.random.default_rng(seed)`` in order (the
    factors of :func:`drawn_rig`, the start of :func:`start_state`, then 13 s of pressure noise
    at the parameters' sigma), so the draws are the same in every process.

    Parameters
    ----------
    params : RigParams
        The controller's parameters (the plants are drawn around them).
    kind : str
        One of :data:`START_KINDS`.
    n : int
        Plants.
    seed : int
        Seed of the draws.
    effects : dict, optional
        Structural effects of the plants (``[truth.<table>]`` tables).
    runner : StartupRunner, optional
        A built loop (default: built for ``params``).
    spread : float
        Half-width of the factors' draws.
    anywhere : bool
        Passed to :func:`start_state`.

    Returns
    -------
    list of dict
        Per plant: the metrics, ``plant_status`` and the start-up's last ``status``.
    """
    run_ = runner or StartupRunner.for_params(params)
    rng = np.random.default_rng(seed)
    sigma = params.sensors.pressure_noise_Pa
    n_noise = int(round(13.0 / params.controller.sample_period_s))
    out = []
    for _ in range(n):
        rig = drawn_rig(params, rng, spread, effects)
        x0, braked = start_state(kind, rig, params, rng, anywhere)
        run = run_.run(rig, x0, rng.normal(0.0, sigma, n_noise), braked)
        m = startup_metrics(run)
        m["plant_status"] = float(run.plant_status)
        m["status"] = float(run.startup_status)
        m["z0_m"], m["p0_Pa"] = float(x0[1]), float(x0[0])
        out.append(m)
    return out
