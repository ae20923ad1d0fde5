"""Held-out validation of an identification: fit on some experiments, predict the others.

A fit that reproduces its own data may still be wrong (an effect absorbed into the wrong
parameter fits the data it was fitted to).  Predicting data the fit has not seen tests it:

* **ramps at an unseen load**: the force balance (A(z), offset, hysteresis, f_c) is refitted
  without two loads (the second lowest and second highest: interpolation, not extrapolation)
  and predicts their force balance; the prediction's bias in position bins, relative to the
  force held, must stay within :data:`AREA_BIAS_MAX` (the A(z) aim) and its RMS within
  :data:`SIZE_RATIO_MAX` times the noise the data show;
* **valve at unseen voltages**: the chosen flow law is refitted without one filling and one
  emptying voltage and predicts their flows; each run's mean flow within
  :data:`VALVE_MEAN_MAX`;
* **friction at an unseen load** (``friction.csv`` with two or more loads): f_c and f_v
  fitted to each load alone; the f_c of every load within :data:`FRICTION_FC_MAX` of the
  others' (hysteresis mistaken for friction grows with the load).

:func:`holdout` returns one :class:`HoldoutResult` per test; ``pamgen reidentify`` fails
beyond the bounds.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import polynomial as npoly
from scipy.optimize import least_squares

from pamgen.identify.adequacy import SIZE_RATIO_MAX, size_floor, window_samples
from pamgen.identify.area import WINDOW_S
from pamgen.identify.effects import RampSamples, fit_force_balance
from pamgen.identify.friction import identify_friction, read_friction
from pamgen.identify.io import IdentificationError, Table
from pamgen.identify.pipeline import Identification
from pamgen.identify.valve import ValveRun, flow_model, leak_flow
from pamgen.identify.valve_shape import fit_iso, iso_flow, iso_leak_flow

#: bias of the predicted force balance at an unseen load (position bins), share of the force
AREA_BIAS_MAX = 5.0e-3
#: error of a held-out valve run's mean flow, share
VALVE_MEAN_MAX = 0.03
#: spread of f_c between loads: share of the mean and at least this many newtons
FRICTION_FC_MAX, FRICTION_FC_MIN_N = 0.10, 1.0
#: position bins of the area prediction
BINS = 10


@dataclass(frozen=True)
class HoldoutResult:
    """One held-out prediction.

    Attributes
    ----------
    name : str
        ``"area"``, ``"valve"`` or ``"friction"``.
    held_out : str
        What was held out (loads, voltages).
    error : float
        The figure compared with the bound.
    bound : float
        Its limit.
    ok : bool
        Within the bound.
    detail : str
        The prediction errors in words.
    values : dict of str to float
        The figures of ``detail`` (area: ``rms_over_noise``; valve: ``error_<i>`` per run held
        out; friction: ``coulomb_<i>_N`` per load).
    """

    name: str
    held_out: str
    error: float
    bound: float
    ok: bool
    detail: str
    values: dict[str, float] = field(default_factory=dict)


def _subset(smp: RampSamples, sel: np.ndarray) -> RampSamples:
    arrays = {f: getattr(smp, f)[sel] for f in ("z", "P", "m", "a", "v", "run")}
    return dataclasses.replace(smp, **arrays)


def area_holdout(ident: Identification) -> HoldoutResult | None:
    """Ramps at two unseen loads predicted by the fit of the others (None: < 4 loads)."""
    smp, e = ident.samples, ident.effects
    if smp is None or e is None:
        return None
    loads = np.unique(np.round(smp.m, 6))
    if loads.size < 4:
        return None
    held = loads[[1, -2]]
    test = np.isin(np.round(smp.m, 6), held)
    p = ident.params
    g, eps = p.load.gravity_m_per_s2, p.load.friction_tanh_velocity_m_per_s
    fv = p.load.viscous_friction_Ns_per_m
    n_w = window_samples(WINDOW_S, smp.sample_period_s)
    fit = fit_force_balance(_subset(smp, ~test), g, eps, fv, e.coulomb_N, e.estimated, n_w)
    s = _subset(smp, test)
    A = npoly.polyval(s.z, fit.coeffs)
    force = s.m * (g + s.a) + fit.coulomb_N * np.tanh(s.v / eps) + fv * s.v
    r = (s.P - fit.offset_Pa) * A * (1.0 - fit.hysteresis * s.s) - force
    rel = r / force
    edges = np.quantile(s.z, np.linspace(0.0, 1.0, BINS + 1))
    worst = 0.0
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        for d in (-1.0, 1.0):
            sel = (s.z >= lo) & (s.z <= hi) & (s.s == d)
            if sel.sum() >= 30:
                worst = max(worst, abs(float(np.mean(rel[sel]))))
    noise = float(
        np.sqrt(np.mean((A * s.sigma_p_Pa * s.gain_p) ** 2 + (s.m * s.sigma_z_m * s.gain_a) ** 2))
    )
    ref = max(noise, size_floor(AREA_BIAS_MAX, force))  # the size check's floor (adequacy)
    ratio = float(np.sqrt(np.mean(r**2))) / ref if ref > 0 else float("inf")
    ok = worst <= AREA_BIAS_MAX and ratio <= SIZE_RATIO_MAX
    return HoldoutResult(
        "area",
        f"ramps at {', '.join(f'{x:g}' for x in held)} kg",
        worst,
        AREA_BIAS_MAX,
        ok,
        f"force balance predicted with {100 * worst:.3f} % largest bias (position x direction "
        f"bins; bound {100 * AREA_BIAS_MAX:g} %), RMS {ratio:.2f}x the data's noise or its floor "
        f"(bound {SIZE_RATIO_MAX:g}x)",
        {"rms_over_noise": ratio},
    )


def _valve_predict(ident: Identification, train: list[ValveRun], test: list[ValveRun]) -> list:
    vv, gas = ident.valve, ident.base.gas

    def stack(rs: list[ValveRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            np.concatenate([r.p_Pa for r in rs]),
            np.concatenate([np.full(r.p_Pa.size, r.U_V) for r in rs]),
            np.concatenate([r.mdot_kg_per_s for r in rs]),
        )

    p, u, y = stack(train)
    a = vv.leak_area_m2  # a fitted leakage is the valve's, not the voltages': held
    if vv.flow == "iso6358":
        b = vv.iso.critical_ratio if vv.iso is not None else 0.3
        iso = fit_iso(gas, p, u, y - (iso_leak_flow(gas, p, a, b) if a else 0.0), vv.saint_venant)
        th = iso.theta()
        return [
            iso_flow(gas, r.p_Pa, np.full(r.p_Pa.size, r.U_V), th)
            + (iso_leak_flow(gas, r.p_Pa, a, th[1]) if a else 0.0)
            for r in test
        ]
    if a:
        y = y - leak_flow(gas, p, a)
    f = flow_model(gas, p.size)
    c0 = np.array(vv.saint_venant)
    scale = np.array([c0[0], 1.0, 1.0])
    ys = float(np.std(y))
    sol = least_squares(
        lambda x: (np.asarray(f(p[None, :], u[None, :], *(x * scale)), float).ravel() - y) / ys,
        c0 / scale,
        x_scale="jac",
    )
    c, u0, h = sol.x * scale
    out = []
    for r in test:
        fr = flow_model(gas, r.p_Pa.size)
        out.append(
            np.asarray(fr(r.p_Pa[None, :], r.U_V, c, u0, h), float).ravel()
            + (leak_flow(gas, r.p_Pa, a) if a else 0.0)
        )
    return out


def valve_holdout(ident: Identification) -> HoldoutResult | None:
    """One filling and one emptying voltage predicted by the fit of the others."""
    flowing = [r for r in ident.valve.runs if r.direction]
    test = []
    for d in (1, -1):
        rs = sorted((r for r in flowing if r.direction == d), key=lambda r: abs(r.U_V))
        if len(rs) < 3:  # two voltages must stay to separate the gain from the dead zone
            return None
        test.append(rs[len(rs) // 2])
    train = [r for r in flowing if r not in test]
    pred = _valve_predict(ident, train, test)
    errs = [
        abs(float(np.mean(yp)) / float(np.mean(r.mdot_kg_per_s)) - 1.0)
        for r, yp in zip(test, pred, strict=True)
    ]
    worst = max(errs)
    return HoldoutResult(
        "valve",
        f"set points {', '.join(f'{r.U_V:g}' for r in test)} V",
        worst,
        VALVE_MEAN_MAX,
        worst <= VALVE_MEAN_MAX,
        "mean flow predicted within "
        + ", ".join(f"{100 * e:.2f} %" for e in errs)
        + f" ({ident.valve.flow}; bound {100 * VALVE_MEAN_MAX:g} %)",
        {f"error_{i}": float(e) for i, e in enumerate(errs)},
    )


def _rows(tab: Table, sel: np.ndarray) -> Table:
    return Table(tab.path, {k: v[sel] for k, v in tab.columns.items()}, tab.line_numbers[sel])


def friction_holdout(ident: Identification) -> HoldoutResult | None:
    """f_c of each load of ``friction.csv`` alone (None: one load or no file)."""
    fr, e = ident.friction, ident.effects
    if fr is None or e is None or "coulomb" not in fr.identified:
        return None
    tab = read_friction(fr.source)
    loads = np.unique(np.round(tab["load_kg"], 6))
    if loads.size < 2:
        return None
    p = ident.params
    fcs = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for m in loads:
            try:
                f = identify_friction(
                    _rows(tab, np.round(tab["load_kg"], 6) == m),
                    p.muscle.area_coeffs,
                    p.gas,
                    p.load,
                    (p.load.coulomb_friction_N, p.load.viscous_friction_Ns_per_m),
                    e.offset_Pa,
                    e.hysteresis,
                )
            except IdentificationError:
                return None
            fcs.append(f.coulomb_N)
    spread = max(fcs) - min(fcs)
    bound = max(FRICTION_FC_MAX * float(np.mean(fcs)), FRICTION_FC_MIN_N)
    return HoldoutResult(
        "friction",
        "each of the loads " + ", ".join(f"{x:g}" for x in loads) + " kg alone",
        spread,
        bound,
        spread <= bound,
        "f_c per load "
        + ", ".join(f"{x:.3g} N" for x in fcs)
        + f": spread {spread:.3g} N (bound {bound:.3g} N)",
        {f"coulomb_{i}_N": float(x) for i, x in enumerate(fcs)},
    )


def holdout(ident: Identification) -> list[HoldoutResult]:
    """Every held-out test the data allow.

    Parameters
    ----------
    ident : Identification
        The identification (its fits and samples).

    Returns
    -------
    list of HoldoutResult
        Area, valve and friction predictions (those the data allow).
    """
    out = [area_holdout(ident), valve_holdout(ident), friction_holdout(ident)]
    return [r for r in out if r is not None]
