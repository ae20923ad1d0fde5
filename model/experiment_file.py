"""The experiment file: the schedule of the identification experiments, validated key by key.

A small TOML file (docs/experiments.md): one table per experiment (``[valve]``, ``[volume]``,
``[area]``, ``[friction]``) and three of settings (``[creep]``, ``[limits]``, ``[log]``).  Every
key is optional: its default is derived from the parameter file (:data:`KEYS` names the
derivation), so an empty file, or none, gives the paper's schedule for the rig of the
parameter file.  Each value is checked against its rule (:mod:`pamgen.core.toml_values`), then
the schedule as a whole against what the experiments and ``pamgen identify`` need
(:mod:`pamgen.model.experiment_rules`); every problem is reported at once, each naming its key.
The keys themselves are :mod:`pamgen.model.experiment_keys`.
"""

from __future__ import annotations

import difflib
import hashlib
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pamgen.core.toml_values import check_value
from pamgen.model.experiment_keys import EXPERIMENTS, KEYS, TABLES, Key, keys_markdown
from pamgen.model.experiment_rules import schedule_violations
from pamgen.model.param_errors import Violation
from pamgen.model.parameters import RigParams

__all__ = [
    "EXPERIMENTS",
    "KEYS",
    "TABLES",
    "ExperimentFileError",
    "Schedule",
    "keys_markdown",
    "load_schedule",
    "schedule_from_dict",
]

#: largest experiment file read, bytes
MAX_FILE_BYTES = 1 << 16


class ExperimentFileError(ValueError):
    """An experiment file that cannot be used; ``violations`` lists every problem."""

    def __init__(self, source: str, violations: list[Violation]) -> None:
        self.source = source
        self.violations = violations
        lines = "\n".join(f"  - {v}" for v in violations)
        n = len(violations)
        super().__init__(
            f"invalid experiment file {source} ({n} problem{'s' * (n != 1)}):\n{lines}"
        )


@dataclass(frozen=True)
class Schedule:
    """A validated schedule: every key resolved, and where it came from.

    Attributes
    ----------
    values : dict
        ``{table: {key: value}}`` for every key of :data:`KEYS`.
    source : str
        The experiment file's name (``"<defaults>"`` without one).
    explicit : frozenset of str
        ``table.key`` of the values the file gave (the rest are derived).
    """

    values: dict[str, dict[str, Any]]
    source: str
    explicit: frozenset[str]

    def __getitem__(self, table: str) -> dict[str, Any]:
        """One table's values."""
        return self.values[table]

    def enabled(self) -> tuple[str, ...]:
        """The experiments that run, in order."""
        return tuple(e for e in EXPERIMENTS if self.values[e]["enabled"])

    def to_toml(self) -> str:
        """The resolved schedule as TOML (every key; derived ones marked)."""
        lines = [f"# schedule resolved from {self.source}; '# derived' marks a default"]
        for t in TABLES:
            lines += ["", f"[{t}]"]
            for k in (k for k in KEYS if k.table == t):
                mark = "" if k.name in self.explicit else "  # derived"
                lines.append(f"{k.key} = {_toml(self.values[t][k.key])}{mark}")
        return "\n".join(lines) + "\n"

    def digest(self) -> str:
        """SHA-256 of :meth:`to_toml` without its first line (the source's name)."""
        body = self.to_toml().split("\n", 1)[1]
        return hashlib.sha256(body.encode()).hexdigest()


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def _check(k: Key, raw: Any, errs: list[Violation]) -> Any:
    """The value of one key, or None (and a Violation) when it breaks its rule."""
    if not k.rule.startswith("list "):
        val, why = check_value(raw, k.rule)
        if why:
            errs.append(Violation(k.name, f"{why}, got {raw!r}"))
            return None
        return val
    if not isinstance(raw, list) or not raw:
        errs.append(Violation(k.name, f"must be a non-empty array of numbers, got {raw!r}"))
        return None
    out = []
    for i, x in enumerate(raw):
        val, why = check_value(x, k.rule[5:])
        if why:
            errs.append(Violation(f"{k.name}[{i}]", f"{why}, got {x!r}"))
            return None
        out.append(val)
    return out


def schedule_from_dict(
    data: Mapping[str, Any], params: RigParams, source: str = "<dict>"
) -> Schedule:
    """Validate a parsed experiment file against a parameter set and resolve its defaults.

    Parameters
    ----------
    data : mapping
        ``{table: {key: value}}`` as tomllib reads it.
    params : RigParams
        The rig the experiments run on (the defaults derive from it).
    source : str
        Name in messages.

    Returns
    -------
    Schedule
        Every key resolved.

    Raises
    ------
    ExperimentFileError
        With one :class:`~pamgen.model.param_errors.Violation` per broken rule.
    """
    errs: list[Violation] = []
    for t, tab in data.items():
        if t not in TABLES:
            close = difflib.get_close_matches(t, TABLES, n=1)
            hint = f" (did you mean [{close[0]}]?)" if close else ""
            errs.append(Violation(f"[{t}]", f"unknown table{hint}; known: {', '.join(TABLES)}"))
        elif not isinstance(tab, dict):
            errs.append(Violation(f"[{t}]", f"must be a table, got {tab!r}"))
        else:
            known = [k.key for k in KEYS if k.table == t]
            for key in tab:
                if key not in known:
                    close = difflib.get_close_matches(key, known, n=1)
                    hint = f" (did you mean '{close[0]}'?)" if close else ""
                    errs.append(Violation(f"{t}.{key}", f"unknown key{hint}"))
    values: dict[str, dict[str, Any]] = {t: {} for t in TABLES}
    explicit = set()
    for k in KEYS:
        tab = data.get(k.table)
        if isinstance(tab, dict) and k.key in tab:
            explicit.add(k.name)
            val = _check(k, tab[k.key], errs)
        else:
            val = None
        if val is None:  # a default (also in place of a broken value, so later rules run)
            try:
                val = k.default(params, values)
            except (KeyError, TypeError, ValueError):
                val = None
        values[k.table][k.key] = val
    for d in ("fill", "vent"):
        if {f"valve.{d}_openings_V", f"valve.{d}_voltages_V"} <= explicit:
            errs.append(
                Violation(
                    f"valve.{d}_openings_V",
                    f"give valve.{d}_voltages_V or valve.{d}_openings_V, not both",
                )
            )
    errs += schedule_violations(values, params, {v.key.split("[")[0] for v in errs})
    if errs:
        raise ExperimentFileError(source, errs)
    return Schedule(values, source, frozenset(explicit))


def load_schedule(path: str | Path | None, params: RigParams) -> Schedule:
    """Read and validate an experiment file (None: every default).

    Raises
    ------
    ExperimentFileError
        A missing, unreadable or non-TOML file, or any broken rule.
    """
    if path is None:
        return schedule_from_dict({}, params, "<defaults>")
    p = Path(path)
    try:
        raw = p.read_bytes()
        if len(raw) > MAX_FILE_BYTES:
            raise ExperimentFileError(str(p), [Violation("<file>", "larger than 64 KiB")])
        data = tomllib.loads(raw.decode("utf-8"))
    except OSError as exc:
        raise ExperimentFileError(
            str(p), [Violation("<file>", f"cannot be read: {exc.strerror or exc}")]
        ) from exc
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ExperimentFileError(str(p), [Violation("<file>", f"is not TOML: {exc}")]) from exc
    return schedule_from_dict(data, params, str(p))
