"""The numbers of the benchmarks: performance, identification, experiments, commissioning.

Each :class:`~tools.docs_registry.Number` reads one value of a source of
:mod:`tools.docs_bench_sources` (or of ``target``).  Their noise:

* seeded simulations, identifications of files and instruction counts are deterministic:
  ``rel`` 1e-6 (they differ only across compilers, libm and BLAS);
* wall-clock and CPU times and the real-time factors agree within :data:`WALL_FACTOR` between
  series on the machine docs/performance.md names (``reidentify``'s wall times, which need
  both vCPUs free, within :data:`PARALLEL_FACTOR`); the step's time ratio within
  :data:`RATIO_FACTOR`.  Five series of ``bench_commands --reps 3`` over eight minutes spread
  by up to 1.55 (the loop's real-time factor, the single-process commands) and 2.05
  (``reidentify``'s wall time; its CPU time 1.23), five of ``bench_step`` by 1.055 (the ratio).
  The times of single stages of ``reidentify`` vary by up to 7 between runs: not quoted.
"""

from __future__ import annotations

from benchmarks.step_ablation import ABLATIONS
from tools.docs_registry import Number

#: the factor within which two series of a time or a real-time factor agree (docs/performance.md)
WALL_FACTOR = 2.0
#: ... of a wall time of reidentify's parallel stages (its worker and its analysis child)
PARALLEL_FACTOR = 2.5
#: ... of a ratio of two times measured interleaved in one process
RATIO_FACTOR = 1.15


def _n(key: str, source: str, path: str, scale: float = 1.0, fmt: str = "{:.3g}") -> Number:
    """A deterministic number (rel 1e-6)."""
    return Number(key, source, path, scale, fmt, 1e-6)


def _wall(key: str, source: str, path: str, fmt: str, factor: float = WALL_FACTOR) -> Number:
    """A wall-clock figure: agrees within a factor."""
    return Number(key, source, path, 1.0, fmt, 0.0, 0.0, factor)


