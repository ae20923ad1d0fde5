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

from pamgen.identify.adequacy import window_samples
from pamgen.identify.area import read_area
from pamgen.identify.fit import (
    REVERSAL_TRAVEL_M,
    FitStats,
    edge_mask,
    fit_stats,
    since_reversal,
    smooth,
)
from pamgen.identify.io import (
    IdentificationError,
    Table,
    constant_per_run,
    runs,
    sample_period,
    warn,
)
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
#: a run's mean force residual beyond this share of its weight is another load (2 %: 18 N at
#: 90 kg, beyond the 10 % aim of a bearing's f_c of 14 N by far)
RUN_OFFSET_MAX = 0.02
#: ... and beyond this many of its standard errors
RUN_SIGNIFICANCE = 5.0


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
        Standard errors, corrected for the correlation of neighbouring smoothed samples
        (the residual variance times the samples of a smoothing window, as the ramps' fit).
    speeds_m_per_s : tuple of float
        Distinct cruise speeds found (signed).
    stats : FitStats
        Force residuals, N.
    zdot_m_per_s, force_N : numpy.ndarray
        Cruising samples: velocity and friction force ``y - d(z)`` (for plots).
    z_m, load_kg, residual_N : numpy.ndarray
        Their position, load and fit residual (for the adequacy checks).
    sample_period_s : float
        Sample period of ``friction.csv``, s.
    source : Path
        The file.
    notes : list of str
        Warnings issued.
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
    sample_period_s: float = 0.0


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
    return read_area(path, WINDOW_S)


def _cruise_samples(
    tab: Table,
    area: tuple[float, ...],
    gas: Gas,
    load: Load,
    offset_Pa: float = 0.0,
    hysteresis: float = 0.0,
) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[str], np.ndarray]:
    p0, g, eps = gas.ambient_pressure_Pa, load.gravity_m_per_s2, load.friction_tanh_velocity_m_per_s
    out: list[list[np.ndarray]] = [[], [], [], [], []]
    speeds = []
    for ix in runs(tab):
        m = constant_per_run(tab, ix, "load_kg")
        t = tab["t_s"][ix]
        try:
            z, v, a = smooth(t, tab["z_m"][ix], WINDOW_S)
            p, _, _ = smooth(t, tab["p_Pa"][ix], WINDOW_S)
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
        f_m = (p - offset_Pa - p0) * npoly.polyval(z, area)
        y = f_m * (1.0 - hysteresis * np.sign(v)) - m * (g + a)
        run = np.full(t.size, tab["run"][ix[0]])
        for lst, arr in zip(out, (z, v, y, np.full(t.size, m), run), strict=True):
            lst.append(arr[keep])
        speeds.append(float(np.median(v[keep])))
    if not speeds:
        raise IdentificationError(
            tab.path,
            "no constant-velocity samples found (|zddot| < "
            f"{CRUISE_ACCEL} m/s^2, |zdot| > {MIN_SPEED_EPS} eps)",
        )
    z, v, y, mm, rr = (np.concatenate(x) for x in out)
    return tab.path, z, v, y, mm, np.array(speeds), list(tab.notes), rr


def _check_runs_agree(
    src: Path, res: np.ndarray, run: np.ndarray, mass: np.ndarray, g: float, n_w: int
) -> None:
    """Raise if some runs need a different force than the others to move (another load).

    Every run of the moves obeys the same force balance: after the fit its residual averages
    to zero up to noise.  A run whose mean residual is beyond :data:`RUN_OFFSET_MAX` of its
    weight and beyond :data:`RUN_SIGNIFICANCE` standard errors holds another force than its
    ``load_kg`` says: a heavier or lighter load, a run of another rig mixed in, a changed set-up.
    Checked before the friction's sign, whose error it would otherwise appear as.
    """
    bad = []
    for r in np.unique(run):
        sel = run == r
        mean = float(np.mean(res[sel]))
        # the run's own noise (its scatter about its mean): the others' offsets do not count
        se = float(np.std(res[sel])) / np.sqrt(max(1.0, sel.sum() / n_w))
        weight = float(np.mean(mass[sel])) * g
        if abs(mean) > max(RUN_SIGNIFICANCE * se, RUN_OFFSET_MAX * weight):
            bad.append((r, mean, weight))
    if not bad:
        return
    heavy = sorted(r for r, mean, _ in bad if mean > 0)
    light = sorted(r for r, mean, _ in bad if mean < 0)

    def runs_text(rs: list[float]) -> str:
        shown = ", ".join(f"{x:g}" for x in rs[:8]) + (", ..." if len(rs) > 8 else "")
        return f"run{'s' * (len(rs) > 1)} {shown}"

    means = {r: mean for r, mean, _ in bad}
    if heavy and light:  # two groups: the difference between them is the other load
        dF = float(np.median([means[r] for r in heavy]) - np.median([means[r] for r in light]))
        what = f"{runs_text(heavy)} need {dF:.3g} N ({dF / g:.3g} kg) more than {runs_text(light)}"
    else:
        rs, sign = (heavy, 1.0) if heavy else (light, -1.0)
        dF = float(np.median([sign * means[r] for r in rs]))
        word = "more" if sign > 0 else "less"
        what = f"{runs_text(rs)} need {dF:.3g} N ({dF / g:.3g} kg) {word} than the others"
    raise IdentificationError(
        src,
        f"the runs do not share one force balance: {what}, beyond {100 * RUN_OFFSET_MAX:g} % "
        "of their weight: a load other than their load_kg, runs of another rig mixed in, or a "
        "changed set-up (the friction fit would absorb it as a wrong f_c)",
    )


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
    src, z, v, y, mm, run_speeds, notes, run_ids = _cruise_samples(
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
    X = np.column_stack([*cols, nuis])
    sol, *_ = np.linalg.lstsq(X, rhs, rcond=None)
    res = rhs - X @ sol
    dt = sample_period(tab)
    n_w = window_samples(WINDOW_S, dt)  # neighbouring smoothed samples share their noise
    cov = np.linalg.pinv(X.T @ X) * float(res @ res) / max(1, rhs.size - X.shape[1]) * n_w
    se = np.sqrt(np.abs(np.diag(cov)))
    _check_runs_agree(src, res, run_ids, mm, load.gravity_m_per_s2, n_w)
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
        rhs - X @ sol,
        dt,
    )
