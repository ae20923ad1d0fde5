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
    """One physical rule: blamed key, rule text, severity and the check itself."""

    key: str
    text: str
    severity: str
    check: Callable[[Any], str | None]


RULES: list[Rule] = []


def _rule(key: str, text: str, severity: str = ERROR) -> Callable[[Callable], Callable]:
    def register(fn: Callable[[Any], str | None]) -> Callable[[Any], str | None]:
        RULES.append(Rule(key, text, severity, fn))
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
    c = np.trim_zeros(np.asarray(coeffs, float), "b")
    cand = [np.linspace(lo, hi, _GRID_POINTS)]
    if c.size > 2:
        roots = npoly.polyroots(npoly.polyder(c))
        real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots.real))].real
        cand.append(real[(real >= lo) & (real <= hi)])
    z = np.concatenate(cand)
    with np.errstate(all="ignore"):
        v = npoly.polyval(z, c) if c.size else np.zeros_like(z)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return float(v[i]), float(z[i]), float(v[j]), float(z[j])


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


def _sign_rule(key: str, text: str, test: Callable[[float], bool]) -> None:
    sec, name = key.split(".")

    def check(p: Any) -> str | None:
        x = getattr(getattr(p, sec), name)
        return None if test(x) else f"got {_fmt(x)}"

    RULES.append(Rule(key, text, ERROR, check))
