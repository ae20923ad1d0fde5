"""``pamgen experiments``: the identification experiments of a parameter file, as C99.

The experiment file (:mod:`pamgen.model.experiment_file`) is validated against the parameter
file and unrolled into the program (:mod:`pamgen.model.experiment_program`); the program, its
settings, the printed limits kernel (:mod:`pamgen.codegen.experiment_specs`) and the
hand-written interpreter (``codegen/runtime/experiments_runtime.c``) are rendered into
``<prefix>_experiments.h`` and ``.c``.  ``schedule.toml`` (every key resolved) and
``program.md`` (every step, the logging rates and what they need of the link) go beside them,
and MANIFEST.json records the inputs' digests.  The output directory is its own and is
replaced as one transaction, as ``pamgen generate``'s (:mod:`pamgen.codegen.outdir_write`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from importlib import metadata
from pathlib import Path

import jinja2

from pamgen.codegen.api_version import API_VERSION, api_version_string
from pamgen.codegen.cformat import check_columns, format_c
from pamgen.codegen.experiment_specs import limits_spec, runtime_specs
from pamgen.codegen.generate import GENERATION_LAYERS, source_digest
from pamgen.codegen.kernels import Naming, emit_kernel
from pamgen.codegen.outdir import check_replaceable
from pamgen.codegen.outdir_write import output_path, write_output
from pamgen.codegen.printer import c_literal
from pamgen.codegen.runtime_c import prefixed, runtime_source
from pamgen.core.resources import logical_name
from pamgen.model import experiment_log as lg
from pamgen.model.experiment_file import EXPERIMENTS, Schedule, load_schedule
from pamgen.model.experiment_program import ASKS, OPS, STEP_FIELDS, Step, build_program
from pamgen.model.experiment_rules import link_bytes_per_s, log_bytes_per_s
from pamgen.model.param_io import parse_params, read_limited
from pamgen.model.parameters import RigParams

GENERATOR = "pamgen experiments"
#: longest log output of one sample, bytes (the largest records a sample can write together)
LOG_MAX = 160
#: filter settling before a creep's baseline, s; rise that counts as lift-off, m; how long a
#: vent or charge condition must hold, s
SETTLE_S, LIFT_DETECT_M, HOLD_S = 0.2, 0.002, 0.3
#: a creep's flow must persist this long, s
CONFIRM_S = 0.05
_INT_FIELDS = {"op", "experiment", "ask", "direction", "run", "log_every", "min_ticks", "max_ticks"}


def _env() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("pamgen.codegen", "templates"),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def _step_init(s: Step, P: str) -> str:
    codes = {
        "op": OPS[s.op][0],
        "experiment": EXPERIMENTS.index(s.experiment) if s.experiment in EXPERIMENTS else 4,
        "ask": ASKS[s.ask],
    }
    vals = []
    for name in STEP_FIELDS:
        v = codes.get(name, getattr(s, name))
        vals.append(
            f"{int(v)}{'' if name == 'direction' else 'u'}"
            if name in _INT_FIELDS
            else c_literal(float(v), P)
        )
    return ", ".join(vals)


def _config(s: Schedule, params: RigParams, raw: bytes, rig: str, P: str) -> list[tuple[str, str]]:
    c, lim, ts = s["creep"], s["limits"], params.controller.sample_period_s
    v, g = params.valve, params.gas

    def r(x: float) -> str:
        return c_literal(float(x), P)

    def t(x: float) -> str:
        return f"{int(round(x / ts))}u"

    def digest(h: str) -> str:
        return "{" + ", ".join(f"0x{h[i : i + 2]}u" for i in range(0, 16, 2)) + "}"

    name = rig.encode("ascii", "replace")[: lg.RIG_NAME_LEN - 1].decode("ascii")
    return [
        (r(v.zero_shift_V), "u_zero_V"),
        (r(v.deadzone_halfwidth_V), "u_half_V"),
        (r(g.ambient_pressure_Pa), "p0_Pa"),
        (r(g.supply_pressure_Pa), "ps_Pa"),
        (r(ts), "period_s"),
        (r(c["filter_bandwidth_rad_per_s"]), "rate_bandwidth_rad_per_s"),
        (r(c["threshold_Pa_per_s"]), "threshold_Pa_per_s"),
        (r(c["rate_V_per_s"]), "creep_rate_V_per_s"),
        (r(c["doubt"]), "doubt"),
        (r(LIFT_DETECT_M), "lift_detect_m"),
        (r(lim["pressure_abort_Pa"]), "p_abort_Pa"),
        (r(lim["z_abort_low_m"]), "z_abort_low_m"),
        (r(lim["z_abort_high_m"]), "z_abort_high_m"),
        (r(lim["tracking_abort_m"]), "tracking_abort_m"),
        (r(lim["start_hold_band"]), "start_hold_band"),
        (r(lim["flow_uncertainty"]), "flow_uncertainty"),
        (r(lim["pressure_drift_Pa_per_s"]), "pressure_drift_Pa_per_s"),
        (r(lim["jerk_uncertainty_m_per_s3"]), "jerk_uncertainty_m_per_s3"),
        (t(SETTLE_S), "settle_ticks"),
        (t(c["baseline_s"]), "baseline_ticks"),
        (t(HOLD_S), "hold_ticks"),
        (t(CONFIRM_S), "confirm_ticks"),
        (t(lim["operator_timeout_s"]), "operator_timeout_ticks"),
        (digest(s.digest()), "schedule_digest"),
        (digest(hashlib.sha256(raw).hexdigest()), "params_digest"),
        ('"' + name.replace("\\", "/").replace('"', "'") + '"', "rig"),
    ]


def render_experiments(
    params_path: str | Path, experiments_path: str | Path | None, prefix: str = "pam"
) -> tuple[dict[str, str], Schedule, list[Step]]:
    """Every file of the output, MANIFEST.json included, in memory.

    Parameters
    ----------
    params_path : str or Path
        Parameter file (the rig, the defaults, the controller of the friction moves).
    experiments_path : str, Path or None
        Experiment file (None: every default).
    prefix : str
        C symbol prefix (the controller's).

    Returns
    -------
    tuple
        (files, the schedule, the program).

    Raises
    ------
    ParameterError, ExperimentFileError
        An invalid parameter or experiment file.
    """
    nm = Naming(prefix)
    raw = read_limited(Path(params_path))
    params = parse_params(raw, str(params_path))
    sched = load_schedule(experiments_path, params)
    program = build_program(sched, params)
    rig = logical_name(Path(params_path))
    sched_name = logical_name(Path(experiments_path)) if experiments_path else "<defaults>"
    fns = runtime_specs(nm)
    limits = emit_kernel(limits_spec(nm), nm)
    limits = dataclasses.replace(limits, doc_lines=tuple(prefixed(x, nm) for x in limits.doc_lines))
    ctx = {
        "p": nm.p,
        "P": nm.P,
        "real": nm.real,
        "banner_source": f"pamgen experiments (model/, codegen/) from {rig} and {sched_name}",
        "order": ", ".join(f"{i + 1}. {e}" for i, e in enumerate(EXPERIMENTS)),
        "api_major": API_VERSION[0],
        "format_version": lg.FORMAT_VERSION,
        "n_steps": len(program),
        "log_max": LOG_MAX,
        "rig_len": lg.RIG_NAME_LEN,
        "experiments": [(e, i) for i, e in enumerate(EXPERIMENTS)],
        "n_experiments": len(EXPERIMENTS),
        "ops": [(n, code, doc) for n, (code, doc) in OPS.items()],
        "asks": list(ASKS.items()),
        "aborts": [(n, code) for n, (code, _) in lg.ABORTS.items()],
        "records": [
            (n, code, length)
            for n, (code, length) in lg.RECORDS.items()
            if n in ("session", "run_begin", "run_end", "sample")
        ]
        + [
            (n, code, None)
            for n, (code, _) in lg.RECORDS.items()
            if n not in ("session", "run_begin", "run_end", "sample")
        ],
        "event_len": lg.EVENT.size,
        "sample_bytes": lg.SAMPLE_BYTES,
        "z_lsb": repr(lg.Z_LSB_M),
        "p_lsb": repr(lg.P_LSB_PA),
        "u_lsb": repr(lg.U_LSB_V),
        "runtime": [
            SimpleFn(fn.signature(nm), [prefixed(x, nm) for x in fn.doc_lines()])
            for fn in fns.values()
        ],
        "kernels": {"limits": limits},
        "program": [{"note": s.note, "init": _step_init(s, nm.P)} for s in program],
        "config": _config(sched, params, raw, rig, nm.P),
        "schedule_name": sched_name,
        "schedule_sha": sched.digest()[:16],
        "runtime_source": runtime_source("experiments_runtime.c", nm, fns),
    }
    env = _env()
    files = {}
    for tpl, name in (
        ("experiments.h.jinja", f"{prefix}_experiments.h"),
        ("experiments.c.jinja", f"{prefix}_experiments.c"),
    ):
        text = env.get_template(tpl).render({**ctx, "template": tpl})
        files[name] = check_columns(name, format_c(text))
    files["schedule.toml"] = sched.to_toml()
    files["program.md"] = program_summary(sched, params, program, rig)
    manifest = {
        "generator": GENERATOR,
        "params_file": rig,
        "params_sha256": hashlib.sha256(raw).hexdigest(),
        "experiments_file": sched_name,
        "schedule_sha256": sched.digest(),
        **{f"{layer}_source_sha256": source_digest(layer) for layer in GENERATION_LAYERS},
        "versions": {pkg: metadata.version(pkg) for pkg in ("pamgen", "casadi", "jinja2")},
        "api_version": api_version_string(),
        "prefix": prefix,
        "log_format_version": lg.FORMAT_VERSION,
        "files": {n: hashlib.sha256(t.encode()).hexdigest() for n, t in sorted(files.items())},
    }
    files["MANIFEST.json"] = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    return files, sched, program


@dataclasses.dataclass(frozen=True)
class SimpleFn:
    """A runtime function for the header: prototype and doc lines."""

    signature: str
    doc_lines: list[str]


def program_summary(s: Schedule, params: RigParams, program: list[Step], rig: str) -> str:
    """``program.md``: the logging rates against the link, then every step."""
    link = link_bytes_per_s(s["log"]["link_baud"])
    lines = [
        f"# Identification experiments of {rig}",
        "",
        f"Schedule SHA-256 {s.digest()[:16]}; loop rate {1 / params.controller.sample_period_s:g}"
        f" Hz; log link {s['log']['link_baud']} baud = {link:g} B/s (8N1); sample record "
        f"{lg.SAMPLE_BYTES} bytes.",
        "",
        "| experiment | runs | log rate (Hz) | B/s | of the link |",
        "|---|---|---|---|---|",
    ]
    for e in EXPERIMENTS:
        if not s[e]["enabled"]:
            continue
        runs = sum(1 for st in program if st.experiment == e and st.run)
        rate = s[e]["log_rate_Hz"]
        bps = log_bytes_per_s(rate)
        lines.append(f"| {e} | {runs} | {rate:g} | {bps:g} | {100 * bps / link:.0f} % |")
    lines += ["", "| step | experiment | operation | what |", "|---|---|---|---|"]
    lines += [f"| {i} | {st.experiment} | {st.op} | {st.note} |" for i, st in enumerate(program)]
    return "\n".join(lines) + "\n"


def write_experiments(
    params_path: str | Path,
    experiments_path: str | Path | None,
    out_dir: str | Path,
    prefix: str = "pam",
    force: bool = False,
) -> tuple[Schedule, list[Step]]:
    """Render and atomically replace ``out_dir`` (its own directory, its own MANIFEST).

    Raises
    ------
    ParameterError, ExperimentFileError
        Invalid inputs (nothing written).
    OutputError
        ``out_dir`` holds files pamgen did not write, or an OS error (nothing replaced).
    """
    out = output_path(out_dir)
    check_replaceable(out, (GENERATOR,), GENERATOR, force)
    files, sched, program = render_experiments(params_path, experiments_path, prefix)
    manifest_text = files.pop("MANIFEST.json")
    write_output(out, manifest_text, files, GENERATOR, GENERATOR, force)
    return sched, program
