"""``pamgen log2data``: the log of the generated experiments to the data directory identify reads.

Each log is framed and checked (:mod:`pamgen.identify.exp_log`): a damaged or truncated log is
an error or a named warning, never a silently partial dataset.  The runs become the CSV files of
docs/identification.md (written by :func:`pamgen.identify.io.write_csv`): ``valve.csv``,
``area.csv`` and ``friction.csv`` sample by sample (a lost sample is a row of missing cells,
which ``pamgen identify`` drops with its own warning), ``volume.csv`` one point per clamped
fill against the vessel fill at the same voltage (:mod:`pamgen.identify.exp_volume`).  Every
file's comments give the rig, the date, the schedule and the log.  The directory is replaced as
one transaction (:mod:`pamgen.codegen.outdir_write`) with its own MANIFEST.json.

Several logs (a session resumed after an abort) are combined: each experiment's runs come from
the last session that completed any run of it.
"""

from __future__ import annotations

import datetime
import hashlib
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pamgen.codegen.outdir import check_replaceable
from pamgen.codegen.outdir_write import output_path, write_output
from pamgen.identify.exp_log import LogError, LogFile, Run, read_log, warn
from pamgen.identify.exp_log_check import check_complete
from pamgen.identify.exp_volume import MAX_SPREAD, ClampedVolume, VolumeError, clamped_volume
from pamgen.identify.io import write_csv
from pamgen.model.experiment_log import EXPERIMENTS
from pamgen.model.param_io import parse_params, read_limited

GENERATOR = "pamgen log2data"
MOTION = ("run", "t_s", "z_m", "p_Pa", "load_kg")
MOTION_FMT = ("%d", "%.4f", "%.6f", "%.1f", "%.1f")
VALVE = ("run", "t_s", "U_V", "p_Pa", "V_vessel_m3")
VALVE_FMT = ("%d", "%.4f", "%.4f", "%.1f", "%.6g")
#: two voltages are the same run's when closer than this, V (the log stores float32)
SAME_VOLTAGE_V = 1.0e-4


@dataclass
class DataSet:
    """What :func:`log_to_data` wrote.

    Attributes
    ----------
    out : Path
        The data directory.
    rows : dict of str to int
        File name to data rows.
    volumes : list of ClampedVolume
        The volume points.
    notes : list of str
        Warnings.
    rig, schedule : str
        The rig's name and the schedule's digest (from the log).
    """

    out: Path
    rows: dict[str, int] = field(default_factory=dict)
    volumes: list[ClampedVolume] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    rig: str = ""
    schedule: str = ""


def _select(logs: list[LogFile]) -> dict[str, list[Run]]:
    """Each experiment's complete runs (not aborted), from the last session that completed any."""
    out: dict[str, list[Run]] = {}
    for e in EXPERIMENTS:
        found: list[Run] = []
        for log in logs:
            for s in range(len(log.sessions)):
                runs = [r for r in log.runs if r.session == s and r.experiment == e and r.usable]
                if runs:
                    found = runs
        out[e] = found
    return out


def _describe(runs: dict[str, list[Run]]) -> dict[str, str]:
    """One comment line per experiment: the schedule as the log shows it."""

    def nums(xs: Sequence[float], fmt: str = "{:g}") -> str:
        return ", ".join(fmt.format(x) for x in dict.fromkeys(xs))

    d = {}
    if runs["valve"]:
        r = runs["valve"]
        d["valve"] = (
            f"valve: {len(r)} runs into a {r[0].vessel_m3 * 1e3:g} L vessel at "
            f"{nums([round(x.u_V, 4) for x in r])} V, logged every {r[0].log_every} "
            "samples"
        )
    if runs["volume"]:
        r = runs["volume"]
        d["volume"] = (
            f"volume: {len(r)} clamped fills at {r[0].u_V:.4g} V, clamp positions "
            f"{nums([round(x.z_end_m, 4) for x in r])} m"
        )
    if runs["area"]:
        r = runs["area"]
        d["area"] = (
            f"area: {len(r)} slow ramps up and down at loads "
            f"{nums([x.load_kg for x in r])} kg, {r[0].u_V:g} V beyond the dead-zone "
            f"edge found, logged every {r[0].log_every} samples"
        )
    if runs["friction"]:
        r = runs["friction"]
        d["friction"] = (
            f"friction: {len(r)} closed-loop moves at "
            f"{nums([round(x.speed_m_per_s, 4) for x in r])} m/s, loads "
            f"{nums([x.load_kg for x in r])} kg, logged every {r[0].log_every} "
            "samples"
        )
    return d


def _csv_text(
    header: Sequence[str], rows: list[tuple[float, ...]], comments: list[str], fmt: Sequence[str]
) -> str:
    buf = io.StringIO()
    write_csv(buf, header, rows, comments, fmt)
    return buf.getvalue()


def _volumes(
    runs: dict[str, list[Run]], chi: float, period: float, src: Path
) -> list[ClampedVolume]:
    refs = [r for r in runs["valve"] if r.direction > 0]
    out = []
    for r in runs["volume"]:
        ref = [v for v in refs if abs(v.u_V - r.u_V) < SAME_VOLTAGE_V]
        if not ref:
            raise LogError(
                src,
                f"{r.describe()}: no vessel fill at {r.u_V:.4g} V in the log: the "
                "volume is measured against the valve experiment's run",
            )
        m, v = r.columns(period), ref[-1].columns(period)
        try:
            out.append(
                clamped_volume(
                    m["t_s"], m["p_Pa"], m["z_m"], v["t_s"], v["p_Pa"], ref[-1].vessel_m3, chi
                )
            )
        except VolumeError as exc:
            raise LogError(src, f"{r.describe()}: {exc}") from None
    return out


