"""The checking stages of re-identification: the SIL comparison and the fig5 closed loop.

SIL compares the compiled generated C with the Python reference controller of the same
parameters; fig5 runs the generated controller in closed loop against the true rig.

:mod:`pamgen.identify.reidentify` runs them as stages of its pipeline and re-exports everything
here.
"""

from __future__ import annotations

import hashlib
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.codegen.cbuild import build_generated
from pamgen.core.resources import cache_dir
from pamgen.identify.reidentify_scenario import two_rig_scenario
from pamgen.identify.simulated_data import truth_vector
from pamgen.model import signals as sg
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.sim.report import metrics
from pamgen.sim.rig_loop import LoopRunner, pressure_noise

#: closed-loop bounds of the fig5 check (those of tests/sim/test_closed_loop.py)
FIG5_BOUNDS = {"max_dynamic_error_m": 1.0e-3, "static_error_m": 10.0e-6}
#: seeded random points per SIL kernel check
SIL_POINTS = 2000
#: relative tolerance of the double-precision SIL comparison (docs/verification.md)
SIL_REL = 1e-12


class ReidentifyError(RuntimeError):
    """A stage of the pipeline failed; names the stage and why."""


def _compare(name: str, c: np.ndarray, ref: np.ndarray) -> float:
    """Largest error over tolerance of C against Python (double, relative SIL_REL)."""
    c, ref = np.atleast_2d(c), np.atleast_2d(ref)
    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    tol = SIL_REL * np.abs(ref) + SIL_REL * scale
    ratio = np.abs(c - ref) / tol
    if not np.all(ratio <= 1.0):
        i, j = np.unravel_index(
            int(np.nanargmax(np.where(np.isfinite(ratio), ratio, np.inf))), ratio.shape
        )
        raise ReidentifyError(
            f"SIL: {name}[{j}] C {c[i, j]!r} vs Python {ref[i, j]!r} at point "
            f"{i} (tolerance {tol[i, j]:.3g})"
        )
    return float(np.max(ratio))


def sil_check(cc: Any, params: RigParams, n: int = SIL_POINTS, seed: int = 5) -> dict[str, float]:
    """Compare the compiled kernels with the Python reference controller on seeded points.

    Parameters
    ----------
    cc : codegen.cbuild.GeneratedController
        The compiled generated controller (double).
    params : RigParams
        The parameters it was generated from.
    n : int
        Points per kernel.
    seed : int
        Seed of the random points.

    Returns
    -------
    dict
        Kernel name -> largest |C - Python| / tolerance (<= 1).

    Raises
    ------
    ReidentifyError
        At the first value outside the tolerance.
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.plant import build_plant_rhs

    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.reference import ReferenceController

    rng = np.random.default_rng(seed)
    rc = ReferenceController(params)
    prm, gains, c = np.asarray(flatten(params), float), rc.gains, params.controller
    out = {
        "default_params": _compare("default_params", cc.symbol("default_params", cc.n_prm), prm),
        "default_gains": _compare("default_gains", cc.symbol("default_gains", cc.n_gains), gains),
        "gains_compute": _compare("gains_compute", cc.gains(prm), gains),
    }
    zd = rng.uniform(c.z_min_m, c.z_max_m, n)
    y = np.column_stack(
        [
            zd + rng.uniform(-1e-3, 1e-3, n),
            rng.uniform(c.pressure_min_Pa + 2e4, c.pressure_max_Pa + 5e4, n),
        ]
    )
    r = np.column_stack(
        [zd, rng.uniform(-0.3, 0.3, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)]
    )
    # one mapped call (the same instructions per point as rc.init_state, bit-identical)
    st = np.asarray(rc.kernels.init.map(n)(prm, gains, y.T, r.T, np.zeros((1, n)))[0], float).T
    # perturb the observer and the estimate (not the age counters: their values are discrete)
    spread = {"rho_dis_N": 200.0, "rho_force_N": 400.0, "z_err_hat_m": 1e-5}
    spread |= {"zdot_hat_m_per_s": 1e-2, "zddot_hat_m_per_s2": 0.1, "p_pred_Pa": 500.0}
    sigma = [spread.get(s.name, 0.0) for s in sg.STATE]
    st += rng.normal(0, sigma, st.shape)
    py = rc.kernels.update.map(n)(prm, gains, st.T, y.T, r.T)
    cu = _c_update_rows(cc, prm, gains, st, y, r)
    names = ("e_V", "state", "diag", "status", "direct", "u_direct")
    for k, name in enumerate(f"update.{x}" for x in names):
        out[name] = _compare(name, cu[k], np.asarray(py[k], float).T)
    # the output's effective voltage over and beyond the voltage range (the crossing, the
    # limits), the status bits, the direct choice
    e = rng.uniform(-8.0, 8.0, n)
    s_in = rng.choice([0.0, 2.0, 4.0, 8.0, 64.0], n)
    d_in, ud = rng.choice([0.0, 1.0], n), rng.uniform(-8.0, 8.0, n)
    u_p, s_p = rc.kernels.output.map(n)(prm, *(a[None, :] for a in (e, s_in, d_in, ud)))
    out["output"] = _compare(
        "output",
        _c_output_rows(cc, prm, gains, e, s_in, d_in, ud),
        np.column_stack([np.asarray(u_p).ravel(), np.asarray(s_p).ravel()]),
    )
    x = np.column_stack(
        [
            rng.uniform(1.02e5, 8.0e5, n),
            rng.uniform(c.z_min_m, c.z_max_m, n),
            rng.uniform(-0.5, 0.5, n),
        ]
    )
    uu = rng.uniform(-5, 5, n)
    f = build_plant_rhs().map(n)
    out["plant_rhs"] = _compare(
        "plant_rhs",
        _c_plant_rows(cc, prm, x, uu),
        np.asarray(f(prm, x.T, uu[None, :]), float).T,
    )
    return out


# The C side of the comparison: the compiled functions called once per point on rows of
# preallocated arrays (what GeneratedController.update/output/plant do per call, without
# converting and allocating every argument each time: a tenth of the time).


def _rows(cc: Any, a: np.ndarray) -> tuple[np.ndarray, int, int]:
    """``a`` as a contiguous array of the library's real type, its address and row stride."""
    b = cc.buf(a)
    return b, b.ctypes.data, b.strides[0] if b.ndim > 1 else b.itemsize


