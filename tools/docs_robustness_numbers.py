"""The robustness campaigns and the governor's benchmark the docs quote, and their numbers.

docs/simulation.md and docs/governor.md.
Three seeded 500-plant campaigns of ``pamgen robustness`` (draw seed 0): fig5 with +-10 %
parameters, the same with 3 % muscle hysteresis (``benchmarks/spread_fig5_hysteresis.toml``),
and the realistic scenario.  Their runs are deterministic (seeded draws and noise): the
numbers agree to ``rel`` 1e-6, the percentages to 0.25 (one plant in 400).  The governor's
benchmark (``python -m benchmarks.bench_governor``: sines, steps, recovery and the planned
scenarios on the independent plant, seeded noise) is deterministic too.
"""

from __future__ import annotations

from tools.docs_registry import Number, Source, json_file

SPREAD = "benchmarks/spread_fig5_hysteresis.toml"
#: source name -> (scenario, extra arguments)
CAMPAIGNS: dict[str, tuple[str, tuple[str, ...]]] = {
    "robustness_hysteresis": ("fig5", ("--spread", SPREAD)),
    "robustness_realistic": ("realistic", ()),
}

ROBUSTNESS_SOURCES: dict[str, Source] = {
    "governor": Source(
        "python -m benchmarks.bench_governor --json DIR/governor.json",
        ("-m", "benchmarks.bench_governor", "--json", "{out}/governor.json"),
        json_file("governor.json"),
    ),
    **{
        name: Source(
            f"pamgen robustness {scen} --n 500 {' '.join(extra)} --out DIR".replace("  ", " "),
            ("pamgen", "robustness", scen, "--n", "500", *extra, "--out", "{out}", "-q"),
            json_file("summary.json"),
        )
        for name, (scen, extra) in CAMPAIGNS.items()
    },
}


def _campaign(source: str) -> tuple[Number, ...]:
    """Counts, pass rates and the error statistics (inside the envelope, and over all)."""
    out = [
        Number(f"{source}.inside", source, "feasible", 1.0, "{:.0f}"),
        Number(f"{source}.diverged", source, "diverged", 1.0, "{:.0f}"),
        Number(f"{source}.alarmed", source, "alarmed", 1.0, "{:.0f}"),
        Number(f"{source}.pass_percent", source, "pass_fraction", 100.0, "{:.1f}", 0.0, 0.25),
        Number(
            f"{source}.pass_inside_percent",
            source,
            "pass_fraction_feasible",
            100.0,
            "{:.0f}",
            0.0,
            0.25,
        ),
        Number(
            f"{source}.pass_supply_percent",
            source,
            "pass_fraction_supply_holds",
            100.0,
            "{:.1f}",
            0.0,
            0.25,
        ),
    ]
    for group, short in (("feasible", "inside"), ("all", "all")):
        for err, scale, fmt in (
            ("dynamic_m", 1e3, "{:.3g}"),
            ("static_m", 1e6, "{:.2g}"),
            ("whole_run_m", 1e3, "{:.3g}"),
        ):
            for stat in ("median", "p95", "max"):
                key = f"{source}.{short}.{err.removesuffix('_m')}.{stat}"
                path = f"errors/{group}/{err}/{stat}"
                out.append(Number(key, source, path, scale, fmt, 1e-6))
    for cls, short in (
        ("inside", "inside"),
        ("flow margin", "flow_margin"),
        ("beyond the controller's limits", "controller_limits"),
        ("beyond the supply", "supply"),
    ):
        for field in ("plants", "passed"):
            key = f"{source}.class.{short}.{field}"
            out.append(Number(key, source, f"envelope_classes/{cls}/{field}", 1.0, "{:.0f}"))
    return tuple(out)


#: (key under governor., path in its JSON, scale, format)
_GOVERNOR: tuple[tuple[str, str, float, str], ...] = (
    ("two_hertz.mean_mm", "two_hertz/mean_mm", 1.0, "{:.1f}"),
    ("two_hertz.saturated_percent", "two_hertz/saturated_percent", 1.0, "{:.1f}"),
    ("two_hertz.range_return_samples", "two_hertz/range_return_samples", 1.0, "{:.0f}"),
    ("two_hertz.amplitude_mm", "two_hertz/amplitude_mm", 1.0, "{:.1f}"),
    ("sines.n", "sines/n", 1.0, "{:.0f}"),
    ("sines.within_range", "sines/within_range", 1.0, "{:.0f}"),
    ("sines.excursion_mm", "sines/excursion_mm", 1.0, "{:.2f}"),
    ("sines.mean_within_5mm", "sines/mean_within_5mm", 1.0, "{:.0f}"),
    ("sines.supervision_runs", "sines/supervision_runs", 1.0, "{:.0f}"),
    ("sines.worst_mean_mm", "sines/worst_mean_mm", 1.0, "{:.1f}"),
    ("past_end.n", "past_end/n", 1.0, "{:.0f}"),
    ("past_end.within_range", "past_end/within_range", 1.0, "{:.0f}"),
    ("past_end.excursion_mm", "past_end/excursion_mm", 1.0, "{:.2f}"),
    ("past_end.supervision_runs", "past_end/supervision_runs", 1.0, "{:.0f}"),
    ("steps.n", "steps/n", 1.0, "{:.0f}"),
    ("steps.excursion_mm", "steps/excursion_mm", 1.0, "{:.2f}"),
    ("steps.jump_limited", "steps/jump_limited", 1.0, "{:.0f}"),
    ("steps.supervision_runs", "steps/supervision_runs", 1.0, "{:.0f}"),
    ("recovery.n", "recovery/n", 1.0, "{:.0f}"),
    ("recovery.error_mm", "recovery/error_mm", 1.0, "{:.3f}"),
    ("recovery.within_s", "recovery/within_s", 1.0, "{:.2f}"),
    *(
        (f"planned.{name}.{k}", f"planned/{name}/{k}", 1.0, fmt)
        for name in ("fig5", "fig6", "realistic")
        for k, fmt in (
            ("ref_limited_samples", "{:.0f}"),
            ("dynamic_mm", "{:.4f}"),
            ("static_um", "{:.3g}"),
        )
    ),
)

ROBUSTNESS_NUMBERS: tuple[Number, ...] = (
    *(n for name in ("robustness", *CAMPAIGNS) for n in _campaign(name)),
    *(Number(f"governor.{k}", "governor", p, sc, fmt, 1e-6) for k, p, sc, fmt in _GOVERNOR),
)
