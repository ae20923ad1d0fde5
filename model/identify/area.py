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

from pamgen.model.identify.fit import (
    FitStats,
    check_coverage,
    edge_mask,
    polyfit,
    require_shape,
    smooth,
)
from pamgen.model.identify.io import (
    IdentificationError,
    Table,
    check_range,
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


def read_area(path: str | Path) -> Table:
    """Read and sanity-check ``area.csv``.

    Parameters
    ----------
    path : str or Path
        The file.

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
    notes = list(tab.notes)
    zs, As, ms, vs, dps = [], [], [], [], []
    n_low = n_slow = 0
    dirs: set[int] = set()
    for ix in runs(tab):
        m = constant_per_run(tab, ix, "load_kg")
        t, z, p = tab["t_s"][ix], tab["z_m"][ix], tab["p_Pa"][ix]
        try:
            z_s, v, a = smooth(t, z, WINDOW_S)
            p_s, _, _ = smooth(t, p, WINDOW_S)
        except ValueError as exc:
            raise IdentificationError(tab.path, f"run {tab['run'][ix[0]]:g}: {exc}") from None
        keep = edge_mask(t.size, t, SKIP_S, SKIP_S)
        low = keep & (p <= p0)
        slow = keep & ~low & (np.abs(v) < STANDSTILL_EPS * eps)
        n_low += int(low.sum())
        n_slow += int(slow.sum())
        keep &= ~low & ~slow
        dirs |= set(np.sign(v[keep]).astype(int).tolist())
        f_hold = m * (g + a) + fc * np.tanh(v / eps) + fv * v
        zs.append(z_s[keep])
        As.append(f_hold[keep] / (p_s[keep] - p0))
        ms.append(np.full(int(keep.sum()), m))
        vs.append(v[keep])
        dps.append(p_s[keep] - p0)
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
    return AreaFit(coeffs, stats, loads, int(z.size), n_low, n_slow, z, A, mm, v, tab.path, notes)
