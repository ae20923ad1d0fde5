"""Closed-loop simulation: generated C controller against the truth plant, in one C loop.

:func:`run_c` compiles the harness (``sim/csim/harness_loop.h``) with the model-consistent truth
plant (``sim/csim/sim_loop.c``) and the generated sources of the scenario's controller
parameters (the checked-in ``generated/`` when they are the reference rig's, a fresh
generation otherwise) and runs it; :func:`run_truth` is that library's one call, also used by
the event runs (:mod:`pamgen.sim.events`) and the loop-breaking sweep
(:mod:`pamgen.sim.analysis.sweep`).  :func:`run_python` runs the same closed loop with the
Python reference controller and :class:`pamgen.model.truth.plant.TruthPlant`.  Both return a
:class:`SimResult` with the same columns, so they can be compared sample by sample.
"""

from __future__ import annotations

import ctypes
import hashlib
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.codegen.cbuild import BuildError, compile_c
from pamgen.codegen.generate import generate, source_digest
from pamgen.core.resources import cache_dir, folder
from pamgen.model.gains import split_gains
from pamgen.model.param_write import dump_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.reference import ReferenceController
from pamgen.model.trajectory import KinematicLimits, eval_plan, plan_move, replan_move
from pamgen.model.truth.plant import TruthConfig, TruthPlant
from pamgen.model.truth.setup import equilibrium_state, pressure_noise
from pamgen.sim import harness
from pamgen.sim.build import BASE_FLAGS, sim_flags
from pamgen.sim.result import COLUMNS, SimResult
from pamgen.sim.scenario import Scenario

SIM_SOURCE = folder("sim/csim") / "sim_loop.c"
#: the sources of the consistent truth's harness library besides the generated ones
SOURCES = (harness.SOURCE, SIM_SOURCE)
#: the headers they include besides the generated ones (part of the library's key)
HEADERS = (harness.HEADER, harness.LOOP, SIM_SOURCE.with_suffix(".h"))
__all__ = ["COLUMNS", "SimResult", "run_c", "run_python", "run_truth"]


class TruthSettings(ctypes.Structure):
    """``pam_sim_config_t`` of ``sim_loop.c``: the truth's settings and integrator counters."""

    _fields_ = [
        *harness.c_fields(ctypes.c_double, "spool_tau_s", "encoder_res_m"),
        *harness.c_fields(ctypes.c_int, "substeps", "integrator"),
        *harness.c_fields(ctypes.c_double, "rtol", "n_steps", "n_rejected", "n_rhs"),
    ]


def truth_settings(
    spool_tau_s: float,
    encoder_res_m: float,
    *,
    integrator: str = "rk4",
    substeps: int = 10,
    rtol: float = 1e-8,
) -> TruthSettings:
    """Settings of the consistent truth in the C loop.

    Parameters
    ----------
    spool_tau_s : float
        Valve-spool time constant, s.
    encoder_res_m : float
        Encoder count, m (0: the exact position).
    integrator : {"rk4", "dp54"}
        ``substeps`` fixed RK4 steps per sample, or the adaptive Dormand-Prince 5(4) at
        ``rtol``.
    substeps : int
        RK4 steps per sample.
    rtol : float
        Relative tolerance of the adaptive step.

    Returns
    -------
    TruthSettings
        With zero counters.
    """
    dp54 = integrator == "dp54"
    return TruthSettings(spool_tau_s, encoder_res_m, substeps, int(dp54), rtol, 0.0, 0.0, 0.0)


def generated_dir_for(params: RigParams) -> Path:
    """Generated sources for a controller parameter set, cached per parameters and generator.

    Parameters
    ----------
    params : RigParams
        Controller parameters.

    Returns
    -------
    Path
        Directory written by ``pamgen generate`` (in :func:`pamgen.core.resources.cache_dir`).
    """
    text = dump_params(params)
    # the cache key covers the generator too: a changed model or template regenerates
    key = text + source_digest("model") + source_digest("codegen")
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    out = cache_dir("sim") / f"gen-{digest}"
    if not (out / "MANIFEST.json").is_file():
        with tempfile.TemporaryDirectory(dir=cache_dir("sim")) as tmp:
            prm = Path(tmp) / "params.toml"
            prm.write_text(text)
            generate(prm, out)
    return out