def _c_update_rows(
    cc: Any, prm: np.ndarray, gains: np.ndarray, st: np.ndarray, y: np.ndarray, r: np.ndarray
) -> list[np.ndarray]:
    """``<prefix>_kernel_ctrl_update`` at every row: the six outputs of cc.update, stacked."""
    n = st.shape[0]
    p, g = cc.buf(prm), cc.gains_struct(prm, gains)
    # the valve's flow at each row's measurement (<prefix>_kernel_valve_flow, as the step)
    flow = np.array([cc.valve_flow(prm, gains, y[i], g) for i in range(n)])
    ins = [_rows(cc, a) for a in (st, y, r, flow)]
    outs = [_rows(cc, np.zeros((n, m))) for m in (1, len(sg.STATE), 1 + len(sg.DIAG), 1, 1, 1)]
    fn, pp, pg = cc._c_kernel_ctrl_update, p.ctypes.data, g.ctypes.data
    for i in range(n):
        fn(pp, pg, *(a + i * k for _, a, k in ins), *(a + i * k for _, a, k in outs))
    e_v, state, out, status, direct, u_direct = (b.astype(float) for b, _, _ in outs)
    return [e_v, state, out[:, 1:], status, direct, u_direct]


def _c_output_rows(cc: Any, prm: np.ndarray, gains: np.ndarray, *cols: np.ndarray) -> np.ndarray:
    """``<prefix>_kernel_ctrl_output`` at every point of the columns: (n, 2) (voltage, status)."""
    n = cols[0].size
    p, g = cc.buf(prm), cc.gains_struct(prm, gains)
    (u, au, ku), (s, as_, ks) = _rows(cc, np.zeros(n)), _rows(cc, np.zeros(n))
    fn, pp, pg = cc._c_kernel_ctrl_output, p.ctypes.data, g.ctypes.data
    for i, x in enumerate(zip(*(c.tolist() for c in cols), strict=True)):
        fn(pp, pg, *x, au + i * ku, as_ + i * ks)
    return np.column_stack([u.astype(float), s.astype(float)])


