"""Write a parameter set as a commented TOML file, or change values in a file's text.

:func:`dump_params` writes the format of params/reference_rig.toml; :func:`with_values` replaces
some values of an existing file and keeps its comments and layout (``pamgen tune``).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib

from pamgen.model.parameters import SECTIONS, RigParams


def _fmt(v: object) -> str:
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, bool):
        raise TypeError("booleans are not parameters")
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def dump_params(params: RigParams, header: str = "") -> str:
    """TOML text of a parameter set, every key commented with its meaning and unit.

    Parameters
    ----------
    params : RigParams
        The parameter set.
    header : str
        Comment lines for the top of the file (without ``#``).

    Returns
    -------
    str
        TOML that :func:`pamgen.model.param_io.load_params` reads back to an equal set.
    """
    lines = [f"# {h}" if h else "#" for h in header.splitlines()]
    for sec, cls in SECTIONS.items():
        lines += ["", f"[{sec}]"]
        obj = getattr(params, sec)
        for f in dataclasses.fields(cls):
            md = f.metadata
            lines.append(f"{f.name} = {_fmt(getattr(obj, f.name))}  # {md['doc']}, {md['unit']}")
    return "\n".join(lines).lstrip("\n") + "\n"


class EditError(ValueError):
    """A key of a parameter file's text that :func:`with_values` cannot change in place."""


def with_values(text: str, changes: dict[str, object]) -> str:
    """The text of a parameter file with some values replaced, everything else kept.

    Each key (``section.key``) must be a one-line assignment (``key = value  # comment``)
    in its ``[section]`` table; the value is replaced and the line's comment, the other lines,
    the comments and the layout stay.  The result is checked: parsed, it equals the original
    with exactly the changed values.

    Parameters
    ----------
    text : str
        The file's text (valid TOML).
    changes : dict
        ``section.key`` to the new value (a number or a sequence of numbers).

    Returns
    -------
    str
        The edited text.

    Raises
    ------
    EditError
        A key that is not a one-line assignment of its table (e.g. an array over several
        lines, an inline table), or an edit that changed more than the value.
    """
    lines = text.splitlines(keepends=True)
    section = ""
    todo = dict(changes)
    for i, line in enumerate(lines):
        head = re.match(r"\s*\[([^\[\]]+)\]\s*(#.*)?$", line)
        if head:
            section = head.group(1).strip()
            continue
        m = re.match(r"(\s*)([A-Za-z0-9_-]+)(\s*=\s*)([^#\n]*?)(\s*(#.*)?)(\r?\n)?$", line)
        if not m or f"{section}.{m.group(2)}" not in todo:
            continue
        value = todo.pop(f"{section}.{m.group(2)}")
        lines[i] = (
            m.group(1) + m.group(2) + m.group(3) + _fmt(value) + m.group(5) + (m.group(7) or "")
        )
    if todo:
        raise EditError(f"not a one-line assignment in its table: {', '.join(sorted(todo))}")
    out = "".join(lines)
    want = tomllib.loads(text)
    for key, value in changes.items():
        sec, name = key.split(".", 1)
        want[sec][name] = list(value) if isinstance(value, tuple | list) else value
    try:
        same = tomllib.loads(out) == want
    except tomllib.TOMLDecodeError:
        same = False
    if not same:
        raise EditError("the edit changed more than the values: " + ", ".join(sorted(changes)))
    return out
