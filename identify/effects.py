"""The force balance of the slow ramps with the effects a real rig has (issue 16).

The paper's eq. (13) takes every sample's force balance as ``(p - p0) A(z) = m (g + zddot) +
F_f``.  A real rig adds, visibly in the data:

* a **pressure-sensor offset** ``delta``: the reading is ``p + delta``;
* **muscle-force hysteresis**: the muscle delivers ``F_m (1 - alpha s)``, ``s = +1`` while it
  contracts (the trolley rises), ``-1`` while it extends (Dahl's model after a reversal, the
  independent plant's :mod:`pamgen.sim.rig.physics`): a share ``alpha`` of the force is lost
  lifting and gained lowering.

So every moving sample of the ramps obeys

    (P - delta) A(z) (1 - alpha s) = m (g + zddot) + f_c tanh(zdot / eps) + f_v zdot,

with ``P`` the measured ``p - p0``.  At one position and direction ``P`` is linear in the force
held with the intercept ``delta`` (so loads separate the offset from A); the up/down gap of
the force is ``2 f_c + 2 alpha m g`` (so two or more loads separate hysteresis from Coulomb
friction: the gap's slope over the load is ``alpha``, its intercept ``f_c``).
:func:`fit_force_balance` fits ``A(z)`` (eq. 14, fifth order), ``delta``, ``alpha`` and
``f_c`` together by nonlinear least squares in force units, ``f_v`` given (the ramps are too
slow to show it; it comes from the friction moves).  The start is the linear fit with
``delta = alpha = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial
from scipy.optimize import least_squares

from pamgen.identify.adequacy import noise_level, smoothing_gains
from pamgen.identify.fit import REVERSAL_TRAVEL_M, edge_mask, since_reversal, smooth
from pamgen.identify.io import (
    IdentificationError,
    Table,
    constant_per_run,
    runs,
    sample_period,
    warn,
)

#: local fit length for zdot, zddot and the pressure, s (as in :mod:`.area`)
WINDOW_S = 0.3
#: cut from either end of every run, s
SKIP_S = 0.3
#: samples slower than this many eps are excluded (friction's and hysteresis' sign unknown)
STANDSTILL_EPS = 3.0
#: fewest loads for the offset and the hysteresis to be separated
MIN_LOADS_EFFECTS = 2


@dataclass(frozen=True)
class RampSamples:
    """Moving samples of the slow ramps.

    Attributes
    ----------
    z, P, m, a, v : numpy.ndarray
        Smoothed position (m), measured ``p - p0`` (Pa, smoothed), load (kg), zddot (m/s^2),
        zdot (m/s).
    run : numpy.ndarray
        Run number of every sample.
    sigma_p_Pa, sigma_z_m : float
        Noise of the raw pressure and position readings, estimated from the data
        (:func:`pamgen.identify.adequacy.noise_level`).
    gain_p, gain_a : float
        Factors from raw noise to the noise of the smoothed pressure and acceleration
        (:func:`pamgen.identify.adequacy.smoothing_gains`).
    n_standstill, n_low : int
        Samples excluded near standstill and with ``p <= p0``.
    sample_period_s : float
        Sample period of ``area.csv`` (:func:`pamgen.identify.io.sample_period`), s.
    """

    z: np.ndarray
    P: np.ndarray
    m: np.ndarray
    a: np.ndarray
    v: np.ndarray
    run: np.ndarray
    sigma_p_Pa: float
    sigma_z_m: float
    gain_p: float
    gain_a: float
    n_standstill: int
    n_low: int
    sample_period_s: float = 0.0

    @property
    def s(self) -> np.ndarray:
        """Direction of motion, +1 up (contracting), -1 down."""
        return np.sign(self.v)


def ramp_samples(tab: Table, p0: float, eps: float) -> RampSamples:
    """Smooth every run of ``area.csv`` and keep the moving samples.

    Parameters
    ----------
    tab : Table
        ``area.csv``.
    p0 : float
        Ambient pressure, Pa.
    eps : float
        tanh velocity scale of the friction, m/s.

    Returns
    -------
    RampSamples
        The samples and the data's noise level.
    """
    out: list[list[np.ndarray]] = [[], [], [], [], [], []]
    sig_p, sig_z = [], []
    n_slow = n_low = 0
    dt = sample_period(tab)
    for ix in runs(tab):
        m = constant_per_run(tab, ix, "load_kg")
        t, z, p = tab["t_s"][ix], tab["z_m"][ix], tab["p_Pa"][ix]
        try:
            z_s, v, a = smooth(t, z, WINDOW_S)
            p_s, _, _ = smooth(t, p, WINDOW_S)
        except ValueError as exc:
            if ix[0] in getattr(tab, "fragments", ()):  # a piece of a run split at a gap
                warn(tab.path, f"{exc}: a piece of run {tab['run'][ix[0]]:g} skipped")
                continue
            raise IdentificationError(tab.path, f"run {tab['run'][ix[0]]:g}: {exc}") from None
        sig_p.append(noise_level(p))
        sig_z.append(noise_level(z))
        keep = edge_mask(t.size, t, SKIP_S, SKIP_S) & (since_reversal(z_s, v) >= REVERSAL_TRAVEL_M)
        low = keep & (p_s <= p0)
        slow = keep & ~low & (np.abs(v) < STANDSTILL_EPS * eps)
        n_low += int(low.sum())
        n_slow += int(slow.sum())
        keep &= ~low & ~slow
        for lst, arr in zip(
            out, (z_s, p_s - p0, np.full(t.size, m), a, v, tab["run"][ix]), strict=True
        ):
            lst.append(arr[keep])
    if not out[0]:
        raise IdentificationError(tab.path, "too few points: no run long enough to smooth")
    z, P, mm, a, v, rr = (np.concatenate(x) for x in out)
    gp, ga = smoothing_gains(WINDOW_S, dt)
    return RampSamples(
        z,
        P,
        mm,
        a,
        v,
        rr,
        float(np.median(sig_p)),
        float(np.median(sig_z)),
        gp,
        ga,
        n_slow,
        n_low,
        dt,
    )


@dataclass(frozen=True)
class ForceBalanceFit:
    """A(z) with the offset, hysteresis and Coulomb friction of the ramps.

    Attributes
    ----------
    coeffs : tuple of float
        ``c_0 .. c_5`` of A(z), raw z.
    offset_Pa, hysteresis, coulomb_N : float
        ``delta``, ``alpha``, ``f_c`` (0 where not estimated).
    stderr : dict of str to float
        Standard errors (``offset_Pa``, ``hysteresis``, ``coulomb_N``), corrected for the
        correlation of neighbouring smoothed samples.
    estimated : tuple of str
        Which of ``"offset"``, ``"hysteresis"``, ``"coulomb"`` were estimated.
    residual_N : numpy.ndarray
        Force residual of every sample, N.
    held_N : numpy.ndarray
        The force each sample holds, ``m (g + zddot) + F_f``, N.
    area_rel_stderr : float
        Largest relative standard error of A(z) over the samples' range, 1 (corrected for
        the correlation like ``stderr``).
    """

    coeffs: tuple[float, ...]
    offset_Pa: float
    hysteresis: float
    coulomb_N: float
    stderr: dict[str, float]
    estimated: tuple[str, ...]
    residual_N: np.ndarray
    held_N: np.ndarray
    area_rel_stderr: float = 0.0

    def area_samples(self, smp: RampSamples) -> np.ndarray:
        """Every sample's area ``F_held / ((P - delta)(1 - alpha s))`` (eq. 13 corrected), m^2."""
        return self.held_N / ((smp.P - self.offset_Pa) * (1.0 - self.hysteresis * smp.s))


