"""Where the docs' numbers and figures come from: the commands, and what is read from their output.

A :class:`Source` is one command (``pamgen simulate fig5 --out DIR``, ...), run once per check;
a :class:`Number` is a value read from its output, with the format the docs print it in and the
noise within which a new measurement agrees; a :class:`Figure` is a PNG a source draws and the
arrays it was drawn from (:mod:`tools.docs_check`).  Deterministic outputs (seeded simulations,
instruction counts, counts of code) get a tight noise: they differ only across compilers and
libm; wall-clock figures are not here (they come from ``make bench``, docs/performance.md).
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Source:
    """A command whose output the docs quote; ``{out}`` is its output directory."""

    command: str
    argv: tuple[str, ...]
    read: Callable[[Path, str], dict[str, Any]]

    def run(self, out: Path) -> dict[str, Any]:
        """Run the command into ``out`` and read what it measured."""
        args = [a.replace("{out}", str(out)) for a in self.argv]
        if args[0] == "pamgen":
            args = [sys.executable, "-m", "pamgen.cli.main", *args[1:]]
        else:
            args = [sys.executable, *args]
        res = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=False)
        if res.returncode != 0:
            raise RuntimeError(f"{self.command}: exit {res.returncode}\n{res.stdout}{res.stderr}")
        return self.read(out, res.stdout)


@dataclass(frozen=True)
class Number:
    """A number of the docs: read by ``path`` (keys joined by ``/``) from a source's output."""

    key: str
    source: str
    path: str
    scale: float = 1.0
    fmt: str = "{:.3g}"
    rel: float = 1e-6
    abs: float = 0.0

    def get(self, result: dict[str, Any]) -> float:
        """The value in SI units (before the docs' scale)."""
        x: Any = result
        for part in self.path.split("/"):
            x = x[int(part)] if isinstance(x, list) else x[part]
        return float(x)

    def text(self, value: float) -> str:
        """How the docs print it."""
        return self.fmt.format(value * self.scale)


@dataclass(frozen=True)
class Figure:
    """A figure of docs/img: the PNG a source writes, and the arrays it draws."""

    name: str
    source: str
    png: str
    data: Callable[[Path], dict[str, np.ndarray]]
    rel: float = 1e-6
    abs: dict[str, float] = field(default_factory=dict)


def _json(name: str) -> Callable[[Path, str], dict[str, Any]]:
    return lambda out, stdout: json.loads((out / name).read_text())


def read_table(path: Path) -> dict[str, np.ndarray]:
    """The numeric columns of a CSV written by :func:`write_table` (or by pamgen simulate)."""
    with path.open(newline="") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    head, body = rows[0], rows[1:]
    out: dict[str, np.ndarray] = {}
    for i, h in enumerate(head):
        try:  # a figure's data are its numeric columns (a class label is not drawn)
            out[h] = np.array([float(r[i]) for r in body])
        except ValueError:
            continue
    return out


