"""The stated margin bounds and the worst case over the operating points (light: no SciPy).

:data:`BOUNDS` are the bounds of an acceptable loop (docs/analysis.md); :func:`worst_case`
reduces the per-point margins of :mod:`pamgen.model.loop_margins` to the worst of each and
where, and :func:`within_bounds` states which bounds that worst case breaks.  Kept apart from
the analysis so that ``pamgen generate``'s margin gate reads a cached verdict without importing
SciPy (:mod:`pamgen.model.margin_gate`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the analysis (SciPy) is not imported to read a verdict
    from pamgen.model.loop_margins import OperatingResult

#: the stated bounds of an acceptable loop (docs/analysis.md): gain margin, phase margin
BOUNDS = {"gain_margin_dB": 6.0, "phase_margin_deg": 30.0}


def point_margins(r: OperatingResult) -> dict[str, Any]:
    """One analysed point as a flat dict: ``z_m``, ``zdot_m_per_s`` and the :class:`Margins`.

    A skipped point has ``skipped`` (its reason) instead of the margins.
    """
    base: dict[str, Any] = {"z_m": r.z_m, "zdot_m_per_s": r.zdot_m_per_s}
    if r.margins is None:
        return {**base, "skipped": r.skipped, **({"failed": True} if r.failed else {})}
    return {**base, **dataclasses.asdict(r.margins)}


def worst_case(points: list[dict[str, Any]]) -> dict[str, Any]:
    """The smallest of each margin over the analysed points and where (None: no such margin).

    Parameters
    ----------
    points : list of dict
        Per point ``z_m``, ``zdot_m_per_s`` and the fields of :class:`Margins`
        (:func:`point_margins`; skipped points carry none of them).

    Returns
    -------
    dict
        Per margin ``value``, ``z_m``, ``zdot_m_per_s`` and its crossover frequency (or None);
        ``unstable_points``: the points whose closed loop is unstable; ``failed_points``: the
        points whose margins could not be computed (and why).
    """
    out: dict[str, Any] = {}
    keys = {  # margin: (which is worst, its crossover)
        "gain_margin_dB": (min, "phase_crossover_rad_per_s"),
        "phase_margin_deg": (min, "gain_crossover_rad_per_s"),
        "delay_margin_s": (min, "gain_crossover_rad_per_s"),
        # closest to 0 dB from below is the worst
        "gain_reduction_margin_dB": (max, "reduction_crossover_rad_per_s"),
    }
    for key, (pick, freq) in keys.items():
        have = [p for p in points if p.get(key) is not None]
        if not have:
            out[key] = None
            continue
        best = pick(have, key=lambda p: p[key])
        out[key] = {
            "value": best[key],
            "z_m": best["z_m"],
            "zdot_m_per_s": best["zdot_m_per_s"],
            freq: best[freq],
        }
    unstable = [p for p in points if "closed_loop_stable" in p and not p["closed_loop_stable"]]
    out["unstable_points"] = [
        {"z_m": p["z_m"], "zdot_m_per_s": p["zdot_m_per_s"]} for p in unstable
    ]
    out["failed_points"] = [
        {"z_m": p["z_m"], "zdot_m_per_s": p["zdot_m_per_s"], "why": p["skipped"]}
        for p in points
        if p.get("failed")
    ]
    return out


def within_bounds(worst: dict[str, Any], bounds: dict[str, float] | None = None) -> list[str]:
    """The stated bounds the worst case breaks, each with where (empty: all hold).

    Parameters
    ----------
    worst : dict
        :func:`worst_case`.
    bounds : dict, optional
        Lower bounds per margin; default :data:`BOUNDS`.

    Returns
    -------
    list of str
        For example ``"phase_margin_deg 29.45 < 30 at z = 248 mm, v = +150 mm/s"``.
    """
    broken = []
    for key, bound in (bounds or BOUNDS).items():
        w = worst.get(key)
        if w is None:
            broken.append(f"{key} n/a < {bound:g} (no crossover at any analysed point)")
        elif w["value"] < bound:
            broken.append(
                f"{key} {w['value']:.2f} < {bound:g} at z = {w['z_m'] * 1e3:.0f} mm, "
                f"v = {w['zdot_m_per_s'] * 1e3:+.0f} mm/s"
            )
    if worst.get("unstable_points"):
        broken.append(f"closed loop unstable at {len(worst['unstable_points'])} point(s)")
    for p in worst.get("failed_points", []):
        broken.append(
            f"not verified at z = {p['z_m'] * 1e3:.0f} mm, v = {p['zdot_m_per_s'] * 1e3:+.0f} "
            f"mm/s: {p['why']}"
        )
    return broken