def log_to_data(
    logs: Sequence[str | Path],
    out_dir: str | Path,
    params_path: str | Path,
    date: str | None = None,
    partial: bool = False,
    strict: bool = False,
    force: bool = False,
) -> DataSet:
    """Turn experiment logs into a data directory for ``pamgen identify``.

    Parameters
    ----------
    logs : sequence of str or Path
        The log files, in the order they were made.
    out_dir : str or Path
        The data directory (replaced as a whole).
    params_path : str or Path
        The parameter file the experiments were generated from (checked against the log's
        digest; its polytropic exponent gives the volumes).
    date : str, optional
        The date of the experiments for the comments (default: the first log's modification
        time, UTC).
    partial : bool
        Accept aborted or truncated logs (their complete runs, with warnings).
    strict : bool
        Any warning is an error.
    force : bool
        Replace the directory even if its files were edited.

    Returns
    -------
    DataSet
        What was written.

    Raises
    ------
    LogError
        An unusable log (see :func:`pamgen.identify.exp_log.check_complete`), one made with
        another parameter file, or (``strict``) any warning.
    """
    out = output_path(out_dir)
    check_replaceable(out, (GENERATOR,), GENERATOR, force)
    raw = read_limited(Path(params_path))
    params = parse_params(raw, str(params_path))
    digest = hashlib.sha256(raw).hexdigest()
    files = [read_log(p) for p in logs]
    notes: list[str] = []
    for log in files:
        notes += check_complete(log, partial)
        if log.sessions[0].params_digest != digest[:16]:
            raise LogError(
                log.path,
                f"was made by experiments generated from another parameter "
                f"file (SHA-256 {log.sessions[0].params_digest}..., "
                f"{params_path} is {digest[:16]}...)",
            )
    s0 = files[0].sessions[0]
    period = files[0].period_s
    runs = _select(files)
    src = files[0].path
    when = date or datetime.datetime.fromtimestamp(src.stat().st_mtime, datetime.UTC).strftime(
        "%Y-%m-%d %H:%M UTC (the log's file time)"
    )
    log_lines = [
        f"{f.path.name}: {f.n_bytes} bytes, SHA-256 "
        f"{hashlib.sha256(f.path.read_bytes()).hexdigest()[:16]}"
        for f in files
    ]
    head = [
        f"rig: {s0.rig} (parameter file SHA-256 {s0.params_digest}...)",
        f"date: {when}",
        f"schedule: SHA-256 {s0.schedule_digest}... (pamgen experiments), sample period "
        f"{s0.period_us} us",
        *(f"log: {x}" for x in log_lines),
        "written by pamgen log2data from the log of the generated experiments",
    ]
    desc = _describe(runs)
    texts: dict[str, str] = {}
    data = DataSet(out, rig=s0.rig, schedule=s0.schedule_digest)
    for exp, name, header, fmt in (
        ("valve", "valve.csv", VALVE, VALVE_FMT),
        ("area", "area.csv", MOTION, MOTION_FMT),
        ("friction", "friction.csv", MOTION, MOTION_FMT),
    ):
        rows: list[tuple[float, ...]] = []
        for r in runs[exp]:
            c = r.columns(period)
            if exp == "valve":
                rows += [
                    (r.run, t, r.u_V, p, r.vessel_m3)
                    for t, p in zip(c["t_s"], c["p_Pa"], strict=True)
                ]
            else:
                rows += [
                    (r.run, t, z, p, r.load_kg)
                    for t, z, p in zip(c["t_s"], c["z_m"], c["p_Pa"], strict=True)
                ]
        if rows:
            texts[name] = _csv_text(header, rows, head + [desc[exp]], fmt)
            data.rows[name] = len(rows)
    if runs["volume"]:
        data.volumes = _volumes(runs, params.gas.polytropic_exponent, period, src)
        for r, v in zip(runs["volume"], data.volumes, strict=True):
            if v.spread > MAX_SPREAD:
                notes.append(
                    warn(
                        src,
                        f"{r.describe()}: the volume ratio varies by "
                        f"{100 * v.spread:.1f} % over the pressures compared "
                        "(a leaking clamp, heat exchange?)",
                    )
                )
        rows = [(v.z_m, v.V_m3) for v in data.volumes]
        texts["volume.csv"] = _csv_text(
            ("z_m", "V_m3"),
            rows,
            head
            + [
                desc["volume"],
                f"V = chi V_vessel (dp/dt)_vessel / (dp/dt)_clamped at equal "
                f"p, chi = {params.gas.polytropic_exponent:g} "
                "(gas.polytropic_exponent)",
            ],
            ("%.6f", "%.9e"),
        )
        data.rows["volume.csv"] = len(rows)
    missing = [e for e in ("area", "valve", "volume") if not runs[e]]
    if missing:
        notes.append(
            warn(
                src, f"no complete {', '.join(missing)} run in the log: pamgen identify needs them"
            )
        )
    data.notes = notes
    if strict and notes:
        raise LogError(src, "--strict: " + "; ".join(n.split(": ", 1)[-1] for n in notes))
    manifest = {
        "generator": GENERATOR,
        "params_file": str(params_path),
        "params_sha256": digest,
        "schedule_sha256_prefix": s0.schedule_digest,
        "logs": log_lines,
        "files": {n: hashlib.sha256(t.encode()).hexdigest() for n, t in sorted(texts.items())},
    }
    write_output(
        out,
        json.dumps(manifest, indent=2, sort_keys=True) + "\n",
        texts,
        GENERATOR,
        GENERATOR,
        force,
    )
    return data
