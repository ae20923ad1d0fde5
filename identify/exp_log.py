"""Read the binary log of the generated experiments (format: :mod:`pamgen.model.experiment_log`).

The reader frames the byte stream record by record: a record counts only with its sync byte, a
known type and length and a matching CRC; anything else is skipped byte by byte until the next
record that checks (resynchronisation), and counted as damaged.  The sequence numbers show the
records lost between two good ones; within a run each sample's index modulo 256 places it, so a
lost sample leaves a gap at the right time.  Nothing is dropped silently: :class:`LogFile` keeps
every count, and :func:`check_complete` turns them into a :class:`LogError` (the log is unusable
or incomplete) or :class:`LogWarning` s (the dataset has gaps, each named by experiment, run and
count).
"""

from __future__ import annotations

import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pamgen.identify.io import IdentificationError, IdentificationWarning
from pamgen.model import experiment_log as lg
from pamgen.model.experiment_log import EXPERIMENTS

#: largest log read, bytes (the default schedule logs about 1.6 MB)
MAX_LOG_BYTES = 1 << 30
_LENGTHS = {code: length for code, length in (v for v in lg.RECORDS.values())}


class LogError(IdentificationError):
    """A log that cannot be turned into a dataset: names the file and the problem."""


class LogWarning(IdentificationWarning):
    """A usable log with gaps (damaged bytes, lost records or samples)."""


def warn(source: str | Path, message: str) -> str:
    """Issue a :class:`LogWarning` ``"<source>: <message>"`` and return its text."""
    text = f"{source}: {message}"
    warnings.warn(text, LogWarning, stacklevel=3)
    return text


@dataclass
class Run:
    """One logged run: its header and its samples (NaN where a sample was lost)."""

    experiment: str
    run: int
    step: int
    direction: int
    log_every: int
    start_tick: int
    u_V: float
    load_kg: float
    vessel_m3: float
    speed_m_per_s: float
    z_end_m: float
    index: list[int] = field(default_factory=list)
    z_m: list[float] = field(default_factory=list)
    p_Pa: list[float] = field(default_factory=list)
    u_cmd_V: list[float] = field(default_factory=list)
    flags: list[int] = field(default_factory=list)
    n_expected: int | None = None
    end_reason: str | None = None
    session: int = 0

    @property
    def complete(self) -> bool:
        """The run's end record was read."""
        return self.n_expected is not None

    @property
    def usable(self) -> bool:
        """Its end record was read and the run was not aborted (its samples are data)."""
        return self.complete and self.end_reason != "aborted"

    @property
    def n_lost(self) -> int:
        """Samples missing (the end record's count minus those read)."""
        return (self.n_expected - len(self.index)) if self.n_expected is not None else 0

    def columns(self, period_s: float) -> dict[str, np.ndarray]:
        """``t_s``, ``z_m``, ``p_Pa``, ``u_V`` on the full sample grid, NaN where lost."""
        n = (
            self.n_expected
            if self.n_expected is not None
            else (self.index[-1] + 1 if self.index else 0)
        )
        out = {k: np.full(n, np.nan) for k in ("z_m", "p_Pa", "u_V")}
        idx = np.array([i for i in self.index if i < n], int)
        keep = len(idx)
        out["z_m"][idx] = self.z_m[:keep]
        out["p_Pa"][idx] = self.p_Pa[:keep]
        out["u_V"][idx] = self.u_cmd_V[:keep]
        out["t_s"] = np.arange(n) * self.log_every * period_s
        return out

    def describe(self) -> str:
        """``area run 3`` style name."""
        return f"{self.experiment} run {self.run}"


@dataclass
class Session:
    """The SESSION record: what made the log."""

    format_version: int
    first_step: int
    n_steps: int
    period_us: int
    schedule_digest: str
    params_digest: str
    rig: str


@dataclass
class LogFile:
    """Everything read from one log file, counts of damage included."""

    path: Path
    sessions: list[Session] = field(default_factory=list)
    runs: list[Run] = field(default_factory=list)
    events: list[tuple[str, dict[str, float]]] = field(default_factory=list)
    n_bytes: int = 0
    n_records: int = 0
    damaged_bytes: int = 0
    damaged_at: list[int] = field(default_factory=list)
    lost_records: int = 0
    orphan_samples: int = 0
    truncated_tail: int = 0
    duplicates: int = 0
    aborted: dict[str, float] | None = None
    ended: bool = False

    @property
    def period_s(self) -> float:
        """Sample period of the loop, s."""
        return self.sessions[0].period_us * 1e-6


def _event(payload: bytes) -> dict[str, float]:
    code, exp, step, run, tick, a, b = lg.EVENT.unpack(payload)
    return {"code": code, "experiment": exp, "step": step, "run": run, "tick": tick, "a": a, "b": b}


def exp_name(code: int) -> str:
    """The experiment of a record's code (``none`` beyond them)."""
    return EXPERIMENTS[code] if code < len(EXPERIMENTS) else "none"


