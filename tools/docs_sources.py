"""Where the docs' numbers and figures come from: the commands, and what is read from their output.

:data:`SOURCES` are the commands (:class:`~tools.docs_registry.Source`), :data:`NUMBERS` the
values read from them (the tables of :mod:`tools.docs_numbers` and
:mod:`tools.docs_bench_numbers`), :data:`FIGURES` the PNGs of docs/img and their data
(:mod:`tools.docs_check` runs, writes and checks them).  Deterministic outputs (seeded
simulations, instruction counts, counts of code) get a tight noise: they differ only across
compilers and libm; wall-clock figures (the command times of ``make bench``) agree within a
stated factor.  Sources marked ``slow`` take minutes; ``make docs-slow`` measures them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from tools.docs_bench_numbers import BENCH_NUMBERS
from tools.docs_bench_sources import BENCH_SOURCES
from tools.docs_numbers import NUMBERS as SIM_NUMBERS
from tools.docs_registry import (
    ROOT,
    Figure,
    Number,
    Source,
    columns,
    json_file,
    merge,
    read_table,
    table,
    write_table,
)
from tools.docs_robustness_numbers import ROBUSTNESS_NUMBERS, ROBUSTNESS_SOURCES

#: what other code takes from here (the registry's classes and readers live in docs_registry)
__all__ = [
    "FIGURES",
    "NUMBERS",
    "ROOT",
    "SOURCES",
    "Figure",
    "Number",
    "Source",
    "read_table",
    "write_table",
]

_json, _columns, _table, _merge = json_file, columns, table, merge


def _graph(out: Path, stdout: str) -> dict[str, Any]:
    from tools import import_graph as ig

    g = ig.build_graph()
    ig.draw(g, out / "architecture.png")
    counts = ig.folder_edges(g)
    (out / "edges.json").write_text(json.dumps({f"{a}>{b}": n for (a, b), n in counts.items()}))
    return {"modules": len(g.modules), "imports": len(g.edges)}


def _target(out: Path, stdout: str) -> dict[str, Any]:
    """The JSON of make target-report, with each experiments object's RAM (data + bss)."""
    rep = json_file("report.json")(out, stdout)
    for obj in (rep.get("experiments") or {}).get("objects", []):
        obj["ram"] = obj["data"] + obj["bss"]
    return rep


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
        _target,
    ),
    "architecture": Source(
        "python -m tools.import_graph --picture docs/img/architecture.png",
        ("-c", "pass"),
        _graph,
    ),
    **BENCH_SOURCES,
    **ROBUSTNESS_SOURCES,
}

#: the numbers the docs quote (key: where it is used, what it is)
NUMBERS: tuple[Number, ...] = (
    *SIM_NUMBERS,
    *BENCH_NUMBERS,
    *ROBUSTNESS_NUMBERS,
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
