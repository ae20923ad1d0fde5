"""The figures of docs/analysis.md, printed from a margins.json of ``pamgen analyze``.

Usage::

    .venv/bin/pamgen analyze --out out/analyze
    .venv/bin/python -m tools.margins_table out/analyze/margins.json

prints the margin table by class of operating point (moving at |v| >= 50 mm/s, at rest, at
-5 and +5 mm/s), the worst cases, the range of the inverse∘valve gain, the dead-zone figures at rest
and the designed poles against the closed-loop ones at z = 134 mm, 50 mm/s.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: the classes of operating points of the table: (label, test on the velocity in mm/s)
CLASSES: tuple[tuple[str, Callable[[float], bool]], ...] = (
    ("moving, \\|v\\| >= 50 mm/s", lambda v: abs(v) >= 49.9),
    ("at rest (crossing band)", lambda v: v == 0.0),
    ("-5 mm/s", lambda v: -5.1 < v < -4.9),
    ("+5 mm/s", lambda v: 4.9 < v < 5.1),
)
#: the columns: (key, unit, format, scale)
COLUMNS = (
    ("gain_margin_dB", "dB", ".2f", 1.0),
    ("phase_margin_deg", "°", ".1f", 1.0),
    ("delay_margin_s", "ms", ".2f", 1e3),
    ("gain_crossover_rad_per_s", "rad/s", ".0f", 1.0),
    ("phase_crossover_rad_per_s", "rad/s", ".0f", 1.0),
)


def _range(vals: list[float], fmt: str, unit: str) -> str:
    lo, hi = format(min(vals), fmt), format(max(vals), fmt)
    return f"{lo} {unit}" if lo == hi else f"{lo}-{hi} {unit}"


def lines(report: dict[str, Any]) -> list[str]:
    """The Markdown of the figures."""
    pts = [p for p in report["operating_points"] if "skipped" not in p]
    out = [
        "| | gain margin | phase margin | delay margin | gain crossover | phase crossover |",
        "|---|---|---|---|---|---|",
    ]
    for label, test in CLASSES:
        sel = [p for p in pts if test(p["zdot_m_per_s"] * 1e3)]
        if not sel:
            continue
        cells = [
            _range([p[k] * s for p in sel if p[k] is not None], f, u) for k, u, f, s in COLUMNS
        ]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    n = len(report["operating_points"])
    out += ["", f"{len(pts)} of {n} points analysed, {n - len(pts)} skipped", ""]
    for key, unit, scale in (
        ("gain_margin_dB", "dB", 1.0),
        ("phase_margin_deg", "°", 1.0),
        ("delay_margin_s", "ms", 1e3),
    ):
        w = report["worst"][key]
        out.append(
            f"worst {key}: {w['value'] * scale:.2f} {unit} at z = {w['z_m'] * 1e3:.0f} mm, "
            f"v = {w['zdot_m_per_s'] * 1e3:+.0f} mm/s"
        )
    out.append(f"stable everywhere: {not report['worst']['unstable_points']}")
    out.append(f"bounds broken: {report['bounds_broken'] or 'none'}")
    moving = [p["inverse_valve_gain"] for p in pts if p["zdot_m_per_s"] != 0.0]
    out.append(f"inverse_valve_gain (moving): {min(moving):.3f}-{max(moving):.3f}")
    dz = report["dead_zone"]
    if dz:
        amp = [d["small_limit_cycle_amplitude_kg_per_s"] for d in dz]
        amp = [a for a in amp if a is not None]
        out.append(
            f"dead zone at rest: max N {min(d['describing_function_max'] for d in dz):.4f}-"
            f"{max(d['describing_function_max'] for d in dz):.4f}, k_up "
            f"{min(d['rest_loop_gain_factor_up'] for d in dz):.2f}-"
            f"{max(d['rest_loop_gain_factor_up'] for d in dz):.2f}, small limit cycle "
            + (f"{min(amp) * 1e6:.1f}-{max(amp) * 1e6:.1f} mg/s" if amp else "none")
            + f", large predicted: {any(d['large_limit_cycle_predicted'] for d in dz)}"
        )
    at = [p for p in pts if abs(p["z_m"] - 0.134) < 1e-3 and abs(p["zdot_m_per_s"] - 0.05) < 1e-3]
    if at:
        out.append("poles at z = 134 mm, v = 50 mm/s (designed -> closed loop, 1/s):")
        for d in at[0]["designed_vs_closed_loop"]:
            c = complex(*d["closed_loop_per_s"])
            out.append(f"  {d['group']}: {d['designed_per_s'][0]:g} -> {c.real:.1f}{c.imag:+.1f}j")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the figures of a margins.json."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("margins", type=Path, help="margins.json of pamgen analyze")
    args = ap.parse_args(argv)
    print("\n".join(lines(json.loads(args.margins.read_text()))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
