"""Load a rig parameter file (TOML) into :class:`~model.parameters.RigParams`, validating it.

Structural problems (syntax, missing or unknown keys, wrong types or lengths) and physical ones
(see :mod:`pamgen.model.param_checks`) are collected, not raised one at a time: the user sees every
violation of a file at once, each naming its key and the rule it broke.
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import math
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pamgen.model.parameters import SECTIONS, RigParams


@dataclass(frozen=True)
class Violation:
    """One broken rule: the offending key (``section.key``) and the rule in words."""

    key: str
    rule: str

    def __str__(self) -> str:
        """Render as ``key: rule``."""
        return f"{self.key}: {self.rule}"


class ParameterError(ValueError):
    """A parameter file that cannot be used; ``violations`` lists every problem found."""

    def __init__(self, source: str, violations: list[Violation]) -> None:
        self.source = source
        self.violations = violations
        lines = "\n".join(f"  - {v}" for v in violations)
        n = len(violations)
        super().__init__(f"invalid parameter file {source} ({n} problem{'s' * (n != 1)}):\n{lines}")


class ParameterWarning(UserWarning):
    """A parameter set that is usable but questionable (e.g. a slow observer)."""


#: TOML names of the Python types tomllib produces, for messages
_TOML_TYPES: dict[type, str] = {
    bool: "a boolean",
    int: "an integer",
    float: "a float",
    str: "a string",
    list: "an array",
    dict: "a table",
    datetime.datetime: "a date-time",
    datetime.date: "a date",
    datetime.time: "a time",
}


def _toml_type(x: Any) -> str:
    return _TOML_TYPES.get(type(x), type(x).__name__)


def _number(key: str, raw: Any, errs: list[Violation]) -> float | None:
    """Convert a TOML integer or float to a finite float; append a violation otherwise."""
    if not isinstance(raw, int | float) or isinstance(raw, bool):
        errs.append(Violation(key, f"must be a number, got {_toml_type(raw)}"))
        return None
    try:
        val = float(raw)
    except OverflowError:
        val = math.inf
    if not math.isfinite(val):
        errs.append(Violation(key, f"must be finite, got {raw!r}"))
        return None
    return val


def _convert(key: str, raw: Any, md: Mapping[str, Any], errs: list[Violation]) -> Any:
    """Check the type/length of one raw TOML value and convert it; append errors."""
    if md["integer"]:
        if not isinstance(raw, int) or isinstance(raw, bool):
            errs.append(Violation(key, f"must be an integer, got {_toml_type(raw)}"))
            return None
        return int(raw)
    if md["length"]:
        n = md["length"]
        if not isinstance(raw, list):
            errs.append(Violation(key, f"must be an array of {n} numbers, got {_toml_type(raw)}"))
            return None
        if len(raw) != n:
            errs.append(Violation(key, f"must be an array of {n} numbers, got {len(raw)}"))
            return None
        vals = [_number(f"{key}[{i}]", x, errs) for i, x in enumerate(raw)]
        return None if any(v is None for v in vals) else tuple(vals)
    return _number(key, raw, errs)


def _unknown(kind: str, name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    hint = f"did you mean '{close[0]}'?" if close else f"expected one of {', '.join(known)}"
    return f"unknown {kind} ({hint})"


def structural_violations(
    data: Mapping[str, Any],
) -> tuple[dict[str, dict[str, Any]], list[Violation]]:
    """Check sections, keys, types, lengths and finiteness of a parsed parameter file.

    Parameters
    ----------
    data : mapping
        ``{section: {key: value}}`` as parsed from TOML.

    Returns
    -------
    values : dict
        ``{section: {key: converted value}}``; a value that broke a rule is ``None``.
    violations : list of Violation
        One per broken rule.

    """
    errs: list[Violation] = []
    known_sections = list(SECTIONS)
    for sec in data:
        if sec not in SECTIONS:
            errs.append(Violation(sec, _unknown("section", sec, known_sections)))
    values: dict[str, dict[str, Any]] = {}
    for sec, cls in SECTIONS.items():
        raw_sec = data.get(sec)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if raw_sec is None:
            errs.append(Violation(sec, f"missing section [{sec}] (keys: {', '.join(fields)})"))
            continue
        if not isinstance(raw_sec, dict):
            errs.append(Violation(sec, f"must be a table [{sec}], got {_toml_type(raw_sec)}"))
            continue
        for key in raw_sec:
            if key not in fields:
                errs.append(Violation(f"{sec}.{key}", _unknown("key", key, list(fields))))
        vals: dict[str, Any] = {}
        for name, f in fields.items():
            key = f"{sec}.{name}"
            md = f.metadata
            if name not in raw_sec:
                errs.append(Violation(key, f"missing key ({md['doc']}, {md['unit']})"))
                vals[name] = None
                continue
            vals[name] = _convert(key, raw_sec[name], md, errs)
        values[sec] = vals
    return values, errs


def _schema_order(v: Violation) -> tuple[int, int]:
    """Sort key placing a violation at its key's position in the schema (stable sort)."""
    sec, _, name = v.key.partition(".")
    if sec not in SECTIONS:
        return (-1, 0)  # the file itself, unknown sections
    names = [f.name for f in dataclasses.fields(SECTIONS[sec])]
    name = name.split("[", 1)[0]
    pos = names.index(name) if name in names else len(names) if name else -1
    return (list(SECTIONS).index(sec), pos)