def _c_plant_rows(cc: Any, prm: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``<prefix>_plant_rhs`` at every row of ``x`` with input ``u``: (n, 3)."""
    p = cc.buf(prm)
    (_, ax, kx), (dx, ad, kd) = _rows(cc, x), _rows(cc, np.zeros((x.shape[0], 3)))
    fn, pp = cc._c_plant_rhs, p.ctypes.data
    for i, ui in enumerate(u.tolist()):
        fn(pp, ax + i * kx, ui, ad + i * kd)
    return dx.astype(float)


def _build_sil(gen: Path, box: dict[str, Any]) -> None:
    """Compile the generated C for the SIL check (runs in a worker thread: no CasADi here)."""
    try:
        h = hashlib.sha256(b"".join(f.read_bytes() for f in sorted(gen.glob("*.[ch]"))))
        box["cc"] = build_generated(
            gen, cache_dir("reidentify") / f"sil-{h.hexdigest()[:16]}", "double"
        )
    except Exception as exc:  # noqa: BLE001 - handed to the main thread
        box["error"] = exc


def _base_sources(base_path: Path, tmp: Path) -> Path:
    """Generated sources of the old controller (``--base``), for the comparison.

    The cached ones of the simulations (:func:`pamgen.sim.simulate.generated_dir_for`); a base
    whose loop breaks a margin bound (the gate refuses it there) is generated into ``tmp`` with
    the bounds only warned about: it is run for comparison, not shipped.
    """
    # deferred: importing them at the top would load CasADi, Jinja2 with this module
    from pamgen.codegen.generate import generate
    from pamgen.model.margin_gate import MarginError, MarginWarning
    from pamgen.sim.simulate import generated_dir_for

    try:
        return generated_dir_for(load_params(base_path))
    except MarginError:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MarginWarning)
            generate(base_path, tmp / "generated", margins="warn")
        return tmp / "generated"


def fig5_check(
    truth_path: Path,
    params_path: Path,
    generated: Path,
    base_path: Path,
    effects: Any = None,
) -> dict[str, Any]:
    """Fig. 5 closed loop against the true rig: the new controller, and the old for comparison.

    With ``effects`` (:class:`pamgen.identify.simulated_data.Imperfections`, a dataset's
    ``true_effects.toml``) the true rig runs in the independent plant :mod:`pamgen.sim.rig` with
    those effects, as the dataset was made; otherwise in the project's own truth simulator.

    Parameters
    ----------
    truth_path : Path
        Parameter file of the simulated rig.
    params_path : Path
        Identified parameter file (the new controller).
    generated : Path
        C generated from ``params_path``.
    base_path : Path
        Base parameter file (the old controller).
    effects : Imperfections, optional
        The true rig's effects: run it in the independent plant with them.

    Returns
    -------
    dict
        ``{"new": metrics, "old": metrics}`` (:func:`pamgen.sim.report.metrics`) and the
        runs as ``new_result``, ``old_result`` (:class:`pamgen.sim.simulate.SimResult`).

    Raises
    ------
    ReidentifyError
        If the new controller breaks a bound of :data:`FIG5_BOUNDS` or faults.
    """
    # deferred: importing it at the top would load CasADi, Jinja2 with this module
    from pamgen.sim.simulate import run_c

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="pamgen-base-") as tmp:
        old = _base_sources(base_path, Path(tmp))
        for tag, ctrl, gen in (("new", params_path, generated), ("old", base_path, old)):
            sc = two_rig_scenario("fig5", truth_path, ctrl, name=f"fig5_{tag}")
            if effects is None:
                res = run_c(sc, generated_dir=gen)
            else:
                runner = LoopRunner.for_scenario(sc, generated_dir=gen)
                noise = pressure_noise(sc.n_steps, effects.pressure_noise_Pa, sc.truth["seed"])
                res = runner.run(truth_vector(truth_path, effects), noise)
            ts = sc.controller_params().controller.sample_period_s
            out[tag] = metrics(res, ts, sc.duration_s)
            out[f"{tag}_result"] = res
    m = out["new"]
    bad = [f"{k} = {m[k]:.4g} > {b:.4g}" for k, b in FIG5_BOUNDS.items() if not m[k] <= b]
    if m["fault_steps"]:
        bad.append(f"{m['fault_steps']} fault steps")
    if bad:
        raise ReidentifyError(
            f"fig5 closed-loop check against {truth_path} failed: " + "; ".join(bad)
        )
    return out
