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
from pathlib import Path
from typing import Any

from pamgen.core.reading import UnreadableFileError, read_bounded
from pamgen.model.param_checks import physical_violations
from pamgen.model.param_errors import ParameterError, ParameterWarning, Violation
from pamgen.model.parameters import OBSOLETE_SECTIONS, SECTIONS, RigParams

__all__ = [
    "ParameterError",
    "ParameterWarning",
    "Violation",
    "load_params",
    "params_from_dict",
    "parse_params",
    "read_limited",
]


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


#: largest parameter file read, bytes (the reference rig is about 4 kB)
MAX_FILE_BYTES = 1 << 20
#: deepest nesting of arrays and inline tables accepted (a parameter file needs 1)
MAX_NESTING = 16
#: largest magnitude of an integer parameter (the table sizes are at most 257)
_MAX_INTEGER = 2**31 - 1


def _toml_type(x: Any) -> str:
    return _TOML_TYPES.get(type(x), type(x).__name__)


def _int_text(x: int) -> str:
    """An integer for a message: in full when short, else by its number of digits."""
    digits = len(str(abs(x))) if abs(x) < 10**60 else None
    if digits is not None and digits <= 20:
        return str(x)
    n = digits if digits is not None else int(math.log10(abs(x))) + 1
    return f"an integer of about {n} digits"


def _number(key: str, raw: Any, errs: list[Violation]) -> float | None:
    """Convert a TOML integer or float to a finite float; append a violation otherwise."""
    if not isinstance(raw, int | float) or isinstance(raw, bool):
        errs.append(Violation(key, f"must be a number, got {_toml_type(raw)}"))
        return None
    try:
        val = float(raw)
    except OverflowError:
        errs.append(Violation(key, f"must be finite in double precision, got {_int_text(raw)}"))
        return None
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
        if abs(raw) > _MAX_INTEGER:
            errs.append(Violation(key, f"must be a 32-bit integer, got {_int_text(raw)}"))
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


def params_from_dict(
    data: Mapping[str, Any], source: str = "<dict>", design: bool = True
) -> RigParams:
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
    design : bool
        Also the rules of a controller design: the derived rules (feasibility over the
        operating range, the sampled loop) and the float build's gains.  False checks a
        *simulated* rig's file (the independent plant reads its rig with it: a true rig is
        what it is, and its validation must not load the controller's model).

    Returns
    -------
    RigParams
        The validated parameters.

    Raises
    ------
    ParameterError
        With one :class:`Violation` per broken rule.

    """
    for sec, why in OBSOLETE_SECTIONS.items():
        if sec in data:
            warnings.warn(f"{sec}: {why}", ParameterWarning, stacklevel=2)
    data = {sec: raw for sec, raw in data.items() if sec not in OBSOLETE_SECTIONS}
    values, errs = structural_violations(data)
    phys_errs, warns = physical_violations(values, bool(errs), design)
    errs += phys_errs
    if design and not errs:  # what the float build computes from a set that passed every rule
        # here, not at the top: the float check needs the gain graph (pamgen.model.gains),
        # which the independent plant's validation (design=False) must not load
        from pamgen.model.float_checks import float_gain_violations

        params = RigParams(**{sec: cls(**values[sec]) for sec, cls in SECTIONS.items()})
        errs += float_gain_violations(params)
    broken = {v.key for v in errs}
    for w in warns:
        if w.key not in broken:  # a warning about a key that is already wrong is noise
            warnings.warn(str(w), ParameterWarning, stacklevel=2)
    if errs:
        raise ParameterError(source, sorted(errs, key=_schema_order))
    return RigParams(**{sec: cls(**values[sec]) for sec, cls in SECTIONS.items()})


def load_params(path: str | Path, design: bool = True) -> RigParams:
    """Read and validate a TOML parameter file.

    Parameters
    ----------
    path : str or Path
        The parameter file.
    design : bool
        Also the rules of a controller design (:func:`params_from_dict`).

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
    return parse_params(read_limited(p), str(p), design)


def parse_params(raw: bytes, source: str, design: bool = True) -> RigParams:
    """Validate the bytes of a parameter file (as read by :func:`read_limited`).

    Parameters
    ----------
    raw : bytes
        File contents.
    source : str
        Name used in error messages.
    design : bool
        Also the rules of a controller design (:func:`params_from_dict`).

    Returns
    -------
    RigParams
        The validated parameters.

    Raises
    ------
    ParameterError
        If the bytes are not UTF-8 TOML, nest too deeply, or break any rule.
    """
    p = source
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        rule = f"is not UTF-8 text (byte {exc.start}), so not TOML"
        raise ParameterError(p, [Violation("<file>", rule)]) from exc
    deep = _too_deep(text, MAX_NESTING)
    if deep is not None:
        rule = f"nests arrays or inline tables more than {MAX_NESTING} deep (line {deep})"
        raise ParameterError(p, [Violation("<file>", rule)])
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(p, [Violation("<file>", f"is not valid TOML: {exc}")]) from exc
    except (ValueError, RecursionError, MemoryError) as exc:  # e.g. a 5000-digit integer
        why = str(exc).split(";")[0] or type(exc).__name__
        raise ParameterError(p, [Violation("<file>", f"is not usable TOML: {why}")]) from exc
    return params_from_dict(data, p, design)


def read_limited(path: Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """Read a regular file of at most ``limit`` bytes, refusing anything else without blocking.

    :func:`pamgen.core.reading.read_bounded` (a FIFO, a device, a socket or a directory is
    refused from ``fstat`` before a byte is read; so is a file larger than ``limit``, also one
    that grows while it is read).

    Parameters
    ----------
    path : Path
        The file.
    limit : int
        Largest size accepted, bytes.

    Returns
    -------
    bytes
        Its contents.

    Raises
    ------
    ParameterError
        Naming ``<file>`` and the reason.
    """
    try:
        return read_bounded(path, limit, "a parameter file")
    except UnreadableFileError as exc:
        raise ParameterError(str(path), [Violation("<file>", exc.reason)]) from exc


def _too_deep(text: str, limit: int) -> int | None:
    """Line where array/inline-table nesting first exceeds ``limit`` (outside strings), or None.

    A small scanner of TOML's lexical structure: comments, basic and literal strings (single-
    and multi-line, with escapes in basic strings); table headers count like arrays.  It runs
    before the parser so that a file nested thousands deep is refused with its line instead of
    exhausting the parser's recursion.
    """
    depth, line, i, n = 0, 1, 0, len(text)
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
        elif ch == "#":
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        elif ch in "\"'":
            quote = ch * 3 if text.startswith(ch * 3, i) else ch
            j = i + len(quote)
            while j < n and not text.startswith(quote, j):
                if text[j] == "\\" and ch == '"':
                    j += 1
                elif text[j] == "\n":
                    line += 1
                    if len(quote) == 1:
                        break  # unterminated single-line string: the parser reports it
                j += 1
            i = j + len(quote)
            continue
        elif ch in "[{":
            depth += 1
            if depth > limit:
                return line
        elif ch in "]}":
            depth = max(0, depth - 1)
        i += 1
    return None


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