def params_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> RigParams:
    """Build and validate a parameter set from a nested mapping (the parsed TOML).

    Structural and physical rules are checked in one pass: a physical rule is skipped only
    when one of its inputs already broke a structural rule.  Warnings are issued (as
    :class:`ParameterWarning`) before any error is raised, except those about a key that
    already has an error.

    Parameters
    ----------
    data : mapping
        ``{section: {key: value}}`` as in ``params/reference_rig.toml``.
    source : str
        Name used in error messages.

    Returns
    -------
    RigParams
        The validated parameters.

    Raises
    ------
    ParameterError
        With one :class:`Violation` per broken rule.

    """
    from pamgen.model.param_checks import physical_violations

    values, errs = structural_violations(data)
    phys_errs, warns = physical_violations(values)
    errs += phys_errs
    broken = {v.key for v in errs}
    for w in warns:
        if w.key not in broken:  # a warning about a key that is already wrong is noise
            warnings.warn(str(w), ParameterWarning, stacklevel=2)
    if errs:
        raise ParameterError(source, sorted(errs, key=_schema_order))
    return RigParams(**{sec: cls(**values[sec]) for sec, cls in SECTIONS.items()})


def load_params(path: str | Path) -> RigParams:
    """Read and validate a TOML parameter file.

    Parameters
    ----------
    path : str or Path
        The parameter file.

    Returns
    -------
    RigParams
        The validated parameters.

    Raises
    ------
    ParameterError
        If the file is missing, is not TOML, or breaks any rule.

    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        why = exc.strerror or str(exc)
        raise ParameterError(str(p), [Violation("<file>", f"cannot be read: {why}")]) from exc
    except UnicodeDecodeError as exc:
        rule = f"is not UTF-8 text (byte {exc.start}), so not TOML"
        raise ParameterError(str(p), [Violation("<file>", rule)]) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(str(p), [Violation("<file>", f"is not valid TOML: {exc}")]) from exc
    return params_from_dict(data, str(p))


def params_to_dict(params: RigParams) -> dict[str, dict[str, Any]]:
    """Nested mapping of a parameter set, the inverse of :func:`params_from_dict`.

    Parameters
    ----------
    params : RigParams
        The parameter set.

    Returns
    -------
    dict
        ``{section: {key: value}}`` with vectors as lists.

    """
    out: dict[str, dict[str, Any]] = {}
    for sec in SECTIONS:
        obj = getattr(params, sec)
        out[sec] = {
            f.name: list(v) if isinstance(v := getattr(obj, f.name), tuple) else v
            for f in dataclasses.fields(obj)
        }
    return out
