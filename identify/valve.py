"""Valve characteristic phi(p, U), eq. (4)-(6): area gain, dead zone and shifted zero.

Experiment (``valve.csv``, columns ``run, t_s, U_V, p_Pa, V_vessel_m3``): the valve fills
(U above the dead zone, from ambient) or empties (U below it, from near supply) a closed rigid
vessel of known volume, one run per set-point voltage; the pressure is logged.  The vessel is
taken as **isothermal** (a rigid metal vessel whose wall holds the gas at room temperature
``gas.T_K`` during fills of seconds), so by eq. (1) with ``V`` constant

    mdot = V_vessel / (R T) * dp/dt.

``dp/dt`` comes from a Savitzky-Golay fit of the logged pressure.  The parametric valve model of
:func:`pamgen.model.valve_flow.valve_mass_flow` (Saint-Venant flow through the area
``c * u_eff(U)``, ``u_eff`` zero in the dead zone ``|U - u_0| <= h``) is then fitted to the
measured flows: a linear estimate (per run the flow divided by its pressure function is
``c (U - u_0 - h)`` filling and ``c (U - u_0 + h)`` emptying) started a nonlinear least-squares
fit of ``(c, u_0, h)`` over every sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from pamgen.identify.adequacy import noise_level, window_samples
from pamgen.identify.fit import FitStats, edge_mask, fit_stats, smooth
from pamgen.identify.io import (
    IdentificationError,
    Table,
    check_range,
    check_sampling,
    constant_per_run,
    read_csv,
    runs,
    sample_period,
    warn,
)
from pamgen.identify.savgol import savgol_coeffs
from pamgen.identify.valve_shape import (
    CHOOSE_ISO_RATIO,
    IsoFit,
    choked_equivalent_gain,
    fit_iso,
    iso_flow,
)
from pamgen.model.parameters import Gas
from pamgen.model.valve_flow import valve_mass_flow

COLUMNS = ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3")
#: length of the local fit for dp/dt, s
WINDOW_S = 0.2
#: cut from the start (spool travel, filter edge) and end of every run, s
SKIP_S = 0.1
#: samples whose pressure function is below this fraction of its choked value are not used
#: (near ps filling, near p0 emptying the flow vanishes and dp/dt is mostly noise)
MIN_FLOW_FUNCTION = 0.2
#: a run "flows" when its mean flow exceeds this many standard errors
FLOW_SIGNIFICANCE = 8.0
#: largest plausible set-point voltage: the parameter file's bound (+-10 V, 0..10 V inputs or a
#: current loop; beyond 100 V it is mV, not V)
VOLTAGE_MAX_V = 100.0


@dataclass(frozen=True)
class ValveRun:
    """One set-point voltage of the vessel experiment.

    Attributes
    ----------
    run : float
        Run number.
    U_V : float
        Set-point voltage, V.
    direction : int
        +1 filling, -1 emptying, 0 no significant flow (inside the dead zone).
    p_Pa, mdot_kg_per_s : numpy.ndarray
        Pressure and measured flow of the samples used.
    """

    run: float
    U_V: float
    direction: int
    p_Pa: np.ndarray
    mdot_kg_per_s: np.ndarray


@dataclass(frozen=True)
class ValveFit:
    """Result of the valve identification.

    Attributes
    ----------
    area_gain_m2_per_V, zero_shift_V, deadzone_halfwidth_V : float
        ``c``, ``u_0`` and ``h`` of the valve model.
    stderr : dict of str to float
        Standard errors of the three estimates.
    stats : FitStats
        Flow residuals, kg/s.
    runs : list of ValveRun
        Per-voltage data.
    source : Path
        The file.
    notes : list of str
        Warnings issued.
    flow : str
        Flow shape chosen by the data: ``"saint-venant"`` or ``"iso6358"``
        (:mod:`pamgen.identify.valve_shape`).  With ``"iso6358"`` the three values above
        are the ISO fit's zero and dead zone and its *effective* choked-equivalent area gain.
    saint_venant : tuple of float
        ``(c, u_0, h)`` of the Saint-Venant fit.
    sv_rms_kg_per_s : float
        Flow residual RMS of the Saint-Venant fit.
    iso : IsoFit or None
        The ISO 6358 fit.
    offset_Pa : float
        Pressure-sensor offset removed from the readings, Pa.
    vessel_m3 : float
        Vessel volume (median over the runs), m^3.
    sample_period_s : float
        Sample period of ``valve.csv``, s.
    """

    area_gain_m2_per_V: float
    zero_shift_V: float
    deadzone_halfwidth_V: float
    stderr: dict[str, float]
    stats: FitStats
    runs: list[ValveRun]
    source: Path
    notes: list[str] = field(default_factory=list)
    flow: str = "saint-venant"
    saint_venant: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sv_rms_kg_per_s: float = 0.0
    iso: IsoFit | None = None
    offset_Pa: float = 0.0
    vessel_m3: float = 0.0
    sample_period_s: float = 0.0


def _gas_view(gas: Gas) -> SimpleNamespace:
    return SimpleNamespace(**{k: getattr(gas, k) for k in gas.__dataclass_fields__})


def flow_model(gas: Gas, n: int) -> ca.Function:
    """``phi(p[1xn], U[1xn], c, u0, h) -> mdot[1xn]`` from :func:`valve_mass_flow`.

    Parameters
    ----------
    gas : Gas
        Gas constants and supply/ambient pressure.
    n : int
        Number of points evaluated at once.

    Returns
    -------
    casadi.Function
        The valve model mapped over ``n`` points, kg/s.
    """
    return _model(gas, n, jacobian=False)


def _model(gas: Gas, n: int, jacobian: bool) -> ca.Function:
    p, u, c, u0, h = (ca.SX.sym(s) for s in ("p", "U", "c", "u0", "h"))
    prm = SimpleNamespace(
        gas=_gas_view(gas),
        valve=SimpleNamespace(area_gain_m2_per_V=c, zero_shift_V=u0, deadzone_halfwidth_V=h),
    )
    mdot = valve_mass_flow(p, u, prm)
    outs = [mdot, ca.jacobian(mdot, ca.vertcat(c, u0, h))] if jacobian else [mdot]
    return ca.Function("phi", [p, u, c, u0, h], outs).map(n)


def _flow_functions(gas: Gas, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pressure functions of the model: g_in = ps psi(p/ps), g_out = p psi(p0/p), kg/(m^2 s).

    They are the model's flow per unit opening area (``c = 1``, no dead zone, ``U = +-1``).
    """
    f = flow_model(gas, p.size)
    row = p[None, :]
    g_in = np.asarray(f(row, 1.0, 1.0, 0.0, 0.0), float).ravel()
    g_out = -np.asarray(f(row, -1.0, 1.0, 0.0, 0.0), float).ravel()
    return g_in, g_out


