"""Bearing friction f_c, f_v of eq. (9): constant-velocity moves at several speeds.

Experiment (``friction.csv``, columns ``run, t_s, z_m, p_Pa, load_kg``; optional file): the rig,
under any working position controller (the one being replaced will do), moves the trolley up and
down through the operating range at constant speed, several speeds (e.g. 0.02 to 0.15 m/s) in
both directions, one run per move.  Position and absolute pressure are logged.

During the constant-velocity part of a move eq. (8) with eq. (12) gives the friction force

    y = (p - p0) A(z) - m_s (g + zddot) = f_c tanh(zdot / eps) + f_v zdot + d(z),

with A(z) from the area fit (:mod:`pamgen.identify.area`).  ``d(z) = d_0 + d_1 z + d_2 z^2``
absorbs what is left of the area fit's error, ``(p - p0) dA(z)``: it is the same moving up and
down, while friction changes sign with the motion, so f_c is set by the up/down difference and
f_v by its growth with speed.  Linear least squares over every cruising sample (``|zddot|``
small, ``|zdot| > 3 eps``).  Moves in one direction only, or at one speed only, do not
separate the terms: then the base parameter file's values are kept (f_c and f_v, or f_v only)
with a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.identify.area import read_area
from pamgen.identify.fit import (
    REVERSAL_TRAVEL_M,
    FitStats,
    edge_mask,
    fit_stats,
    since_reversal,
    smooth,
)
from pamgen.identify.io import IdentificationError, Table, constant_per_run, runs, warn
from pamgen.model.parameters import Gas, Load

#: local fit length for zdot, zddot and the pressure, s
WINDOW_S = 0.1
#: cruising: |zddot| below this, m/s^2
CRUISE_ACCEL = 0.05
#: cruising: |zdot| above this many eps
MIN_SPEED_EPS = 3.0
#: cruise speeds closer than this ratio count as one speed
SPEED_RATIO = 1.3
#: fewest cruising samples
MIN_POINTS = 50
#: a sensor lag counts beyond this many standard errors (the least-squares ones times the
#: square root of the smoothing window's sample count: neighbouring samples share their noise)
LAG_SIGNIFICANCE = 4.0


@dataclass(frozen=True)
class FrictionFit:
    """Result of the friction identification.

    Attributes
    ----------
    coulomb_N, viscous_Ns_per_m : float
        f_c and f_v (identified, or the base values where the data do not allow).
    identified : tuple of str
        Which of ``"coulomb"``, ``"viscous"`` come from the data.
    stderr : dict of str to float
        Formal standard errors (samples are correlated in time: read as a lower bound).
    speeds_m_per_s : tuple of float
        Distinct cruise speeds found (signed).
    stats : FitStats
        Force residuals, N.
    zdot_m_per_s, force_N : numpy.ndarray
        Cruising samples: velocity and friction force ``y - d(z)`` (for plots).
    z_m, load_kg, residual_N : numpy.ndarray
        Their position, load and fit residual (for the adequacy checks).
    source : Path
        The file.
    notes : list of str
        Warnings issued.
    sensor_lag_s : float
        Lag of the pressure reading estimated from the moves, s (0: not significant, or one
        load only); f_v is fitted with it removed.
    """

    coulomb_N: float
    viscous_Ns_per_m: float
    identified: tuple[str, ...]
    stderr: dict[str, float]
    speeds_m_per_s: tuple[float, ...]
    stats: FitStats
    zdot_m_per_s: np.ndarray
    force_N: np.ndarray
    source: Path
    notes: list[str] = field(default_factory=list)
    z_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    load_kg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    residual_N: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sensor_lag_s: float = 0.0


def read_friction(path: str | Path) -> Table:
    """Read and sanity-check ``friction.csv`` (the columns of ``area.csv``).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Table
        Its columns.
    """
    return read_area(path)


def _cruise_samples(
    tab: Table,
    area: tuple[float, ...],
    gas: Gas,
    load: Load,
    offset_Pa: float = 0.0,
    hysteresis: float = 0.0,
) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str]]:
    p0, g, eps = gas.ambient_pressure_Pa, load.gravity_m_per_s2, load.friction_tanh_velocity_m_per_s
    out: list[list[np.ndarray]] = [[], [], [], [], [], []]
    speeds = []
    for ix in runs(tab):
        m = constant_per_run(tab, ix, "load_kg")
        t = tab["t_s"][ix]
        try:
            z, v, a = smooth(t, tab["z_m"][ix], WINDOW_S)
            p, pdot, _ = smooth(t, tab["p_Pa"][ix], WINDOW_S)
        except ValueError as exc:
            if ix[0] in tab.fragments:  # a piece of a run split at a dropped row: too short
                tab.notes.append(
                    warn(tab.path, f"{exc}: a piece of run {tab['run'][ix[0]]:g} skipped")
                )
                continue
            raise IdentificationError(tab.path, f"run {tab['run'][ix[0]]:g}: {exc}") from None
        keep = (
            edge_mask(t.size, t, WINDOW_S, WINDOW_S)
            & (np.abs(a) < CRUISE_ACCEL)
            & (np.abs(v) > MIN_SPEED_EPS * eps)
            & (p > p0)
            & (since_reversal(z, v) >= REVERSAL_TRAVEL_M)
        )
        if keep.sum() < 10:
            continue
        # eq. (8) with the sensor offset removed and the hysteresis share (issue 16)
        a_z = npoly.polyval(z, area) * (1.0 - hysteresis * np.sign(v))
        y = (p - offset_Pa - p0) * a_z - m * (g + a)
        # what a reading that lags by tau hides of the force: tau A(z) (1 - alpha s) dp/dt
        lag = a_z * pdot
        hys = np.sign(v) * (p - offset_Pa - p0) * npoly.polyval(z, area)  # -dy/d alpha
        for lst, arr in zip(out, (z, v, y, np.full(t.size, m), lag, hys), strict=True):
            lst.append(arr[keep])
        speeds.append(float(np.median(v[keep])))
    if not speeds:
        raise IdentificationError(
            tab.path,
            "no constant-velocity samples found (|zddot| < "
            f"{CRUISE_ACCEL} m/s^2, |zdot| > {MIN_SPEED_EPS} eps)",
        )
    z, v, y, mm, lag, hys = (np.concatenate(x) for x in out)
    return tab.path, z, v, y, mm, lag, hys, np.array(speeds), list(tab.notes)


def _distinct(speeds: np.ndarray) -> list[float]:
    out: list[float] = []
    for s in sorted(speeds, key=abs):
        if not out or abs(s) > SPEED_RATIO * abs(out[-1]) or np.sign(s) != np.sign(out[-1]):
            out.append(float(s))
    return sorted(set(out))


def identify_friction(
    tab: Table,
    area: tuple[float, ...],
    gas: Gas,
    load: Load,
    base: tuple[float, float],
    offset_Pa: float = 0.0,
    hysteresis: float = 0.0,
) -> FrictionFit:
    """Fit f_c and f_v (eq. 9) to constant-velocity moves where the data allow.

    Parameters
    ----------
    tab : Table
        ``friction.csv`` (see :func:`read_friction`).
    area : tuple of float
        A(z) coefficients from the area fit.
    gas : Gas
        Gives p0.
    load : Load
        Gives g and eps.
    base : tuple of float
        ``(f_c, f_v)`` of the base parameter file, kept where the data cannot tell.
    offset_Pa : float
        Pressure-sensor offset subtracted from every reading, Pa
        (:mod:`pamgen.identify.effects`).
    hysteresis : float
        Share ``alpha`` of the muscle force lost moving up and gained moving down, 1.

    Returns
    -------
    FrictionFit
        The friction coefficients and the data.

    Raises
    ------
    IdentificationError
        Bad file, no cruising samples, a clearly negative coefficient.
    """
    src, z, v, y, mm, lag, hys, run_speeds, notes = _cruise_samples(
        tab, area, gas, load, offset_Pa, hysteresis
    )
    if z.size < MIN_POINTS:
        raise IdentificationError(
            src,
            f"too few points: {z.size} constant-velocity sample(s), at least {MIN_POINTS} needed",
        )
    eps = load.friction_tanh_velocity_m_per_s
    speeds = _distinct(run_speeds)
    both = any(s > 0 for s in speeds) and any(s < 0 for s in speeds)
    n_speeds = min(sum(s > 0 for s in speeds), sum(s < 0 for s in speeds)) if both else 0
    fc, fv = base
    zc = z - np.mean(z)
    nuis = np.column_stack([np.ones_like(z), zc, zc**2])
    cols, names = [], []
    if both:
        cols.append(np.tanh(v / eps))
        names.append("coulomb")
    else:
        notes.append(
            warn(
                src,
                "moves in one direction only: Coulomb and viscous friction "
                "cannot be told from the weight; base values kept",
            )
        )
    if both and n_speeds >= 2:
        cols.append(v)
        names.append("viscous")
    elif both:
        notes.append(
            warn(
                src,
                "one speed per direction only: f_v cannot be told from f_c; "
                f"base f_v = {fv:g} N s/m kept",
            )
        )
    rhs = (
        y
        - (0.0 if "coulomb" in names else fc * np.tanh(v / eps))
        - (0.0 if "viscous" in names else fv * v)
    )
    sol, se, X = _lstsq([*cols], nuis, rhs)
    tau, tau_se = 0.0, 0.0
    if "viscous" in names and len(np.unique(mm)) >= 2:
        # a lagging pressure reading looks like viscous friction, growing with the load: with
        # two loads and two speeds it separates; kept only when significant, and then f_c and
        # f_v are fitted with it and the hysteresis share's error removed
        # with the ramps' hysteresis share refined too: its error is, like the lag, a force
        # growing with the load that changes sign with the motion
        sol_l, se_l, X_l = _lstsq([*cols, -lag, -hys], nuis, rhs)
        k = len(names)
        se_tau = float(se_l[k] * np.sqrt(_samples_per_window(tab)))  # correlated samples
        if abs(sol_l[k]) > LAG_SIGNIFICANCE * se_tau:
            tau, tau_se = float(sol_l[k]), se_tau
            rhs = rhs + tau * lag + float(sol_l[k + 1]) * hys  # both removed: f_c, f_v as fitted
            sol, se, X = _lstsq([*cols], nuis, rhs)
            notes.append(
                warn(
                    src,
                    f"the pressure reading lags: {1e3 * tau:.3g} +- {1e3 * tau_se:.2g} ms "
                    "estimated from the moves (a lag reads as viscous friction growing with the "
                    "load); f_v is fitted with it removed (the controller's model has no sensor "
                    "lag)",
                )
            )
    est = dict(zip(names, sol[: len(names)], strict=True))
    err = dict(zip(names, se[: len(names)], strict=True))
    for key, label in (("coulomb", "f_c"), ("viscous", "f_v")):
        if key in est and est[key] < 0:
            if est[key] < -3 * err[key]:
                raise IdentificationError(
                    src,
                    f"the fitted {label} = {est[key]:.4g} is "
                    "negative: the moves do not show friction "
                    "opposing the motion",
                )
            notes.append(warn(src, f"fitted {label} = {est[key]:.3g} < 0 within noise: set to 0"))
            est[key] = 0.0
    fc, fv = est.get("coulomb", fc), est.get("viscous", fv)
    force = y - nuis @ sol[len(names) :]
    if tau:
        err["sensor_lag"] = tau_se
    res = rhs - X @ sol
    return FrictionFit(
        float(fc),
        float(fv),
        tuple(names),
        {k: float(x) for k, x in err.items()},
        tuple(speeds),
        fit_stats(rhs, X @ sol),
        v,
        force,
        src,
        notes,
        z,
        mm,
        res,
        tau,
    )


def _lstsq(
    cols: list[np.ndarray], nuis: np.ndarray, rhs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear least squares of ``rhs`` on the columns and the nuisance d(z): (sol, se, X)."""
    X = np.column_stack([*cols, nuis])
    sol, *_ = np.linalg.lstsq(X, rhs, rcond=None)
    res = rhs - X @ sol
    cov = np.linalg.pinv(X.T @ X) * float(res @ res) / max(1, rhs.size - X.shape[1])
    return sol, np.sqrt(np.abs(np.diag(cov))), X


def _samples_per_window(tab: Table) -> float:
    """Samples in one smoothing window: neighbouring smoothed samples share their noise."""
    dt = float(np.median(np.diff(tab["t_s"][: min(len(tab), 200)])))
    return max(1.0, WINDOW_S / dt) if dt > 0 else 1.0