#: loaded libraries of this process: (sources' identity) -> library
_LOADED: dict[tuple[object, ...], ctypes.CDLL] = {}


def library(gen: Path) -> ctypes.CDLL:
    """The harness with the consistent truth and a generated controller, built and checked.

    Built once per sources and flags (:func:`pamgen.sim.build.sim_flags`, else the baseline)
    into :func:`pamgen.core.resources.cache_dir`, loaded once per process.

    Parameters
    ----------
    gen : Path
        Generated sources.

    Returns
    -------
    ctypes.CDLL
        With ``pam_sim_run`` bound (:func:`pamgen.sim.harness.bind`).
    """
    files = [*SOURCES, *HEADERS, *sorted(gen.glob("*.[ch]"))]
    # a file changed while the process runs (same path, other inode, size or times) is read
    # again; otherwise the library of this process is reused without hashing its sources
    ident = tuple((str(f), *_stat_key(f)) for f in files)
    if ident in _LOADED:
        return _LOADED[ident]
    h = hashlib.sha256()
    for f in files:
        h.update(f.read_bytes())
    for flags in dict.fromkeys((sim_flags(), BASE_FLAGS)):  # the CPU's level, else the baseline
        # the flags are part of the key: the CPU level is chosen per machine
        key = hashlib.sha256(h.digest() + " ".join(flags).encode()).hexdigest()[:16]
        lib = cache_dir("sim") / f"libsim-{key}.so"
        if lib.exists():
            break
        try:  # compile_c links under a private name and renames: never a half-written library
            sources = [*SOURCES, *sorted(gen.glob("*.c"))]
            compile_c(sources, lib, "double", include=[gen, SIM_SOURCE.parent], extra=flags)
            break
        except BuildError:
            if flags == BASE_FLAGS:
                raise  # a compiler without -march=x86-64-v3 falls back to the baseline
    dll = ctypes.CDLL(str(lib))
    harness.bind(dll, "pam_sim_run", ())
    _LOADED[ident] = dll
    return dll