#: the cases of benchmarks/ident_effects_table.py: key, its name there
EFFECT_CASES = (
    ("clean", "clean"),
    ("hysteresis", "hysteresis 3 %"),
    ("offset", "offset +5 kPa"),
    ("iso", "ISO 6358 b = 0.3"),
    ("all", "all together"),
)
#: what the effects table prints of each case: key, path, scale, format
EFFECT_VALUES = (
    ("A_pct", "A_max_err_pct", 1.0, "{:.3f}"),
    ("fc_N", "fc_N", 1.0, "{:.2f}"),
    ("fc_pct", "fc_err_pct", 1.0, "{:+.1f}"),
    ("hys_pct", "hys", 100.0, "{:.3f}"),
    ("offset_kPa", "offset_Pa", 1e-3, "{:+.3f}"),
    ("c_pct", "c_err_pct", 1.0, "{:+.2f}"),
    ("u0_mV", "u0_err_mV", 1.0, "{:+.2f}"),
    ("h_mV", "h_err_mV", 1.0, "{:+.2f}"),
    ("checks", "checks", 1.0, "{:.0f}"),
    ("passed", "passed", 1.0, "{:.0f}"),
)
#: the recovery table (benchmarks/ident_example_table.py): key, scale, format (identified, base)
RECOVERY = (
    ("A_rel", 100.0, "{:.3f}", "{:.1f}"),
    ("V_rel", 100.0, "{:.2f}", "{:.1f}"),
    ("c_rel", 100.0, "{:+.3f}", "{:+.1f}"),
    ("u0_V", 1e3, "{:+.2f}", "{:+.0f}"),
    ("h_V", 1e3, "{:+.2f}", "{:+.0f}"),
    ("fc_N", 1.0, "{:+.2f}", "{:+.0f}"),
    ("fv_Ns_per_m", 1.0, "{:+.2f}", "{:+.0f}"),
)
#: fig5 metrics: key, path, scale, format
FIG5 = (
    ("dynamic_um", "max_dynamic_error_m", 1e6, "{:.0f}"),
    ("static_um", "static_error_m", 1e6, "{:.1f}"),
    ("rms_um", "rms_error_m", 1e6, "{:.1f}"),
)
#: the chain's worst errors over the seeds: key, scale, format
CHAIN_WORST = (
    ("area_rel", 100.0, "{:.2f}"),
    ("volume_rel", 100.0, "{:.2f}"),
    ("area_gain_rel", 100.0, "{:+.3f}"),
    ("zero_shift_V", 1e3, "{:+.2f}"),
    ("deadzone_halfwidth_V", 1e3, "{:+.2f}"),
    ("coulomb_rel", 100.0, "{:+.1f}"),
    ("viscous_Ns_per_m", 1.0, "{:+.2f}"),
    ("hysteresis_rel", 100.0, "{:+.1f}"),
    ("pressure_offset_Pa", 1.0, "{:+.0f}"),
    ("critical_ratio", 1.0, "{:+.4f}"),
    ("leak_rel", 100.0, "{:+.1f}"),
    ("sensor_lag_s", 1e3, "{:+.2f}"),
    ("fig5_max_dynamic_error_m", 1e6, "{:.0f}"),
    ("fig5_static_error_m", 1e6, "{:.1f}"),
)
#: the rate study: the least rate within the aims (experiment, error, scale, format)
CHAIN_RATES = (
    ("valve", "area_gain_rel", 100.0, "{:+.3f}"),
    ("valve", "zero_shift_V", 1e3, "{:+.2f}"),
    ("valve", "deadzone_halfwidth_V", 1e3, "{:+.2f}"),
    ("volume", "volume_rel", 100.0, "{:+.2f}"),
    ("area", "area_rel", 100.0, "{:.2f}"),
    ("area", "hysteresis_rel", 100.0, "{:+.1f}"),
    ("area", "pressure_offset_Pa", 1.0, "{:+.0f}"),
    ("friction", "viscous_Ns_per_m", 1.0, "{:+.2f}"),
)
#: the resolution study: the data rounded (case), error, scale, format
CHAIN_RESOLUTION = (
    *(
        (case, k, scale, fmt)
        for case in ("p_Pa_100", "p_Pa_1000", "z_m_1e-05", "z_m_0.0001")
        for k, scale, fmt in (
            ("viscous_Ns_per_m", 1.0, "{:+.1f}"),
            ("sensor_lag_s", 1e3, "{:+.2f}"),
        )
    ),
    ("p_Pa_5000", "zero_shift_V", 1e3, "{:+.0f}"),
    ("p_Pa_5000", "area_gain_rel", 100.0, "{:+.1f}"),
    ("z_m_0.001", "coulomb_rel", 100.0, "{:+.1f}"),
    ("z_m_0.001", "viscous_Ns_per_m", 1.0, "{:+.1f}"),
)
#: the experiments' M4F sizes (make target-report: report.json "experiments")
TARGET_EXPERIMENTS = (
    ("objects_text_B", "experiments/objects/0/text"),
    ("objects_ram_B", "experiments/objects/0/ram"),
    ("loop_text_B", "experiments/objects/1/text"),
    ("loop_ram_B", "experiments/objects/1/ram"),
    ("sequencer_code_B", "experiments/sequencer_code"),
    ("program_B", "experiments/tables/pam_exp_program"),
    ("config_B", "experiments/tables/pam_exp_config"),
    ("reachable_code_B", "experiments/reachable_code"),
    ("state_B", "experiments/state_bytes"),
    ("stack_B", "experiments/stack/pam_exp_step/total"),
    ("loop_frame_B", "experiments/loop_frame"),
)
EXPERIMENTS = ("valve", "volume", "area", "friction")
COMMANDS = ("generate", "simulate_no_plots", "simulate", "reidentify")
#: docs/reference-parameters.md, benchmarks.reference_rig_figures: key, path, scale, format
REFRIG = (
    ("hold_bar_rel", "hold_gauge_Pa_at_fig5_start", 1e-5, "{:.2f}"),
    ("hold_bar_rel_round", "hold_gauge_Pa_at_fig5_start", 1e-5, "{:.0f}"),
    ("inflow_at_hold_g_per_s", "inflow_at_hold_fig5_start_kg_per_s", 1e3, "{:.1f}"),
    ("inflow_at_pressure_max_g_per_s", "inflow_at_pressure_max_kg_per_s", 1e3, "{:.1f}"),
    ("inflow_choked_g_per_s", "inflow_choked_kg_per_s", 1e3, "{:.1f}"),
    ("inflow_choked_g_per_s_round", "inflow_choked_kg_per_s", 1e3, "{:.0f}"),
    ("ratio_at_hold", "pressure_ratio_at_hold_fig5_start", 1.0, "{:.3f}"),
    ("ratio_at_pressure_max", "pressure_ratio_at_pressure_max", 1.0, "{:.3f}"),
    ("mass_limit_at_z_max_kg", "mass_limit_at_z_max_kg", 1.0, "{:.1f}"),
    ("held_up_to_m", "held_up_to_at_pressure_max_m", 1.0, "{:.4f}"),
    ("tracking_margin_mm", "tracking_margin_m", 1e3, "{:.1f}"),
    ("pressure_reserve_bar", "pressure_reserve_at_fig5_start_Pa", 1e-5, "{:.1f}"),
    ("force_reserve_N", "force_reserve_at_fig5_start_N", 1.0, "{:.0f}"),
    ("force_reserve_pct", "force_reserve_share_of_weight", 100.0, "{:.0f}"),
    ("held_up_to_at_datasheet_max_m", "held_up_to_at_datasheet_max_m", 1.0, "{:.3f}"),
    ("hold_light_z_min_bar_rel", "hold_gauge_Pa_light_load_at_z_min", 1e-5, "{:.2f}"),
    ("exhaust_light_z_min_g_per_s", "exhaust_at_hold_light_load_z_min_kg_per_s", 1e3, "{:.1f}"),
    ("area_root_m", "area_root_m", 1.0, "{:.3f}"),
    ("area_root_pct", "area_root_share_of_rated_length", 100.0, "{:.0f}"),
    ("air.fig5_start_g", "air/fig5_start_kg", 1e3, "{:.1f}"),
    ("air.fig5_end_g", "air/fig5_end_kg", 1e3, "{:.1f}"),
    ("air.difference_g", "air/difference_kg", 1e3, "{:.1f}"),
    ("valve.effective_in_V", "valve/effective_voltage_in_V", 1.0, "{:.2f}"),
    ("valve.effective_out_V", "valve/effective_voltage_out_V", 1.0, "{:.2f}"),
    ("valve.opening_in_mm2", "valve/opening_in_m2", 1e6, "{:.1f}"),
    ("valve.opening_out_mm2", "valve/opening_out_m2", 1e6, "{:.1f}"),
    ("valve.orifice_in_mm", "valve/orifice_diameter_in_m", 1e3, "{:.1f}"),
    ("valve.orifice_out_mm", "valve/orifice_diameter_out_m", 1e3, "{:.1f}"),
    ("valve.critical_ratio", "valve/critical_pressure_ratio", 1.0, "{:.3f}"),
    ("valve.choked_psi_e-3_s_per_m", "valve/choked_psi_s_per_m", 1e3, "{:.2f}"),
    ("valve.exhaust_choked_above_bar", "valve/exhaust_choked_above_Pa", 1e-5, "{:.2f}"),
    ("valve.inflow_choked_below_bar", "valve/inflow_choked_below_Pa", 1e-5, "{:.2f}"),
    ("valve.choked_g_per_s_per_V", "valve/inflow_choked_per_volt_kg_per_s_per_V", 1e3, "{:.1f}"),
    ("valve.nominal_g_per_s", "valve/nominal_flow_kg_per_s", 1e3, "{:.1f}"),
    ("valve.nominal_l_per_min", "valve/nominal_flow_normal_l_per_min", 1.0, "{:.0f}"),
    *(
        (f"profile.{z}.{k}", f"profile/{z}/{path}", scale, fmt)
        for z in ("0", "0_02", "0_05", "0_15", "0_3", "0_305")
        for k, path, scale, fmt in (
            ("area_cm2", "area_m2", 1e4, "{:.2f}"),
            ("pull_N", "pull_at_6bar_N", 1.0, "{:.0f}"),
            ("volume_L", "volume_m3", 1e3, "{:.3f}"),
            *(
                (f"hold_{m}kg_bar_rel", f"hold_gauge_Pa/{m}kg", 1e-5, "{:.2f}")
                for m in ("30", "90", "120")
            ),
        )
    ),
    *(
        (f"profile.{z}.area_slope_m", f"profile/{z}/area_slope_m", 1.0, "{:.4f}")
        for z in ("0", "0_3", "0_305")
    ),
    *(
        # no exhaust at ambient pressure: "0"
        (
            f"capacity.{p}.{k}",
            f"capacity/{p}/{k}_kg_per_s",
            1e3,
            "{:.0f}" if p + k == "0exhaust" else "{:.1f}",
        )
        for p in ("0", "1", "fig5_end", "2", "4", "6", "6_5")
        for k in ("inflow", "exhaust")
    ),
)
BENCH_NUMBERS: tuple[Number, ...] = (
    # docs/performance.md: command times and the fig5 C loop (wall clock)
    *(
        _wall(f"commands.{c}.{t}", "commands", f"commands/{c}/{t}_s", "{:.2f}")
        for c in COMMANDS
        for t in ("wall", "cpu")
        if (c, t) != ("reidentify", "wall")
    ),
    _wall(
        "commands.reidentify.wall",
        "commands",
        "commands/reidentify/wall_s",
        "{:.2f}",
        PARALLEL_FACTOR,
    ),
    _wall("commands.loop.rtf_wall", "commands", "loop/realtime_factor_wall", "{:,.0f}"),
    _wall("commands.loop.rtf_cpu", "commands", "loop/realtime_factor_cpu", "{:,.0f}"),
    Number(
        "commands.loop.wall_ms", "commands", "loop/wall_s", 1e3, "{:.1f}", 0.0, 0.0, WALL_FACTOR
    ),
    # ... the step and the C loop's instructions (callgrind: exact for a compiler and libm)
    *(
        _n(f"step.instr.{k}", "step", f"instr/{v}", 1.0, "{:,.0f}")
        for k, v in (
            ("double", "bench_pam_double"),
            ("float", "bench_pam_float"),
            ("fair", "bench_casadi_sx"),
            ("libm", "bench_casadi_sx_cse"),
            ("plain", "bench_casadi_sx_plain"),
        )
    ),
    *(
        _n(f"step.ratio_instr.{k}", "step", f"ratio_instr_to/{v}", 1.0, "{:.2f}")
        for k, v in (
            ("fair", "bench_casadi_sx"),
            ("libm", "bench_casadi_sx_cse"),
            ("plain", "bench_casadi_sx_plain"),
        )
    ),
    _wall("step_timing.ratio_time", "step_timing", "ratio_time", "{:.2f}", RATIO_FACTOR),
    _n(
        "sim.fig5.instr_per_sample",
        "sim",
        "speed_fig5/dp54/instructions_per_sample",
        1.0,
        "{:,.0f}",
    ),
    # ... reidentify in one process, its best warm run
    _wall(
        "reidentify_warm.wall_s",
        "reidentify_warm",
        "example_rig/best_warm_wall_s",
        "{:.1f}",
        PARALLEL_FACTOR,
    ),
    _wall("reidentify_warm.cpu_s", "reidentify_warm", "example_rig/best_warm_cpu_s", "{:.1f}"),
    # docs/identification.md: the recovery table of data/example_rig
    *(
        _n(f"ident.example.{which}.{k}", "ident_example", f"{which}/{k}", scale, fmt)
        for k, scale, fmt_id, fmt_base in RECOVERY
        for which, fmt in (("identified", fmt_id), ("base", fmt_base))
    ),
    _n("ident.example.checks", "ident_example", "checks", 1.0, "{:.0f}"),
    _n("ident.example.checks_passed", "ident_example", "checks_passed", 1.0, "{:.0f}"),
    _n("ident.plain.as_is_Pa", "ident_example", "plain_offset/as_is/estimate_Pa", 1.0, "{:+.0f}"),
    _n("ident.plain.as_is_se_Pa", "ident_example", "plain_offset/as_is/se_Pa", 1.0, "{:.0f}"),
    *(
        _n(f"ident.plain.{k}_kPa", "ident_example", f"plain_offset/{k}/estimate_Pa", 1e-3, fmt)
        for k, fmt in (("plus_20kPa", "{:+.1f}"), ("plus_2kPa", "{:+.2f}"), ("relative", "{:+.1f}"))
    ),
    # ... the effects table, the static load, the controller with the effects
    *(
        _n(f"ident.effects.{case}.{k}", "ident_effects", f"{name}/{path}", scale, fmt)
        for case, name in EFFECT_CASES
        for k, path, scale, fmt in EFFECT_VALUES
    ),
    _n("ident.effects.iso.b", "ident_effects", "ISO 6358 b = 0.3/critical_ratio", 1.0, "{:.4f}"),
    _n("ident.effects.all.b", "ident_effects", "all together/critical_ratio", 1.0, "{:.4f}"),
    _n("ident.static_load.fc_N", "ident_static_load", "new/coulomb_friction_N", 1.0, "{:.1f}"),
    *(
        _n(f"ident.static_load.{k}", "ident_static_load", f"new/{path}", scale, fmt)
        for k, path, scale, fmt in (
            ("static_um", "static_error_m", 1e6, "{:.2f}"),
            ("rms_um", "rms_error_m", 1e6, "{:.1f}"),
            ("dynamic_um", "max_dynamic_error_m", 1e6, "{:.0f}"),
        )
    ),
    *(
        _n(
            f"ctrl_effects.{k}.{tag}.{m}",
            "controller_effects",
            f"{name}/50/{tag}/{path}/median",
            1e6,
            fmt,
        )
        for k, name in (("hysteresis", "hysteresis 3 %"), ("all", "all three"))
        for tag in ("neutral", "effects")
        for m, path, fmt in (
            ("dynamic_um", "max_dynamic_error_m", "{:.0f}"),
            ("rms_um", "rms_error_m", "{:.1f}"),
            ("static_um", "static_error_m", "{:.2f}"),
        )
    ),
    *(
        _n(
            f"ctrl_effects.hysteresis.{tag}.static_{s}_um",
            "controller_effects",
            f"hysteresis 3 %/50/{tag}/static_error_m/{s}",
            1e6,
            "{:.1f}",
        )
        for tag in ("neutral", "effects")
        for s in ("min", "max")
    ),
    # ... reidentify on the bundled datasets: held-out predictions, fig5 of old and new
    *(
        _n(f"reidentify.{d}.holdout.{k}", "reidentify", f"{d}_rig/holdout/{path}", scale, fmt)
        for d in ("example", "imperfect")
        for k, path, scale, fmt in (
            ("area_pct", "area/error", 100.0, "{:.3f}"),
            ("area_rms", "area/rms_over_noise", 1.0, "{:.2f}"),
            ("valve_pct", "valve/error", 100.0, "{:.2f}"),
        )
    ),
    *(
        _n(
            f"reidentify.imperfect.holdout.fc{i}_N",
            "reidentify",
            f"imperfect_rig/holdout/friction/coulomb_{i}_N",
            1.0,
            "{:.1f}",
        )
        for i in (0, 1)
    ),
    *(
        _n(f"reidentify.{d}.{tag}.{k}", "reidentify", f"{d}_rig/fig5/{tag}/{path}", scale, fmt)
        for d in ("example", "imperfect")
        for tag in ("old", "new")
        for k, path, scale, fmt in FIG5
    ),
    # ... the chain over four drawn parameter files (slow: make docs-slow)
    *(_n(f"chain.worst.{k}", "chain", f"worst/{k}", scale, fmt) for k, scale, fmt in CHAIN_WORST),
    *(
        _n(f"chain.rate.{e}.least.{k}", "chain", f"rates/{e}/least/{k}", scale, fmt)
        for e, k, scale, fmt in CHAIN_RATES
    ),
    *(
        _n(f"chain.rate.{e}.least.rate_Hz", "chain", f"rates/{e}/least/rate_Hz", 1.0, "{:g}")
        for e in EXPERIMENTS
    ),
    _n("chain.rate.margin.min", "chain", "rates/margin/min", 1.0, "{:.0f}"),
    _n("chain.rate.margin.max", "chain", "rates/margin/max", 1.0, "{:.0f}"),
    _n(
        "chain.rate.friction.half.viscous",
        "chain",
        "rates/friction/2/viscous_Ns_per_m",
        1.0,
        "{:+.1f}",
    ),
    _n("chain.rate.friction.half.lag_ms", "chain", "rates/friction/2/sensor_lag_s", 1e3, "{:+.2f}"),
    *(
        _n(f"chain.resolution.{case}.{k}", "chain", f"resolution/{case}/{k}", scale, fmt)
        for case, k, scale, fmt in CHAIN_RESOLUTION
    ),
    *(
        _n(
            f"chain.resolution.volume_{lsb}",
            "chain",
            f"resolution/volume_points_p_Pa_{lsb}",
            100.0,
            fmt,
        )
        for lsb, fmt in (("1", "{:.3f}"), ("100", "{:.3f}"), ("1000", "{:.2f}"), ("5000", "{:.2f}"))
    ),
    # docs/experiments.md: the log rates against the link, the M4F sizes
    *(
        _n(f"experiments.{e}.{k}", "experiments", f"{e}/{k}", 1.0, fmt)
        for e in EXPERIMENTS
        for k, fmt in (
            ("rate_Hz", "{:g}"),
            ("bytes_per_s", "{:.0f}"),
            ("link_percent", "{:.0f}"),
            ("runs", "{:.0f}"),
        )
    ),
    _n("experiments.link_bytes_per_s", "experiments", "link/bytes_per_s", 1.0, "{:,.0f}"),
    _n(
        "experiments.full_rate_bytes_per_s",
        "experiments",
        "link/full_rate_bytes_per_s",
        1.0,
        "{:,.0f}",
    ),
    _n("experiments.volume.kB_per_s", "experiments", "volume/bytes_per_s", 1e-3, "{:.0f}"),
    *(
        Number(f"target.experiments.{k}", "target", path, 1.0, "{:.0f}", 0.0)
        for k, path in TARGET_EXPERIMENTS
    ),
    # docs/commissioning.md: the default schedule's time on the rig over four seeds
    *(
        _n(f"rig.{e}.{s}_s", "rig_times", f"rig/{e}/duration_s/{s}", 1.0, "{:.0f}")
        for e in EXPERIMENTS
        for s in ("min", "max")
    ),
    _n("rig.area.ramp_min_s", "rig_times", "rig/area/ramp_min_s/min", 1.0, "{:.0f}"),
    _n("rig.area.ramp_max_s", "rig_times", "rig/area/ramp_max_s/max", 1.0, "{:.0f}"),
    _n("rig.total.min_s", "rig_times", "rig/rig_time_s/min", 1.0, "{:.0f}"),
    _n("rig.total.max_s", "rig_times", "rig/rig_time_s/max", 1.0, "{:.0f}"),
    _n("rig.total.max_min", "rig_times", "rig/rig_time_s/max", 1 / 60, "{:.0f}"),
    _n("rig.operator_steps", "rig_times", "rig/operator_steps", 1.0, "{:.0f}"),
    _n("rig_short.total.min", "rig_times_short", "rig/rig_time_s/max", 1 / 60, "{:.0f}"),
    # docs/embedded.md: the lean law's floor by operation count (benchmarks.step_floor)
    *(
        _n(f"floor.{row}.{col}", "step_floor", f"rows/{row}/{col}", 1.0, "{:.0f}")
        for row, cols in (
            ("add", ("ops", "floor")),
            ("mul", ("ops", "fused", "floor")),
            ("compare", ("ops", "floor")),
            ("minmax", ("ops", "floor")),
            ("select", ("ops", "floor")),
            ("fabs_neg", ("ops", "floor")),
            ("div_sqrt", ("ops", "div", "sqrt", "floor")),
            ("logic", ("ops", "floor")),
            ("other", ("ops", "floor")),
            ("reads", ("ops", "floor")),
            ("stores", ("ops", "floor")),
        )
        for col in cols
    ),
    _n("floor.runtime", "step_floor", "runtime", 1.0, "{:.0f}"),
    _n("floor.total", "step_floor", "floor_every_sample", 1.0, "{:.0f}"),
    _n("floor.guarded_ops", "step_floor", "guarded_ops_total", 1.0, "{:.0f}"),
    _n("floor.step", "step_floor", "floor_step", 1.0, "{:.0f}"),
    _n("floor.shared_reads", "step_floor", "shared_reads", 1.0, "{:.0f}"),
    *(
        _n(f"floor.governor.{k}", "step_floor", f"governor/{k}", 1.0, "{:.0f}")
        for k in ("ops", "reads", "floor", "guarded_ops")
    ),
    *(
        _n(f"floor.ideal.{k}", "step_floor", f"memory_ideal/{k}", 1.0, "{:.0f}")
        for k in ("law", "governor", "step", "governor_tracker", "guarded")
    ),
    # docs/embedded.md: the step specialised to its usual decisions (benchmarks.step_fastpath)
    *(
        _n(f"fastpath.{k}.{part}", "step_fastpath", f"{k}/{part}", 1.0, "{:,.0f}")
        for k in ("fixed", "guard_terms")
        for part in ("law", "governor")
    ),
    *(
        _n(f"fastpath.ops.{part}.{k}", "step_fastpath", f"operations/{part}/{k}", 1.0, "{:,.0f}")
        for part in ("law", "governor")
        for k in ("today", "fast", "guard")
    ),
    *(
        _n(f"fastpath.{v}.{fn}", "step_fastpath", f"{v}/parts/{part}", 1.0, "{:,.0f}")
        for v in ("today", "fast")
        for fn, part in (("ref_governor", "governor"), ("ctrl_update", "pam_kernel_ctrl_update"))
    ),
    *(
        _n(f"fastpath.{v}.median", "step_fastpath", f"{v}/median", 1.0, "{:,.0f}")
        for v in ("today", "fast")
    ),
    _n("fastpath.samples", "step_fastpath", "agreement/law/samples", 1.0, "{:,.0f}"),
    _n("fastpath.held", "step_fastpath", "agreement/law/held", 1.0, "{:,.0f}"),
    # docs/embedded.md: what each part of the step costs (benchmarks.step_ablation)
    *(
        _n(f"ablation.{v}.{k}", "step_ablation", f"{v}/{k}", 1.0, "{:,.0f}")
        for v in ABLATIONS
        for k in ("median", "saves", "every_path_max", "stack_B", "floor_memory_ideal")
    ),
    # docs/reference-parameters.md: the figures that follow from params/reference_rig.toml
    *(_n(f"refrig.{k}", "reference_rig", path, scale, fmt) for k, path, scale, fmt in REFRIG),
)