def _measure_run(tab: Table, ix: np.ndarray, gas: Gas) -> tuple[float, ValveRun, np.ndarray]:
    u = constant_per_run(tab, ix, "U_V")
    vol = constant_per_run(tab, ix, "V_vessel_m3")
    t, p = tab["t_s"][ix], tab["p_Pa"][ix]
    run = float(tab["run"][ix[0]])
    try:
        _, dp, _ = smooth(t, p, WINDOW_S)
    except ValueError as exc:
        raise IdentificationError(tab.path, f"run {run:g}: {exc}") from None
    mdot = vol / (gas.R_J_per_kgK * gas.T_K) * dp
    keep = edge_mask(t.size, t, SKIP_S, SKIP_S)
    m = mdot[keep]
    if m.size < 10:
        raise IdentificationError(
            tab.path,
            f"run {run:g}: too few points ({m.size} after cutting {SKIP_S} s at either end)",
        )
    # standard error of the mean flow: the mean of the smoothed derivative over the kept
    # samples is one linear filter of the raw pressure, whose white noise (estimated from the
    # data) it passes with the filter's norm -- at any sample rate
    dt = float(np.median(np.diff(t)))
    h = savgol_coeffs(window_samples(WINDOW_S, dt), 2, deriv=1, delta=dt)
    mean_filter = np.convolve(keep / max(1, int(keep.sum())), h)
    sem = vol / (gas.R_J_per_kgK * gas.T_K) * noise_level(p) * float(np.linalg.norm(mean_filter))
    direction = int(np.sign(np.mean(m))) if abs(np.mean(m)) > FLOW_SIGNIFICANCE * sem else 0
    g_in, g_out = _flow_functions(gas, p)
    g = g_in if direction > 0 else g_out
    if direction:
        keep &= g >= MIN_FLOW_FUNCTION * g.max()
    if direction and keep.sum() < 10:
        raise IdentificationError(
            tab.path,
            f"run {run:g}: too few points where the flow is "
            "measurable (pressure too close to supply/ambient)",
        )
    g_k = g[keep]
    k = float(np.dot(mdot[keep], g_k) / np.dot(g_k, g_k)) if direction else 0.0
    return k, ValveRun(run, u, direction, p[keep], mdot[keep]), g_k