def write_table(path: Path, data: dict[str, np.ndarray]) -> None:
    """Write equal-length columns as CSV (9 significant digits: the figures' data)."""
    cols = list(data)
    n = len(next(iter(data.values())))
    with path.open("w", newline="") as fh:
        fh.write(f"# the data of docs/img/{path.stem}.png (python -m tools.docs_check --write)\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for i in range(n):
            w.writerow([f"{float(data[c][i]):.9g}" for c in cols])


def _columns(csv_name: str, cols: tuple[str, ...], prefix: str = "") -> Callable:
    def get(out: Path) -> dict[str, np.ndarray]:
        t = read_table(out / csv_name)
        return {f"{prefix}{c}": t[c] for c in cols}

    return get


def _table(csv_name: str) -> Callable[[Path], dict[str, np.ndarray]]:
    return lambda out: read_table(out / csv_name)


def _merge(*getters: Callable) -> Callable[[Path], dict[str, np.ndarray]]:
    def get(out: Path) -> dict[str, np.ndarray]:
        data: dict[str, np.ndarray] = {}
        for g in getters:
            data.update(g(out))
        return data

    return get


def _graph(out: Path, stdout: str) -> dict[str, Any]:
    from tools import import_graph as ig

    g = ig.build_graph()
    ig.draw(g, out / "architecture.png")
    counts = ig.folder_edges(g)
    (out / "edges.json").write_text(json.dumps({f"{a}>{b}": n for (a, b), n in counts.items()}))
    return {"modules": len(g.modules), "imports": len(g.edges)}


def _edges(out: Path) -> dict[str, np.ndarray]:
    edges = json.loads((out / "edges.json").read_text())
    names = sorted(edges)
    return {
        "edge": np.arange(len(names), dtype=float),
        "imports": np.array([edges[n] for n in names]),
    }


SIM_COLUMNS = ("t_s", "z_ref_m", "z_m", "p_Pa", "valve_V")
SOURCES: dict[str, Source] = {
    "fig5": Source(
        "pamgen simulate fig5 --out DIR",
        ("pamgen", "simulate", "fig5", "--out", "{out}", "-q"),
        _json("metrics.json"),
    ),
    "fig6": Source(
        "pamgen simulate fig6 --out DIR",
        ("pamgen", "simulate", "fig6", "--out", "{out}", "-q"),
        _json("metrics.json"),
    ),
    "fig5_mismatch": Source(
        "pamgen simulate fig5_mismatch --out DIR",
        ("pamgen", "simulate", "fig5_mismatch", "--out", "{out}", "-q", "--no-plots"),
        _json("metrics.json"),
    ),
    "realistic": Source(
        "pamgen simulate realistic --out DIR",
        ("pamgen", "simulate", "realistic", "--out", "{out}", "-q", "--no-plots"),
        _json("metrics.json"),
    ),
    "analyze": Source(
        "pamgen analyze --out DIR",
        ("pamgen", "analyze", "--out", "{out}", "-q"),
        _json("margins.json"),
    ),
    "robustness": Source(
        "pamgen robustness fig5 --n 500 --out DIR",
        ("pamgen", "robustness", "fig5", "--n", "500", "--out", "{out}", "-q"),
        _json("summary.json"),
    ),
    "startup": Source(
        "python -m benchmarks.bench_startup 200 --json DIR/startup.json",
        ("-m", "benchmarks.bench_startup", "200", "--json", "{out}/startup.json"),
        _json("startup.json"),
    ),
    "gains": Source(
        "pamgen gains --json",
        ("pamgen", "gains", "--json", "-q"),
        lambda out, stdout: json.loads(stdout),
    ),
    "supervision": Source(
        "python -m benchmarks.bench_supervision --out DIR",
        ("-m", "benchmarks.bench_supervision", "--out", "{out}"),
        _json("summary.json"),
    ),
    "target": Source(
        "make target-report",
        (
            "-m",
            "pamgen.firmware_c.tools.target_report",
            "--build",
            "build/firmware",
            "--json",
            "{out}/report.json",
        ),
        _json("report.json"),
    ),
    "architecture": Source(
        "python -m tools.import_graph --picture docs/img/architecture.png",
        ("-c", "pass"),
        _graph,
    ),
}

#: the numbers the docs quote (key: where it is used, what it is)
NUMBERS: tuple[Number, ...] = (
    Number("fig5.max_error_mm", "fig5", "over_seeds/median/max_error_m", 1e3),
    Number("fig5.max_error_max_mm", "fig5", "over_seeds/max/max_error_m", 1e3),
    Number("fig5.dynamic_error_mm", "fig5", "over_seeds/median/max_dynamic_error_m", 1e3),
    Number("fig5.static_error_um", "fig5", "over_seeds/median/static_error_m", 1e6, "{:.2g}"),
    Number("fig5.static_error_max_um", "fig5", "over_seeds/max/static_error_m", 1e6, "{:.2g}"),
    Number("fig5.noise_free_error_mm", "fig5", "noise_free/max_error_m", 1e3),
    Number("fig5.noise_free_static_um", "fig5", "noise_free/static_error_m", 1e6, "{:.2g}"),
    Number("fig6.fdis_final_N", "fig6", "fdis_final_N", 1.0, "{:.1f}"),
    Number("fig6.peak_error_on_mm", "fig6", "runs/on/max_error_m", 1e3, "{:.2f}"),
    Number("fig6.peak_error_off_mm", "fig6", "runs/off/max_error_m", 1e3, "{:.0f}"),
    Number("fig5_mismatch.max_error_mm", "fig5_mismatch", "max_error_m", 1e3),
    Number("fig5_mismatch.static_error_um", "fig5_mismatch", "static_error_m", 1e6, "{:.2g}"),
    Number("realistic.max_error_mm", "realistic", "over_seeds/median/max_error_m", 1e3),
    Number(
        "realistic.static_error_um", "realistic", "over_seeds/median/static_error_m", 1e6, "{:.2g}"
    ),
    Number("analyze.gain_margin_dB", "analyze", "worst/gain_margin_dB/value", 1.0, "{:.1f}", 1e-4),
    Number(
        "analyze.phase_margin_deg", "analyze", "worst/phase_margin_deg/value", 1.0, "{:.1f}", 1e-4
    ),
    Number("analyze.delay_margin_ms", "analyze", "worst/delay_margin_s/value", 1e3, "{:.2f}", 1e-4),
    Number("robustness.pass_percent", "robustness", "pass_fraction", 100.0, "{:.1f}", 0.0, 0.25),
    Number(
        "robustness.dynamic_median_mm",
        "robustness",
        "errors/all/dynamic_m/median",
        1e3,
        "{:.3g}",
        1e-6,
    ),
    Number(
        "robustness.static_median_um",
        "robustness",
        "errors/all/static_m/median",
        1e6,
        "{:.2g}",
        1e-6,
    ),
    *(
        Number(f"startup.{eff}.{kind}.{name}", "startup", f"{eff}/{kind}/{path}", scale, fmt)
        for eff in ("none", "realistic")
        for kind in ("deflated", "braked", "mid_stroke")
        for name, path, scale, fmt in (
            ("met", "met", 1.0, "{:.0f}"),
            ("band_refused", "band_refused", 1.0, "{:.0f}"),
            ("t_handover_max_s", "t_handover_max_s", 1.0, "{:.2f}"),
            ("v_max_mm_s", "v_max_m_per_s", 1e3, "{:.1f}"),
            ("above_z_max_mm", "above_z_max_max_m", 1e3, "{:.1f}"),
            ("hold_dev_max_um", "hold_dev_max_m", 1e6, "{:.0f}"),
        )
    ),
    *(
        Number(f"startup.braked_anywhere.{name}", "startup", f"braked_anywhere/{name}", 1.0, fmt)
        for name, fmt in (("refused", "{:.0f}"), ("others", "{:.0f}"), ("met_others", "{:.0f}"))
    ),
    Number(
        "startup.braked_anywhere.v_max_mm_s",
        "startup",
        "braked_anywhere/v_max_m_per_s",
        1e3,
        "{:.1f}",
    ),  # fmt: skip
    *(
        Number(
            f"startup.release.{load}_z{z}_mm_s", "startup", f"release/{load}_z{z}", 1e3, "{:.0f}"
        )  # fmt: skip
        for load in ("heavy", "light")
        for z in ("05", "15", "25", "30")
    ),
    *(
        Number(f"startup.settings.{name}", "startup", f"settings/{name}", scale, fmt, 1e-9)
        for name, scale, fmt in (
            ("z_goal_min_m", 1e3, "{:.1f}"),
            ("z_goal_max_m", 1e3, "{:.1f}"),
            ("lift_speed_m_per_s", 1e3, "{:.0f}"),
            ("timeout_s", 1.0, "{:.0f}"),
        )
    ),
    Number("supervision.sigma_d_Pa", "gains", "supervision/sigma_d_Pa", 1.0, "{:.0f}"),
    Number("supervision.p_side", "gains", "supervision/p_side", 1.0, "{:.2g}"),
    Number("supervision.h_Pa", "gains", "supervision/h_Pa", 1.0, "{:.0f}"),
    Number("supervision.z_gate_um", "gains", "supervision/z_gate_m", 1e6, "{:.3g}"),
    Number("supervision.frozen_um", "gains", "supervision/frozen_m", 1e6, "{:.2g}"),
    *(
        Number(f"bench.{plant}.{key}", "supervision", f"{plant}/{path}", scale, fmt, 0.0, tol)
        for plant in ("fig5", "realistic")
        for key, path, scale, fmt, tol in (
            ("latency_ms", "pressure/latency_max_s", 1e3, "{:.0f}", 1e-3),
            ("rest_margin_mm", "pressure/rest_margin_min_m", 1e3, "{:.2g}", 5e-4),
            ("hold_mm", "pressure/hold_max_m", 1e3, "{:.2g}", 2e-4),
            ("freeze_error_mm", "freeze/max_error_max_m", 1e3, "{:.2g}", 5e-5),
            ("freeze_flag_ms", "freeze/flag_latency_max_s", 1e3, "{:.0f}", 1e-3),
            ("zfault_latency_ms", "encoder_fault/latency_max_s", 1e3, "{:.0f}", 1e-3),
            ("zfault_overrun_mm", "encoder_fault/overrun_max_m", 1e3, "{:.2g}", 5e-4),
            ("zfault_hold_mm", "encoder_fault/hold_max_m", 1e3, "{:.2g}", 5e-4),
            ("spike_static_um", "spikes/static_error_max_m", 1e6, "{:.2g}", 1e-6),
            ("spike_saturated", "spikes/saturated", 1.0, "{:.0f}", 0.0),
        )
    ),
    # the scenario table of docs/simulation.md: median / max over the seeds, noise-free run
    *(
        Number(f"{sc}.tab.{col}.{stat}", sc, f"{run}{path}", scale, fmt)
        for sc, run in (
            ("fig5", ""),
            ("fig5_mismatch", ""),
            ("realistic", ""),
            ("fig6", "runs/on/"),
        )
        for col, key, scale, fmt in (
            ("whole_mm", "max_error_m", 1e3, "{:.3f}"),
            ("dynamic_mm", "max_dynamic_error_m", 1e3, "{:.3f}"),
            ("static_um", "static_error_m", 1e6, "{:.1f}"),
        )
        for stat, path in (
            ("median", f"over_seeds/median/{key}"),
            ("max", f"over_seeds/max/{key}"),
            ("noise_free", f"noise_free/{key}"),
        )
        if not (stat == "noise_free" and col == "dynamic_mm")
    ),
    *(
        Number(f"{sc}.tab.fdis_N", sc, f"{run}over_seeds/median/fdis_final_N", 1.0, "{:.1f}")
        for sc, run in (
            ("fig5", ""),
            ("fig5_mismatch", ""),
            ("realistic", ""),
            ("fig6", "runs/on/"),
        )
    ),
    *(
        Number(f"fig6.tab.off_mm.{stat}", "fig6", f"runs/off/{path}max_error_m", 1e3, "{:.2f}")
        for stat, path in (
            ("median", "over_seeds/median/"),
            ("max", "over_seeds/max/"),
            ("noise_free", "noise_free/"),
        )
    ),
    # the Cortex-M4F under QEMU (instruction counts are exact: -icount shift=0)
    *(
        Number(f"target.{key}", "target", path, 1.0, "{:,.0f}", 0.0)
        for key, path in (
            ("step_min", "instructions/min"),
            ("step_median", "instructions/median"),
            ("step_max", "instructions/max"),
            ("worst_path", "paths/worst/instructions"),
            ("stack_painted_B", "paths/stack_painted_max"),
            ("stack_static_B", "stack/pam_ctrl_step/total"),
            ("flash_step_B", "flash/step_total"),
            ("replan_worst", "replan/max"),
            ("replan_cases", "replan/cases"),
            ("replan_static", "replan/static_bound"),
            ("traj_eval_median", "instructions/traj_median"),
        )
    ),
    Number("architecture.modules", "architecture", "modules", 1.0, "{:.0f}", 0.0),
    Number("architecture.imports", "architecture", "imports", 1.0, "{:.0f}", 0.0),
)

FIGURES: dict[str, Figure] = {
    f.name: f
    for f in (
        Figure("fig5", "fig5", "fig5.png", _columns("fig5_on.csv", SIM_COLUMNS)),
        Figure(
            "fig6_disturbance",
            "fig6",
            "fig6_disturbance.png",
            _merge(
                _columns("fig6_off.csv", ("t_s", "z_m", "valve_V"), "off."),
                _columns("fig6_on.csv", ("z_ref_m", "z_m", "dist_est_N", "valve_V"), "on."),
            ),
        ),
        Figure(
            "robustness_fig5",
            "robustness",
            "histogram.png",
            _columns("plants.csv", ("dynamic_error_m", "static_error_m", "feasible")),
        ),
        Figure("analyze_bode", "analyze", "bode.png", _table("bode.csv"), rel=1e-4),
        Figure("architecture", "architecture", "architecture.png", _edges, rel=0.0),
    )
}