def read_log(path: str | Path) -> LogFile:
    """Frame and decode a log file; damage is counted, not raised (see :func:`check_complete`).

    Parameters
    ----------
    path : str or Path
        The binary log.

    Returns
    -------
    LogFile
        Sessions, runs, events and the damage counts.

    Raises
    ------
    LogError
        The file cannot be read, or holds no session record.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise LogError(p, f"cannot be read: {exc.strerror or exc}") from exc
    if len(data) > MAX_LOG_BYTES:
        raise LogError(p, f"is {len(data)} bytes, larger than {MAX_LOG_BYTES}")
    log = LogFile(p, n_bytes=len(data))
    i, n, seq_next = 0, len(data), None
    run: Run | None = None
    last_payload = b""
    last_index = -1
    lost_since_sample = 0
    bad_start = None
    while i < n:
        rec = _frame(data, i)
        if rec is None:
            if n - i < lg.OVERHEAD + 1 or (data[i] == lg.SYNC and _incomplete(data, i)):
                log.truncated_tail = n - i
                break
            if bad_start is None:
                bad_start = i
                log.damaged_at.append(i)
            log.damaged_bytes += 1
            i += 1
            continue
        bad_start = None
        code, seq, payload = rec
        i += lg.OVERHEAD + len(payload)
        kind = lg.BY_CODE.get(code & 0xF0 if code >= lg.SAMPLE_TYPE else code)
        if seq_next is not None and seq == (seq_next - 1) & 0xFFFF and payload == last_payload:
            log.duplicates += 1  # a record sent twice (a retransmitting link): once is enough
            continue
        log.n_records += 1
        last_payload = payload
        if kind == "session":  # a new session numbers its records from 0
            seq_next = None
        if seq_next is not None and seq != seq_next:
            gap = (seq - seq_next) & 0xFFFF
            log.lost_records += gap
            lost_since_sample += gap
        seq_next = (seq + 1) & 0xFFFF
        if kind == "session":
            ver, first, nsteps, period, sd, pd, rig = lg.SESSION.unpack(payload)
            log.sessions.append(
                Session(
                    ver,
                    first,
                    nsteps,
                    period,
                    sd.hex(),
                    pd.hex(),
                    rig.rstrip(b"\0").decode("ascii", "replace"),
                )
            )
            run = None
        elif not log.sessions:
            continue  # before the first session: counted below as a missing start
        elif kind == "run_begin":
            exp, d, r, step, every, tick, u, m, vol, v, z = lg.RUN_BEGIN.unpack(payload)
            run = Run(
                exp_name(exp),
                r,
                step,
                {1: 1, 2: -1}.get(d, 0),
                every,
                tick,
                u,
                m,
                vol,
                v,
                z,
                session=len(log.sessions) - 1,
            )
            log.runs.append(run)
            last_index, lost_since_sample = -1, 0
        elif kind == "sample":
            if run is None or run.complete:
                log.orphan_samples += 1
                continue
            b, z, pp, u = lg.decode_sample(payload)
            k = (b - (last_index + 1)) % 256
            if lost_since_sample >= 256:  # the seq gap places it (all lost taken as samples)
                k += 256 * ((lost_since_sample - k) // 256)
            last_index += 1 + k
            lost_since_sample = 0
            run.index.append(last_index)
            run.z_m.append(z)
            run.p_Pa.append(pp)
            run.u_cmd_V.append(u)
            run.flags.append(code & 0x0F)
        elif kind == "run_end":
            r, count, reason, _ = lg.RUN_END.unpack(payload)
            if run is not None and run.run == r and not run.complete:
                run.n_expected = count
                run.end_reason = lg.END_REASONS.get(reason, "unknown")
        elif kind in ("operator", "operator_ack", "edge", "abort", "end"):
            ev = _event(payload)
            log.events.append((kind, ev))
            if kind == "abort":
                log.aborted = ev
            elif kind == "end":
                log.ended = True
    if not log.sessions:
        raise LogError(p, "holds no SESSION record: not an experiment log, or its start is lost")
    return log


def _incomplete(data: bytes, i: int) -> bool:
    """A plausible record header whose record runs past the end of the data (a truncated tail)."""
    if len(data) - i < lg.HEADER.size:
        return True
    _, code, length, _ = lg.HEADER.unpack_from(data, i)
    want = _LENGTHS.get(code & 0xF0 if code >= lg.SAMPLE_TYPE else code)
    return want == length and i + lg.OVERHEAD + length > len(data)


def _frame(data: bytes, i: int) -> tuple[int, int, bytes] | None:
    """(type, seq, payload) of a valid record at ``data[i]``, or None."""
    if data[i] != lg.SYNC or len(data) - i < lg.OVERHEAD:
        return None
    _, code, length, seq = lg.HEADER.unpack_from(data, i)
    want = _LENGTHS.get(code & 0xF0 if code >= lg.SAMPLE_TYPE else code)
    end = i + lg.HEADER.size + length
    if want != length or end + 2 > len(data):
        return None
    (crc,) = struct.unpack_from("<H", data, end)
    if crc != lg.crc16(data[i:end]):
        return None
    return code, seq, data[i + lg.HEADER.size : end]
