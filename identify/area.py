"""Virtual piston area A(z), eq. (12)-(14): slow pressure ramps at several loads.

Experiment (``area.csv``, columns ``run, t_s, z_m, p_Pa, load_kg``): for each load (the total
moving mass m_s, e.g. 30 to 120 kg as in the paper) the valve is driven just beyond its dead
zone so that the pressure rises slowly and the trolley climbs through the operating range, then
falls slowly back (one run per load and direction).  Position and absolute pressure are logged.

For such slow motion eq. (8) with eq. (9) and (12) gives every sample's area (eq. 13)

    A = (m_s (g + zddot) + f_c tanh(zdot / eps) + f_v zdot) / (p - p0),   p > p0.

The paper prints eq. (13) with ``- f_c tanh(...)`` and without the small ``m zddot`` and
``f_v zdot`` terms; with friction opposing the motion (eq. 8, 9) the friction adds to the
weight the muscle must hold while it lifts (see ``docs/identification.md``).  ``zdot`` and
``zddot`` come from a Savitzky-Golay fit of the encoder signal.  Samples with ``p <= p0`` are
excluded (eq. 13 is undefined there) and counted; so are samples near standstill
(``|zdot| < 3 eps``, where the sign of the Coulomb friction is unknown).  A fifth-order
polynomial (eq. 14) is fitted over all loads by least squares weighted with ``p - p0`` (the
area's noise falls as ``1/(p - p0)``), i.e. the fit of the force balance itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pamgen.identify.fit import (
    FitStats,
    check_coverage,
    edge_mask,
    polyfit,
    require_shape,
    smooth,
)
from pamgen.identify.io import (
    IdentificationError,
    Table,
    check_range,
    check_sampling,
    constant_per_run,
    read_csv,
    runs,
    warn,
)
from pamgen.model.parameters import Gas, Load

COLUMNS = ("run", "t_s", "z_m", "p_Pa", "load_kg")
#: local fit length for zdot, zddot and the pressure, s
WINDOW_S = 0.3
#: cut from either end of every run (filter edges, valve opening), s
SKIP_S = 0.3
#: samples slower than this many eps are excluded (Coulomb friction's sign unknown)
STANDSTILL_EPS = 3.0
#: load coverage: at least this many distinct loads spanning at least this many kg
MIN_LOADS, MIN_LOAD_SPAN_KG = 3, 30.0
#: fewest usable samples over all loads (6 coefficients)
MIN_POINTS = 60
#: pressure-sensor offset at zero force beyond which the data are refused, Pa: 0.5 % of a
#: 10-bar sensor's full scale (a typical total error band); it biases every sample's area by
#: -offset / (p - p0), about 2 % at the median pressure of the paper's loads
OFFSET_MAX_PA = 5.0e3
#: offset beyond which a warning is given, Pa (0.1 % of 10 bar)
OFFSET_WARN_PA = 1.0e3
#: an offset counts only when it exceeds this many standard errors
OFFSET_SIGNIFICANCE = 4.0
#: position bins of the zero-force regression; fewest bins with two or more loads
OFFSET_BINS, OFFSET_MIN_BINS = 20, 5


@dataclass(frozen=True)
class AreaFit:
    """Result of the piston-area identification.

    Attributes
    ----------
    coeffs : tuple of float
        ``c_0 .. c_5`` of ``A(z) = sum c_i z^i`` (eq. 14).
    stats : FitStats
        Residuals of A, m^2 (weighted R^2).
    loads_kg : tuple of float
        Distinct loads.
    n_used, n_below_p0, n_standstill : int
        Samples used, excluded for ``p <= p0``, excluded near standstill.
    z_m, A_m2, load_kg, zdot_m_per_s : numpy.ndarray
        The per-sample areas of eq. (13) used in the fit (for plots).
    source : Path
        The file.
    notes : list of str
        Warnings issued.
    offset_Pa, offset_se_Pa : float or None
        Pressure at zero force (the sensor offset, :func:`pressure_offset`) and its standard
        error, Pa; None when the data do not allow the estimate.
    """

    coeffs: tuple[float, ...]
    stats: FitStats
    loads_kg: tuple[float, ...]
    n_used: int
    n_below_p0: int
    n_standstill: int
    z_m: np.ndarray
    A_m2: np.ndarray
    load_kg: np.ndarray
    zdot_m_per_s: np.ndarray
    source: Path
    notes: list[str] = field(default_factory=list)
    offset_Pa: float | None = None
    offset_se_Pa: float | None = None


def pressure_offset(
    z: np.ndarray, force: np.ndarray, dp: np.ndarray, loads: np.ndarray
) -> tuple[float, float] | None:
    """Pressure reading at zero force: the intercept of ``p - p0`` regressed on the load force.

    With F = (p - p0) A(z) (eq. 12), at one position ``p - p0 = F / A(z)``: proportional to
    the force held, through zero.  A sensor that reads ``delta`` too high gives
    ``p - p0 = delta + F / A(z)``, relative (gauge) pressures give ``delta = -p0``.  In each of
    :data:`OFFSET_BINS` position bins (quantiles of z) ``p - p0`` is regressed on F across the
    loads, with a slope quadratic in z inside the bin (A changes across it); the intercepts of
    the bins are averaged with their inverse variances.  The standard error comes from the
    scatter between the bins.

    Parameters
    ----------
    z, force, dp, loads : numpy.ndarray
        Position (m), force held ``m (g + zddot) + friction`` (N), smoothed ``p - p0`` (Pa) and
        load (kg) of every moving sample, whatever its pressure.

    Returns
    -------
    tuple of float or None
        ``(delta, standard error)`` in Pa, or None with fewer than :data:`OFFSET_MIN_BINS` bins
        holding two or more loads.
    """
    if z.size < 10 * OFFSET_BINS:
        return None
    edges = np.quantile(z, np.linspace(0.0, 1.0, OFFSET_BINS + 1))
    est, var = [], []
    for k in range(OFFSET_BINS):
        sel = (z >= edges[k]) & (z <= edges[k + 1])
        if sel.sum() < 10 or np.unique(np.round(loads[sel], 6)).size < 2:
            continue
        dz = z[sel] - 0.5 * (edges[k] + edges[k + 1])
        f = force[sel]
        x = np.column_stack([np.ones_like(f), f, f * dz, f * dz * dz])
        sol, *_ = np.linalg.lstsq(x, dp[sel], rcond=None)
        r = dp[sel] - x @ sol
        s2 = float(r @ r) / max(1, sel.sum() - 4)
        try:
            v = float(np.linalg.inv(x.T @ x)[0, 0]) * s2
        except np.linalg.LinAlgError:
            continue
        if np.isfinite(v) and v > 0:
            est.append(float(sol[0]))
            var.append(v)
    if len(est) < OFFSET_MIN_BINS:
        return None
    e, w = np.array(est), 1.0 / np.array(var)
    delta = float(np.sum(e * w) / np.sum(w))
    se = float(max(np.std(e, ddof=1) / np.sqrt(e.size), np.sqrt(1.0 / np.sum(w))))
    return delta, se


def check_offset(source: Path, est: tuple[float, float] | None, p0: float, dp_typ: float) -> str:
    """Refuse relative pressures and a visible sensor offset; return a warning text or "".

    Parameters
    ----------
    source : Path
        The file (named in the error).
    est : tuple of float or None
        :func:`pressure_offset`.
    p0 : float
        Ambient pressure, Pa.
    dp_typ : float
        Median ``p - p0`` of the data, Pa (for the area bias in the message).

    Returns
    -------
    str
        A warning text for a small but significant offset, else "".

    Raises
    ------
    IdentificationError
        Relative (gauge) pressures, or an offset beyond :data:`OFFSET_MAX_PA`.
    """
    if est is None:
        return ""
    delta, se = est
    if abs(delta) <= OFFSET_SIGNIFICANCE * se:
        return ""
    told = f"at zero force the pressure reads {delta / 1e3:+.2f} +- {se / 1e3:.2f} kPa above p0"
    if delta < -0.5 * p0:
        raise IdentificationError(
            source,
            f"pressures look relative (gauge), not absolute: {told}, i.e. about -p0 = "
            f"{-p0 / 1e3:.1f} kPa. p_Pa must be absolute: add the ambient pressure",
        )
    bias = abs(delta) / max(dp_typ, 1.0) * 100.0
    what = (
        f"a pressure-sensor offset: {told} (the force balance F = (p - p0) A(z) passes "
        f"through zero); it biases A(z) by about {bias:.1f} % at the median pressure"
    )
    if abs(delta) > OFFSET_MAX_PA:
        raise IdentificationError(
            source,
            f"{what}, beyond the {OFFSET_MAX_PA / 1e3:g} kPa accepted: zero the sensor "
            "(or subtract the offset) and export again",
        )
    if abs(delta) > OFFSET_WARN_PA:
        return f"{what}; accepted (at most {OFFSET_MAX_PA / 1e3:g} kPa)"
    return ""


def read_area(path: str | Path, window_s: float = WINDOW_S) -> Table:
    """Read and sanity-check ``area.csv`` (and ``friction.csv``, the same columns).

    Parameters
    ----------
    path : str or Path
        The file.
    window_s : float
        The smoothing window its experiment uses, s (the sampling must resolve it).

    Returns
    -------
    Table
        Its columns.
    """
    tab = read_csv(path, COLUMNS, MIN_POINTS)
    check_range(tab, "z_m", -0.05, 1.0, "positions must be in metres")
    check_range(
        tab, "p_Pa", 1.0e4, 2.0e6, "pressures must be absolute, in Pa (not bar, not relative)"
    )
    check_range(tab, "load_kg", 0.1, 1000.0, "loads are the total moving mass in kg")
    check_sampling(tab, window_s)
    return tab


def identify_area(
    tab: Table, gas: Gas, load: Load, friction: tuple[float, float], z_range: tuple[float, float]
) -> AreaFit:
    """Fit A(z) (eq. 14) to the per-sample areas of eq. (13) over all loads.

    Parameters
    ----------
    tab : Table
        ``area.csv`` (see :func:`read_area`).
    gas : Gas
        Gives the ambient pressure p0.
    load : Load
        Gives g and the tanh velocity scale eps.
    friction : tuple of float
        ``(f_c, f_v)`` used in eq. (13), N and N s/m.
    z_range : tuple of float
        Operating range: covered by the data, A positive and decreasing on it.

    Returns
    -------
    AreaFit
        Coefficients, residuals, exclusion counts, data.

    Raises
    ------
    IdentificationError
        Too few points, too little load or position coverage, a fit not positive/decreasing.
    """
    p0, g, eps = gas.ambient_pressure_Pa, load.gravity_m_per_s2, load.friction_tanh_velocity_m_per_s
    fc, fv = friction
    segments = runs(tab)  # may split runs at dropped rows (a note)
    notes = list(tab.notes)
    zs, As, ms, vs, dps = [], [], [], [], []
    moving: list[list[np.ndarray]] = [[], [], [], []]  # z, force, p - p0, load: all pressures
    n_low = n_slow = 0
    dirs: set[int] = set()
    for ix in segments:
        m = constant_per_run(tab, ix, "load_kg")
        t, z, p = tab["t_s"][ix], tab["z_m"][ix], tab["p_Pa"][ix]
        try:
            z_s, v, a = smooth(t, z, WINDOW_S)
            p_s, _, _ = smooth(t, p, WINDOW_S)
        except ValueError as exc:
            if ix[0] in tab.fragments:  # a piece of a run split at a dropped row: too short
                notes.append(warn(tab.path, f"{exc}: a piece of run {tab['run'][ix[0]]:g} skipped"))
                continue
            raise IdentificationError(tab.path, f"run {tab['run'][ix[0]]:g}: {exc}") from None
        keep = edge_mask(t.size, t, SKIP_S, SKIP_S)
        f_hold = m * (g + a) + fc * np.tanh(v / eps) + fv * v
        go = keep & (np.abs(v) >= STANDSTILL_EPS * eps)
        for lst, arr in zip(moving, (z_s, f_hold, p_s - p0, np.full(t.size, m)), strict=True):
            lst.append(arr[go])
        low = keep & (p <= p0)
        slow = keep & ~low & (np.abs(v) < STANDSTILL_EPS * eps)
        n_low += int(low.sum())
        n_slow += int(slow.sum())
        keep &= ~low & ~slow
        dirs |= set(np.sign(v[keep]).astype(int).tolist())
        zs.append(z_s[keep])
        As.append(f_hold[keep] / (p_s[keep] - p0))
        ms.append(np.full(int(keep.sum()), m))
        vs.append(v[keep])
        dps.append(p_s[keep] - p0)
    if not zs:
        raise IdentificationError(tab.path, "too few points: no run long enough to smooth")
    mz, mf, mdp, mload = (np.concatenate(x) for x in moving)
    offset = pressure_offset(mz, mf, mdp, mload)
    note = check_offset(tab.path, offset, p0, float(np.median(mdp)) if mdp.size else 1.0)
    if note:
        notes.append(warn(tab.path, note))
    z, A, mm, v, dp = (np.concatenate(x) for x in (zs, As, ms, vs, dps))
    if n_low:
        notes.append(
            warn(tab.path, f"{n_low} sample(s) with p <= p0 excluded (eq. 13 needs p > p0)")
        )
    if z.size < MIN_POINTS:
        raise IdentificationError(
            tab.path,
            f"too few points: {z.size} usable sample(s) after "
            f"exclusions, at least {MIN_POINTS} needed",
        )
    loads = tuple(float(x) for x in np.unique(np.round(mm, 6)))
    if len(loads) < MIN_LOADS or loads[-1] - loads[0] < MIN_LOAD_SPAN_KG:
        raise IdentificationError(
            tab.path,
            f"too little load coverage: loads {', '.join(f'{x:g}' for x in loads)} kg; "
            f"at least {MIN_LOADS} distinct loads spanning {MIN_LOAD_SPAN_KG:g} kg are "
            "needed (the paper uses 30 to 120 kg)",
        )
    if dirs != {-1, 1}:
        notes.append(
            warn(
                tab.path,
                "ramps in one direction only: an error in f_c biases A(z) "
                "by f_c/(p - p0); ramp up and down",
            )
        )
    check_coverage(tab.path, z, z_range, "A(z)")
    w = dp / np.median(dp)  # 1/sigma of each sample's area, up to a constant
    coeffs, stats = polyfit(z, A, 5, w)
    require_shape(tab.path, "A(z)", coeffs, *z_range, positive=True, slope=-1)
    return AreaFit(
        coeffs,
        stats,
        loads,
        int(z.size),
        n_low,
        n_slow,
        z,
        A,
        mm,
        v,
        tab.path,
        notes,
        None if offset is None else offset[0],
        None if offset is None else offset[1],
    )
