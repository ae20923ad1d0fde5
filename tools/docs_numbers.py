"""The numbers of the simulations, the analysis, the start-up, the supervision and the target.

Each :class:`~tools.docs_registry.Number` reads one value of a source of
:data:`tools.docs_sources.SOURCES`; deterministic outputs (seeded simulations, instruction
counts, counts of code) get a tight noise: they differ only across compilers and libm.
"""

from __future__ import annotations

from tools.docs_registry import Number

#: the numbers (key: where it is used, what it is)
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
            ("worst_cycles_min", "paths/worst_cycles/min"),
            ("worst_cycles_max", "paths/worst_cycles/max"),
            ("worst_vdiv_vsqrt", "paths/worst_cycles/vdiv_vsqrt"),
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
