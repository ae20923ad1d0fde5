"""The benchmark commands whose output the docs quote (:data:`tools.docs_sources.SOURCES`).

Command times, the simulator's and the step's instruction counts (docs/performance.md), the
identification's tables (docs/identification.md), the experiments' log rates and times on the
rig (docs/experiments.md, docs/commissioning.md).  Each benchmark writes its figures as JSON
(``--json``), or, for ``pamgen experiments``, prints them as a Markdown table
(:func:`read_program`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tools.docs_registry import Source, json_file, markdown_tables

#: the short schedule of the tests (the whole chain in ``make test``)
SHORT_SCHEDULE = "tests/identify/experiments_short.toml"


def read_program(out: Path, stdout: str) -> dict[str, Any]:
    """The log rates of ``program.md`` (``pamgen experiments``): per experiment and the link.

    Returns
    -------
    dict
        ``{experiment: {"runs", "rate_Hz", "bytes_per_s", "link_percent"}}`` and ``"link"``:
        ``{"bytes_per_s", "sample_bytes", "full_rate_bytes_per_s"}`` (the loop's every sample
        logged).
    """
    text = (out / "program.md").read_text(encoding="utf-8")
    rates = markdown_tables(text)[0]
    res: dict[str, Any] = {
        row["experiment"]: {
            "runs": float(row["runs"]),
            "rate_Hz": float(row["log rate (Hz)"]),
            "bytes_per_s": float(row["B/s"]),
            "link_percent": float(row["of the link"].rstrip("% ")),
        }
        for row in rates
    }
    head = next(ln for ln in text.splitlines() if ln.startswith("Schedule SHA-256"))
    words = head.replace(";", " ").replace(",", " ").split()
    loop_hz = float(words[words.index("loop") + 2])
    link = float(words[words.index("B/s") - 1].lstrip("="))
    sample = float(words[words.index("record") + 1])
    res["link"] = {
        "bytes_per_s": link,
        "sample_bytes": sample,
        "full_rate_bytes_per_s": loop_hz * sample,
    }
    return res


def _ratios(name: str) -> Any:
    """The step's JSON with its instruction ratios against every CodeGenerator baseline."""
    read = json_file(name)

    def get(out: Path, stdout: str) -> dict[str, Any]:
        rep = read(out, stdout)
        gen = rep["instr"]["bench_pam_double"]
        rep["ratio_instr_to"] = {v: gen / n for v, n in rep["instr"].items() if n}
        return rep

    return get


def _bench(name: str, *args: str, slow: bool = False, reader: Any = None) -> Source:
    """``python -m benchmarks.<name> ARGS --json DIR/<name>.json`` and its JSON."""
    out = f"{name}.json"
    shown = " ".join(f"'{a}'" if " " in a else a for a in args)
    return Source(
        f"python -m benchmarks.{name} {shown} --json DIR/{out}".replace("  ", " "),
        ("-m", f"benchmarks.{name}", *args, "--json", f"{{out}}/{out}"),
        (reader or json_file)(out),
        slow,
    )


BENCH_SOURCES: dict[str, Source] = {
    # deterministic: make docs-check (CI)
    "step": _bench("bench_step", "--rounds", "1", "--block", "1500", reader=_ratios),
    "step_floor": _bench("step_floor"),
    "reference_rig": _bench("reference_rig_figures"),
    "sim": _bench("bench_sim", "--scenarios", "fig5", "--integrators", "dp54", "--no-accuracy"),
    "ident_example": _bench("ident_example_table"),
    "ident_effects": _bench("ident_effects_table"),
    "ident_static_load": _bench("ident_static_load"),
    "controller_effects": _bench(
        "controller_effects", "--mass", "50", "--effects", "hysteresis 3 %", "all three"
    ),
    "reidentify": _bench("bench_reidentify", "--runs", "1"),
    "experiments": Source(
        "pamgen experiments --out DIR",
        ("pamgen", "experiments", "--out", "{out}/experiments", "-q"),
        lambda out, stdout: read_program(out / "experiments", stdout),
    ),
    # wall clock, and the experiments' simulations over their seeds: make docs-slow
    "commands": _bench("bench_commands", "--reps", "3", slow=True),
    "step_timing": _bench("bench_step", slow=True),
    # fig5's Python closed loop, a generation and two target builds (about a minute)
    "step_fastpath": _bench("step_fastpath", slow=True),
    "step_ablation": _bench("step_ablation", slow=True),
    "reidentify_warm": _bench("bench_reidentify", "--runs", "3", slow=True),
    "rig_times": _bench("bench_experiments", "--log-only", slow=True),
    "rig_times_short": _bench(
        "bench_experiments",
        "--log-only",
        "--seeds",
        "1",
        "--experiments",
        SHORT_SCHEDULE,
        slow=True,
    ),
    "chain": _bench("bench_experiments", "--rates", "--resolution", slow=True),
}
