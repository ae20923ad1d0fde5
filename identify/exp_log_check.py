"""Whether a read log is a complete dataset, and what it shows of the session.

:func:`check_complete` turns the damage counts of :func:`pamgen.identify.exp_log.read_log` into
a :class:`~pamgen.identify.exp_log.LogError` (aborted, truncated, inconsistent sessions) or
named :class:`~pamgen.identify.exp_log.LogWarning` s (damaged bytes, lost or repeated records,
runs with gaps); :func:`experiment_spans` gives each experiment's time on the rig.
"""

from __future__ import annotations

from pamgen.identify.exp_log import LogError, LogFile, exp_name, warn
from pamgen.model import experiment_log as lg
from pamgen.model.experiment_log import EXPERIMENTS
from pamgen.model.signals import START_BITS, STATUS_BITS


def _bit_names(value: float, bits: tuple[tuple[str, int, str], ...]) -> str:
    """The names of the bits set in ``value`` (a bit field logged as a real), ``|``-joined."""
    v = int(value) if value == value and 0 <= value < 2**32 else 0
    names = [n for n, bit, _ in bits if v & bit]
    return " | ".join(names) if names else "none"


def abort_text(code: int, value: float, limit: float) -> str:
    """What an ABORT record says: its reason, and its value and limit (bit fields by name).

    Parameters
    ----------
    code : int
        The abort reason (:data:`pamgen.model.experiment_log.ABORTS`).
    value, limit : float
        The record's two reals: for ``start`` the ``PAM_START_*`` bits and the pressure
        reading (Pa), for ``supervision`` and ``controller`` the controller's status bits
        (``supervision``: and the position, m); else the value and the limit it broke.

    Returns
    -------
    str
        One sentence.
    """
    name, reason = next(((n, t) for n, (c, t) in lg.ABORTS.items() if c == code), ("", "unknown"))
    if name == "start":
        return (
            f"{reason} (refused: {_bit_names(value, START_BITS)}; pressure reading {limit:.6g} Pa)"
        )
    if name == "supervision":
        return f"{reason} (status {_bit_names(value, STATUS_BITS)}; at z = {limit:.6g} m)"
    if name == "controller":
        return f"{reason} (status {_bit_names(value, STATUS_BITS)})"
    return f"{reason} (value {value:.6g}, limit {limit:.6g})"


def check_complete(log: LogFile, partial: bool = False) -> list[str]:
    """Raise for a log that is not a complete dataset; warn about its gaps.

    Parameters
    ----------
    log : LogFile
        From :func:`read_log`.
    partial : bool
        Accept an aborted or truncated log: its complete runs are used (with warnings).

    Returns
    -------
    list of str
        The warnings issued (:class:`LogWarning`).

    Raises
    ------
    LogError
        An aborted or truncated log (unless ``partial``), sessions of different schedules or
        parameter files, or a log version this reader does not know.
    """
    p, notes = log.path, []
    s0 = log.sessions[0]
    for s in log.sessions:
        if s.format_version != lg.FORMAT_VERSION:
            raise LogError(
                p, f"log format version {s.format_version}, this reader knows {lg.FORMAT_VERSION}"
            )
        if (s.schedule_digest, s.params_digest, s.period_us) != (
            s0.schedule_digest,
            s0.params_digest,
            s0.period_us,
        ):
            raise LogError(
                p,
                "its sessions come from different schedules or parameter files "
                f"(schedule {s0.schedule_digest} / {s.schedule_digest})",
            )
    open_runs = [r for r in log.runs if not r.complete]
    where = ""
    if open_runs:
        r = open_runs[-1]
        where = f" in {r.describe()} (step {r.step}) after {len(r.index)} samples"
    if log.aborted is not None:
        a = log.aborted
        text = (
            f"the experiments aborted in step {a['step']:g} ({exp_name(int(a['experiment']))}"
            f", run {a['run']:g}): {abort_text(int(a['code']), a['a'], a['b'])}"
        )
        if not partial:
            raise LogError(p, text + "; --partial uses the runs completed before it")
        notes.append(warn(p, text + "; the completed runs are used"))
    elif not log.ended:
        text = (
            f"truncated: the log ends{where or ' between runs'} before the program's end "
            f"record ({log.truncated_tail} bytes of a last record)"
        )
        if not partial:
            raise LogError(p, text + "; --partial uses the runs completed before it")
        notes.append(warn(p, text + "; the completed runs are used"))
    for r in open_runs:  # the last one of an unfinished log is where it stopped (said above)
        if log.ended or r is not open_runs[-1]:
            notes.append(
                warn(
                    p,
                    f"{r.describe()}: no end record (damaged): its "
                    f"{len(r.index)} samples are not used",
                )
            )
    if log.damaged_bytes:
        at = ", ".join(str(x) for x in log.damaged_at[:5])
        notes.append(
            warn(
                p,
                f"{log.damaged_bytes} damaged byte(s) skipped (CRC or framing) at "
                f"offset(s) {at}{', ...' if len(log.damaged_at) > 5 else ''}",
            )
        )
    if log.lost_records:
        notes.append(warn(p, f"{log.lost_records} record(s) lost (gaps in the sequence numbers)"))
    if log.duplicates:
        notes.append(warn(p, f"{log.duplicates} record(s) sent twice: each read once"))
    if log.orphan_samples:
        notes.append(
            warn(
                p,
                f"{log.orphan_samples} sample(s) outside any run dropped (their "
                "run's header was lost)",
            )
        )
    for r in log.runs:
        if r.complete and r.n_lost:
            notes.append(
                warn(
                    p,
                    f"{r.describe()}: {r.n_lost} of {r.n_expected} samples lost; "
                    "written as missing cells",
                )
            )
    return notes


def experiment_spans(log: LogFile) -> dict[str, dict[str, float]]:
    """How long each experiment took on the rig, from its records.

    Returns
    -------
    dict
        Experiment -> ``{"start_s", "end_s", "duration_s", "runs", "operator_steps"}``: from
        its first record to the first record of the next experiment (or the program's end),
        operator waits included.
    """
    period = log.period_s
    marks: list[tuple[int, str]] = [(r.start_tick, r.experiment) for r in log.runs]
    marks += [
        (int(ev["tick"]), exp_name(int(ev["experiment"])))
        for kind, ev in log.events
        if kind in ("operator", "operator_ack", "edge")
    ]
    end = max(
        (int(ev["tick"]) for kind, ev in log.events if kind in ("end", "abort")),
        default=max((t for t, _ in marks), default=0),
    )
    out: dict[str, dict[str, float]] = {}
    for e in EXPERIMENTS:
        ticks = [t for t, x in marks if x == e]
        if not ticks:
            continue
        later = [t for t, x in marks if t > max(ticks) and x != e]
        stop = min(later) if later else end
        out[e] = {
            "start_s": min(ticks) * period,
            "end_s": stop * period,
            "duration_s": (stop - min(ticks)) * period,
            "runs": float(sum(1 for r in log.runs if r.experiment == e)),
            "operator_steps": float(
                sum(
                    1
                    for k, ev in log.events
                    if k == "operator" and exp_name(int(ev["experiment"])) == e
                )
            ),
        }
    return out