def fit_force_balance(
    smp: RampSamples,
    g: float,
    eps: float,
    fv: float,
    fc0: float,
    estimate: tuple[str, ...] = ("offset", "hysteresis", "coulomb"),
    corr_samples: float = 1.0,
) -> ForceBalanceFit:
    """Fit A(z), the offset, the hysteresis and f_c to the ramps' force balance.

    Parameters
    ----------
    smp : RampSamples
        The moving samples.
    g, eps : float
        Gravity (m/s^2) and the tanh velocity scale (m/s).
    fv : float
        Viscous friction, N s/m (held).
    fc0 : float
        Coulomb friction used when ``"coulomb"`` is not estimated, N.
    estimate : tuple of str
        Effects to estimate; the others are held at 0 (``f_c`` at ``fc0``).
    corr_samples : float
        Samples per independent error (the smoothing window): scales the standard errors.

    Returns
    -------
    ForceBalanceFit
        The fit.
    """
    zc, zh = 0.5 * (smp.z.max() + smp.z.min()), 0.5 * (smp.z.max() - smp.z.min())
    zeta = (smp.z - zc) / zh
    V = np.vander(zeta, 6, increasing=True)
    s, P = smp.s, smp.P
    th = np.tanh(smp.v / eps)
    weight = smp.m * (g + smp.a) + fv * smp.v
    names = [e for e in ("offset", "hysteresis", "coulomb") if e in estimate]
    # linear start: delta = alpha = 0
    cols = [P[:, None] * V] + ([-th[:, None]] if "coulomb" in names else [])
    rhs = weight + (0.0 if "coulomb" in names else fc0 * th)
    x0, *_ = np.linalg.lstsq(np.hstack(cols), rhs, rcond=None)
    start = {"offset": 0.0, "hysteresis": 0.0, "coulomb": x0[6] if "coulomb" in names else 0.0}
    theta0 = np.concatenate([x0[:6], [start[n] for n in names]])
    typical = {"offset": 1e3, "hysteresis": 1e-2, "coulomb": 10.0}
    scale = np.array([*(np.abs(x0[:6]).max() * np.ones(6)), *[typical[n] for n in names]])

    def unpack(x: np.ndarray) -> tuple[np.ndarray, float, float, float]:
        th_ = x * scale
        e = dict(zip(names, th_[6:], strict=True))
        return th_[:6], e.get("offset", 0.0), e.get("hysteresis", 0.0), e.get("coulomb", fc0)

    def resid(x: np.ndarray) -> np.ndarray:
        c, d, al, fc = unpack(x)
        return (P - d) * (V @ c) * (1.0 - al * s) - weight - fc * th

    def jac(x: np.ndarray) -> np.ndarray:
        c, d, al, _ = unpack(x)
        A = V @ c
        j = [((P - d) * (1.0 - al * s))[:, None] * V]
        for n in names:
            j.append(
                {
                    "offset": -A * (1.0 - al * s),
                    "hysteresis": -(P - d) * A * s,
                    "coulomb": -th,
                }[n][:, None]
            )
        return np.hstack(j) * scale

    sol = least_squares(resid, theta0 / scale, jac=jac, method="lm", x_scale="jac")
    c, d, al, fc = unpack(sol.x)
    r = sol.fun
    dof = max(1, r.size - sol.x.size)
    cov = np.linalg.pinv(sol.jac.T @ sol.jac) * float(r @ r) / dof * corr_samples
    se_all = np.sqrt(np.abs(np.diag(cov))) * scale
    key = {"offset": "offset_Pa", "hysteresis": "hysteresis", "coulomb": "coulomb_N"}
    se = {key[n]: float(se_all[6 + i]) for i, n in enumerate(names)}
    grid = np.vander(np.linspace(-1.0, 1.0, 41), 6, increasing=True)
    c_cov = cov[:6, :6] * np.outer(scale[:6], scale[:6])
    a_grid = grid @ c
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.sqrt(np.abs(np.einsum("ij,jk,ik->i", grid, c_cov, grid))) / np.abs(a_grid)
    area_rel = float(np.max(rel)) if np.all(np.isfinite(rel)) else float("inf")
    raw = Polynomial(c, domain=[zc - zh, zc + zh], window=[-1, 1]).convert().coef
    coeffs = np.zeros(6)
    coeffs[: raw.size] = raw
    return ForceBalanceFit(
        tuple(float(x) for x in coeffs),
        float(d),
        float(al),
        float(fc),
        se,
        tuple(names),
        r,
        weight + fc * th,
        area_rel,
    )