def _stat_key(f: Path) -> tuple[int, int, int, int]:
    st = f.stat()
    return (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def run_truth(
    gen: Path,
    ctrl_prm: np.ndarray,
    gains: np.ndarray | None,
    truth_prm: np.ndarray,
    settings: TruthSettings,
    x0: np.ndarray,
    cfg: harness.Config,
    dll: ctypes.CDLL | None = None,
    **inputs: Any,
) -> harness.Record:
    """One run of the harness against the consistent truth (``pam_sim_run``).

    Parameters
    ----------
    gen : Path
        Generated sources of the controller.
    ctrl_prm, truth_prm : numpy.ndarray
        Flat parameters of the controller's model and of the simulated rig.
    gains : numpy.ndarray or None
        The controller's gains (None: the generated ones).
    settings : TruthSettings
        The truth's settings; its counters are added to.
    x0 : numpy.ndarray
        Initial truth state ``[p (Pa), z (m), zdot (m/s), u_spool (V)]``.
    cfg : pamgen.sim.harness.Config
        The run's settings.
    dll : ctypes.CDLL, optional
        The library to run (default: :func:`library` of ``gen``; a test's other build).
    **inputs
        Per-sample inputs of :func:`pamgen.sim.harness.call` (``ref``, ``mass_kg``,
        ``noise_Pa``, ``injections``).

    Returns
    -------
    pamgen.sim.harness.Record
        The record; ``plant_status`` -1 when the adaptive step size collapsed.
    """
    arrays = [np.ascontiguousarray(a, float) for a in (ctrl_prm, truth_prm, x0)]
    g = None if gains is None else harness.ptr(np.ascontiguousarray(gains, float))
    head = (harness.ptr(arrays[0]), g, harness.ptr(arrays[1]), ctypes.byref(settings))
    fn = (library(gen) if dll is None else dll).pam_sim_run
    return harness.call(fn, (*head, harness.ptr(arrays[2])), cfg, **inputs)


def _require_consistent(sc: Scenario) -> None:
    if sc.truth["model"] != "consistent":
        raise ValueError(
            f"scenario {sc.name} has truth.model = {sc.truth['model']!r}: run it with "
            "pamgen.sim.runs.ScenarioRunner or pamgen.sim.rig.run_closed_loop"
        )


def _initial_state(sc: Scenario) -> np.ndarray:
    return equilibrium_state(sc.truth_params(), sc.move["z0_m"])


def _noise(sc: Scenario) -> np.ndarray:
    tr = sc.truth
    return pressure_noise(sc.n_steps, tr["pressure_noise_Pa"], tr["seed"])


@dataclass(frozen=True)
class SimInputs:
    """Everything ``pam_sim_run`` is called with for a scenario (see :func:`run_truth`).

    Attributes
    ----------
    generated : Path
        Generated sources of the controller parameters.
    ctrl_prm, truth_prm : numpy.ndarray
        Flat parameters of the controller's model and of the simulated rig.
    config : pamgen.sim.harness.Config
        The run's settings (``pam_hn_config_t``).
    truth : TruthSettings
        The truth's (``pam_sim_config_t``; copied per run: its counters are written).
    x0, noise : numpy.ndarray
        Initial truth state; pressure noise per sample, Pa.
    """

    generated: Path
    ctrl_prm: np.ndarray
    truth_prm: np.ndarray
    config: harness.Config
    truth: TruthSettings
    x0: np.ndarray
    noise: np.ndarray

    def run(self, dll: ctypes.CDLL | None = None) -> tuple[harness.Record, TruthSettings]:
        """Run them (:func:`run_truth`, the generated gains).

        Parameters
        ----------
        dll : ctypes.CDLL, optional
            Another build of the library (tests).

        Returns
        -------
        tuple
            The record and a copy of :attr:`truth` with the run's counters.
        """
        settings = TruthSettings.from_buffer_copy(self.truth)  # the counters are written
        args = (self.ctrl_prm, None, self.truth_prm, settings, self.x0, self.config)
        return run_truth(self.generated, *args, dll=dll, noise_Pa=self.noise), settings


def sim_inputs(
    sc: Scenario, control_on: bool = True, generated_dir: Path | None = None
) -> SimInputs:
    """Prepare the inputs of one C run of the scenario (generating the sources if needed).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    control_on : bool
        False runs the outer loop off (static compensation only).
    generated_dir : Path, optional
        Sources already generated from ``sc.controller_params()``.

    Returns
    -------
    SimInputs
        The arguments of ``pam_sim_run``.
    """
    _require_consistent(sc)
    ctrl, truth = sc.controller_params(), sc.truth_params()
    gen = generated_dir_for(ctrl) if generated_dir is None else Path(generated_dir)
    tr = sc.truth
    step = -1.0 if tr["mass_step_time_s"] is None else tr["mass_step_time_s"]
    after = 0.0 if tr["mass_step_kg"] is None else tr["mass_step_kg"]
    cfg = harness.config(
        ctrl.controller.sample_period_s,
        sc.n_steps,
        len(COLUMNS),
        control_on=control_on,
        move=sc.move,
        mass=(truth.load.mass_kg, step, after),
    )
    settings = truth_settings(
        tr["spool_tau_s"],
        tr["encoder_resolution_m"],
        integrator=tr["integrator"],
        substeps=tr["substeps"],
        rtol=tr["rtol"],
    )
    return SimInputs(
        gen,
        np.asarray(flatten(ctrl), float),
        np.asarray(flatten(truth), float),
        cfg,
        settings,
        _initial_state(sc),
        _noise(sc),
    )


def run_c(
    sc: Scenario,
    control_on: bool = True,
    generated_dir: Path | None = None,
    inputs: SimInputs | None = None,
) -> SimResult:
    """Run the scenario with the generated C controller in one C loop.

    Parameters
    ----------
    sc, control_on, generated_dir
        As :func:`sim_inputs` (``generated_dir`` skips the generation; by default the sources
        are found or generated as described in the module docstring).
    inputs : SimInputs, optional
        ``sim_inputs(sc, control_on, generated_dir)`` computed before (by a caller that runs
        one scenario many times, :class:`pamgen.sim.runs.ScenarioRunner`); used as given.

    Returns
    -------
    SimResult
        Recorded signals, the loop's wall time and the integrator's counters.
    """
    si = sim_inputs(sc, control_on, generated_dir) if inputs is None else inputs
    rec, c = si.run()  # the generated gains: those of the controller parameters
    if rec.plant_status != 0:
        raise RuntimeError(f"{sc.name}: the truth integration failed (step size collapsed)")
    counts = {"steps": c.n_steps, "rejected": c.n_rejected, "rhs": c.n_rhs}
    dp54 = sc.truth["integrator"] == "dp54"
    return SimResult(rec.data, rec.wall_time_s, integrator=counts if dp54 else {})


def run_python(sc: Scenario, control_on: bool = True) -> SimResult:
    """The same closed loop with the Python reference controller and truth plant.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    control_on : bool
        False runs the outer loop off, as :func:`run_c`.

    Returns
    -------
    SimResult
        Recorded signals (same columns as :func:`run_c`).
    """
    _require_consistent(sc)
    ctrl, truth = sc.controller_params(), sc.truth_params()
    rc = ReferenceController(ctrl)
    if not control_on:
        g = split_gains(rc.gains)
        off = {"K", "V", "H", "obs_phi", "obs_gamma"}
        rc.gains = np.concatenate(
            [np.zeros(len(v)) if k in off else np.asarray(v) for k, v in g.items()]
        )
    mv, tr = sc.move, sc.truth
    step = None if tr["mass_step_time_s"] is None else (tr["mass_step_time_s"], tr["mass_step_kg"])
    plant = TruthPlant(
        truth,
        TruthConfig(
            spool_tau_s=tr["spool_tau_s"],
            encoder_resolution_m=tr["encoder_resolution_m"],
            pressure_noise_Pa=tr["pressure_noise_Pa"],
            seed=tr["seed"],
            integrator=tr["integrator"],
            rtol=tr["rtol"],
            substeps=tr["substeps"],
            mass_step=step,
        ),
    )
    lim = KinematicLimits(mv["v_max_m_per_s"], mv["a_max_m_per_s2"], mv["j_max_m_per_s3"])
    plan = plan_move(mv["z0_m"], mv["z1_m"], lim)
    t_plan, retargets = mv["t_start_s"], list(mv["retarget"])
    Ts = ctrl.controller.sample_period_s
    rec = np.zeros((sc.n_steps, len(COLUMNS)))
    t0 = time.perf_counter()
    sample = plant.reset(_initial_state(sc))
    state = None
    for k in range(sc.n_steps):
        t = k * Ts
        if retargets and t >= retargets[0][0] - 1e-9:  # re-plan from the reference now
            now = eval_plan(plan, t - t_plan).ravel()
            plan = replan_move(now[0], now[1], now[2], retargets.pop(0)[1], lim)
            t_plan = t
        ref = eval_plan(plan, t - t_plan).ravel()
        meas = sample.meas.copy()
        if not control_on:
            meas[0] = ref[0]
        if state is None:
            state = rc.init_state(meas, ref)
        res = rc.step(state, meas, ref)
        state = res.state
        x = sample.state
        rec[k] = [
            t,
            x[1],
            x[2],
            x[0],
            x[3],
            sample.z_meas_m,
            sample.p_meas_Pa,
            *ref,
            res.voltage_V,
            res.status,
            *res.diag,
        ]
        sample = plant.step(res.voltage_V, Ts)
    return SimResult(rec, time.perf_counter() - t0)