def _linear_estimate(source: Path, rv: list[ValveRun], k: list[float]) -> np.ndarray:
    rows, rhs = [], []
    for r, kk in zip(rv, k, strict=True):
        if r.direction:
            rows.append([r.U_V, -1.0, 0.0] if r.direction > 0 else [r.U_V, 0.0, -1.0])
            rhs.append(kk)
    for d, name in (
        (1, "filling (U above the dead zone)"),
        (-1, "emptying (U below the dead zone)"),
    ):
        volts = {round(r.U_V, 6) for r in rv if r.direction == d}
        if len(volts) < 2:
            raise IdentificationError(
                source,
                f"too few set-point voltages with {name}: {len(volts)} distinct, at "
                "least 2 are needed to separate the area gain from the dead zone",
            )
    sol, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    c, a_in, a_out = sol
    return np.array([c, (a_in + a_out) / (2 * c), (a_in - a_out) / (2 * c)])


def identify_valve(path: str | Path, gas: Gas, offset_Pa: float = 0.0) -> ValveFit:
    """Identify ``c``, the shifted zero and the dead zone from closed-vessel runs.

    Parameters
    ----------
    path : str or Path
        ``valve.csv``.
    gas : Gas
        Gas constants, supply and ambient pressure (carried from the base parameters).
    offset_Pa : float
        Pressure-sensor offset subtracted from every reading, Pa (from the area ramps).

    Returns
    -------
    ValveFit
        The valve parameters and the per-run data.

    Raises
    ------
    IdentificationError
        Bad file, too few runs/voltages, a non-physical fit (``c <= 0``, ``h < 0``).
    """
    tab = read_csv(path, COLUMNS, 50)
    check_range(
        tab, "p_Pa", 1.0e4, 2.0e6, "pressures must be absolute, in Pa (not bar, not relative)"
    )
    check_range(tab, "V_vessel_m3", 1.0e-5, 1.0, "the vessel volume must be in m^3")
    check_range(
        tab,
        "U_V",
        -VOLTAGE_MAX_V,
        VOLTAGE_MAX_V,
        "set-point voltages must be in V (a value in mV is 1000 times too large)",
    )
    check_sampling(tab, WINDOW_S)
    if offset_Pa:
        tab.columns["p_Pa"] = tab["p_Pa"] - offset_Pa
    segments = runs(tab)  # may split runs at dropped rows (a note)
    notes = list(tab.notes)
    rv, ks, gs = [], [], []
    for ix in segments:
        try:
            k, r, g = _measure_run(tab, ix, gas)
        except IdentificationError as exc:
            if ix[0] not in tab.fragments:
                raise
            notes.append(warn(tab.path, f"a piece of a split run skipped: {exc.problem}"))
            continue
        rv.append(r)
        ks.append(k)
        gs.append(g)
    theta0 = _linear_estimate(tab.path, rv, ks)
    p = np.concatenate([r.p_Pa for r in rv])
    u = np.concatenate([np.full(r.p_Pa.size, r.U_V) for r in rv])
    y = np.concatenate([r.mdot_kg_per_s for r in rv])
    f = flow_model(gas, p.size)
    fj = _model(gas, p.size, jacobian=True)
    scale = np.array([theta0[0], 1.0, 1.0])
    ys = float(np.std(y))

    def resid(x: np.ndarray) -> np.ndarray:
        return (np.asarray(f(p[None, :], u[None, :], *(x * scale)), float).ravel() - y) / ys

    def jac(x: np.ndarray) -> np.ndarray:
        j = np.asarray(fj(p[None, :], u[None, :], *(x * scale))[1], float).reshape(-1, 3)
        return j * scale / ys

    sol = least_squares(resid, theta0 / scale, jac=jac, method="lm", x_scale="jac")
    c, u0, h = sol.x * scale
    if not (c > 0 and h >= 0):
        raise IdentificationError(
            tab.path,
            f"the fitted valve is not physical: area gain "
            f"{c:.4g} m^2/V, dead-zone half-width {h:.4g} V",
        )
    jac_phys = sol.jac * ys / scale
    dof = max(1, y.size - 3)
    # neighbouring smoothed samples share their noise: the variance times a window's samples
    n_w = window_samples(WINDOW_S, sample_period(tab))
    s2 = float(np.sum((sol.fun * ys) ** 2) / dof) * n_w
    cov = np.linalg.pinv(jac_phys.T @ jac_phys) * s2
    se = np.sqrt(np.abs(np.diag(cov)))
    y_fit = np.asarray(f(p[None, :], u[None, :], c, u0, h), float).ravel()
    sv = (float(c), float(u0), float(h))
    sv_rms = float(np.sqrt(np.mean((y - y_fit) ** 2)))
    iso = fit_iso(gas, p, u, y, sv, n_w)
    flow = "iso6358" if iso.rms_kg_per_s < CHOOSE_ISO_RATIO * sv_rms else "saint-venant"
    if flow == "iso6358":
        u0, h = iso.zero_shift_V, iso.deadzone_halfwidth_V
        c = choked_equivalent_gain(gas, iso.conductance_m3_per_sPa_per_V)
        rel = c / iso.conductance_m3_per_sPa_per_V
        se = np.array(
            [
                iso.stderr["conductance_m3_per_sPa_per_V"] * rel,
                iso.stderr["zero_shift_V"],
                iso.stderr["deadzone_halfwidth_V"],
            ]
        )
        y_fit = iso_flow(
            gas, p, u, np.array([iso.conductance_m3_per_sPa_per_V, iso.critical_ratio, u0, h])
        )
    for r in rv:
        inside = abs(r.U_V - u0) <= h
        if inside and r.direction:
            notes.append(
                warn(
                    tab.path,
                    f"run {r.run:g} at U = {r.U_V:g} V shows flow but lies "
                    f"inside the identified dead zone {u0:.3f} +- {h:.3f} V",
                )
            )
        if not inside and not r.direction:
            notes.append(
                warn(
                    tab.path,
                    f"run {r.run:g} at U = {r.U_V:g} V shows no flow but "
                    f"lies outside the dead zone {u0:.3f} +- {h:.3f} V",
                )
            )
    return ValveFit(
        float(c),
        float(u0),
        float(h),
        {
            "area_gain_m2_per_V": float(se[0]),
            "zero_shift_V": float(se[1]),
            "deadzone_halfwidth_V": float(se[2]),
        },
        fit_stats(y, y_fit),
        rv,
        tab.path,
        notes,
        flow,
        sv,
        sv_rms,
        iso,
        float(offset_Pa),
        float(np.median(tab["V_vessel_m3"])),
        sample_period(tab),
    )
