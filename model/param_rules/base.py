"""Building blocks of the physical rules: :class:`Rule`, the registry :data:`RULES`, helpers.

A section module (:mod:`pamgen.model.param_rules.gas` ...) registers its rules with :func:`_rule`,
:func:`_range_rule` or :func:`_sign_rule` when imported; :mod:`pamgen.model.param_rules` imports the
sections in a fixed order, which is the order of :data:`RULES`.  A check raises
:class:`_UnavailableError` when it needs a value that failed the structural checks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial import polynomial as npoly

#: uniform grid points added to the exact critical points when polynomials are checked
_GRID_POINTS = 401

ERROR, WARNING = "error", "warning"


class _UnavailableError(Exception):
    """A rule needs a value that failed the structural checks: skip the rule."""


@dataclass(frozen=True)
class Rule:
    """One physical rule: blamed key, rule text, severity and the check itself.

    A ``secondary`` rule is reported only when no other error names the same key (the
    single-precision rule says nothing new about a value that is already out of range).  A
    ``derived`` rule (feasibility over the operating range, the sampled loop) combines many
    values: it runs only on a set that breaks no other rule, so that it never reasons about a
    value that is already wrong.
    """

    key: str
    text: str
    severity: str
    check: Callable[[Any], str | None]
    secondary: bool = False
    derived: bool = False


RULES: list[Rule] = []


def _rule(
    key: str, text: str, severity: str = ERROR, derived: bool = False
) -> Callable[[Callable], Callable]:
    def register(fn: Callable[[Any], str | None]) -> Callable[[Any], str | None]:
        RULES.append(Rule(key, text, severity, fn, derived=derived))
        return fn

    return register


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _operating_range(p: Any) -> tuple[float, float]:
    """[z_min, z_max] if it is a valid range (else the polynomial rules are skipped)."""
    lo, hi = p.controller.z_min_m, p.controller.z_max_m
    if not 0 <= lo < hi:
        raise _UnavailableError("controller.z_min_m/z_max_m")
    return lo, hi


def _extrema(coeffs: tuple[float, ...], lo: float, hi: float) -> tuple[float, float, float, float]:
    """Exact (min, argmin, max, argmax) of sum c_i z^i on [lo, hi].

    The candidates are the ends, the real roots of the derivative inside the interval and a
    uniform grid (which guards against an inaccurate root of an ill-conditioned polynomial).
    """
    c = _significant(np.asarray(coeffs, float), max(abs(lo), abs(hi)))
    cand = [np.linspace(lo, hi, _GRID_POINTS)]
    if c.size > 2:
        try:
            with np.errstate(all="ignore"):
                roots = npoly.polyroots(npoly.polyder(c))
        except (np.linalg.LinAlgError, ValueError):
            roots = np.zeros(0, complex)  # no usable roots: the grid alone decides
        roots = roots[np.isfinite(roots)]
        real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots.real))].real
        cand.append(real[(real >= lo) & (real <= hi)])
    z = np.concatenate(cand)
    with np.errstate(all="ignore"):
        v = npoly.polyval(z, c) if c.size else np.zeros_like(z)
    if not np.all(np.isfinite(v)):  # overflow: report the first non-finite value
        i = j = int(np.argmax(~np.isfinite(v)))
        return float(v[i]), float(z[i]), float(v[j]), float(z[j])
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return float(v[i]), float(z[i]), float(v[j]), float(z[j])


def _significant(c: np.ndarray, zmax: float) -> np.ndarray:
    """Coefficients without trailing (highest-order) terms negligible on ``|z| <= zmax``.

    A term below 1e-17 of the largest one is below double resolution of the polynomial's
    values; dropping it keeps the companion matrix of the root search finite (a leading
    coefficient of 5e-324 would make it overflow).
    """
    c = np.trim_zeros(c, "b")
    if not np.all(np.isfinite(c)) or c.size == 0:
        return c
    with np.errstate(all="ignore"):
        scale = np.abs(c) * np.maximum(zmax, 1.0) ** np.arange(c.size)
    big = float(np.max(scale))
    if not np.isfinite(big) or big == 0.0:
        return c
    keep = np.flatnonzero(scale >= 1e-17 * big)
    return c[: int(keep[-1]) + 1]


def _range_rule(
    key: str,
    lo: float,
    hi: float,
    unit: str,
    why: str,
    lo_open: bool = False,
    severity: str = ERROR,
) -> None:
    sec, name = key.split(".")
    left = "(" if lo_open else "["
    unit = "" if unit == "1" else f" {unit}"
    verb = "must" if severity == ERROR else "should"
    text = f"{verb} lie in {left}{lo:.6g}, {hi:.4g}]{unit}: {why}"

    def check(p: Any) -> str | None:
        x = getattr(getattr(p, sec), name)
        ok = (lo < x if lo_open else lo <= x) and x <= hi
        return None if ok else f"got {_fmt(x)}"

    RULES.append(Rule(key, text, severity, check))


def _magnitude_rule(
    key: str,
    lo: float,
    hi: float,
    unit: str,
    why: str,
    applies: Callable[[float], bool] = lambda x: x > 0,
    absolute: bool = False,
) -> None:
    """Plausible magnitude of a value whose sign another rule checks.

    The rule is skipped when ``applies(x)`` is false (the sign rule reports that value), so a
    wrong sign gives one message, not two.  With ``absolute`` the bounds apply to ``|x|``.
    """
    sec, name = key.split(".")
    unit = "" if unit == "1" else f" {unit}"
    what = "|x|" if absolute else "x"
    text = f"must be plausible, {lo:.6g} <= {what} <= {hi:.6g}{unit}: {why}"

    def check(p: Any) -> str | None:
        x = getattr(getattr(p, sec), name)
        vals = x if isinstance(x, tuple) else (x,)
        bad = [
            (i, v)
            for i, v in enumerate(vals)
            if applies(v) and not lo <= (abs(v) if absolute else v) <= hi
        ]
        if not bad:
            return None
        if not isinstance(x, tuple):
            return f"got {_fmt(x)}"
        return "got " + ", ".join(f"[{i}] = {_fmt(v)}" for i, v in bad)

    RULES.append(Rule(key, text, ERROR, check))


def _sign_rule(key: str, text: str, test: Callable[[float], bool]) -> None:
    sec, name = key.split(".")

    def check(p: Any) -> str | None:
        x = getattr(getattr(p, sec), name)
        return None if test(x) else f"got {_fmt(x)}"

    RULES.append(Rule(key, text, ERROR, check))
