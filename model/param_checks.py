"""Physical-consistency rules of a rig parameter set.

Every rule is one :class:`Rule` in :data:`RULES`: the key it blames, the rule in words (the text
the user sees and ``docs/parameter-file.md`` lists) and a check that returns ``None`` when the
rule holds or the evidence (``"got -3"``) when it is broken.  A rule yields at most one
:class:`~pamgen.model.param_errors.Violation`.  Errors make the file unusable; warnings flag a
usable but questionable design.

The checks run on a *partial* parameter set too: a rule whose inputs failed the structural
checks (missing key, wrong type, non-finite value) is skipped, every other rule still runs, so one
pass reports everything that can be said about a file.

The rules themselves live in :mod:`pamgen.model.param_rules` (one module per section); this module
runs them and renders the reference table.  :class:`Rule`, :data:`RULES`, :data:`ERROR` and
:data:`WARNING` are re-exported here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from pamgen.model.param_errors import Violation
from pamgen.model.param_rules import ERROR, RULES, WARNING, Rule
from pamgen.model.param_rules.base import _UnavailableError
from pamgen.model.parameters import SECTIONS, RigParams

__all__ = [
    "ERROR",
    "RULES",
    "WARNING",
    "Rule",
    "physical_violations",
    "rules_for",
    "schema_markdown",
]


class _Section:
    """Attribute access to one section; a missing or invalid value raises _UnavailableError."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self._values = values

    def __getattr__(self, name: str) -> Any:
        val = self._values.get(name)
        if val is None:
            raise _UnavailableError(name)
        return val


class _View:
    def __init__(self, sections: Mapping[str, Mapping[str, Any]]) -> None:
        self._sections = {s: _Section(sections.get(s) or {}) for s in SECTIONS}

    def __getattr__(self, name: str) -> _Section:
        return self._sections[name]


def _sections_of(p: RigParams | Mapping[str, Mapping[str, Any]]) -> Mapping[str, Mapping]:
    if isinstance(p, RigParams):
        return {
            s: {f.name: getattr(getattr(p, s), f.name) for f in dataclasses.fields(getattr(p, s))}
            for s in SECTIONS
        }
    return p


def physical_violations(
    p: RigParams | Mapping[str, Mapping[str, Any]],
    structural_errors: bool = False,
    design: bool = True,
) -> tuple[list, list]:
    """Check the physical consistency of a parameter set.

    Parameters
    ----------
    p : RigParams or mapping
        A complete parameter set, or ``{section: {key: value}}`` of the values that passed the
        structural checks (a missing key or a ``None`` value skips every rule that needs it).
    structural_errors : bool
        The set already broke a structural rule: the derived rules (``Rule.derived``, which
        combine many values) are not run, like after any other error.
    design : bool
        False: the derived rules are not run at all (a simulated rig's file).

    Returns
    -------
    errors, warnings : tuple of list of Violation
        Broken rules that make the set unusable, and questionable choices, in rule order.  A
        rule whose check raises an arithmetic error on extreme inputs is an error of its own
        ("could not be evaluated") unless another error already refuses the set.

    """
    view = _View(_sections_of(p))
    errs: list = []
    warns: list = []
    secondary: list = []
    crashed: list = []

    def run(rules: list[Rule]) -> None:
        for r in rules:
            try:
                with np.errstate(all="ignore"):
                    evidence = r.check(view)
            except _UnavailableError:
                continue  # inputs unavailable: the structural violation is reported instead
            except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
                # a rule that cannot evaluate extreme inputs: never a traceback, never a pass
                why = f"could not be evaluated ({type(exc).__name__}: {exc})"
                crashed.append(Violation(r.key, f"{r.text}: {why}"))
                continue
            if evidence is not None:
                out = secondary if r.secondary else errs if r.severity == ERROR else warns
                out.append(Violation(r.key, f"{r.text} ({evidence})"))

    run([r for r in RULES if not r.derived])
    blamed = {v.key for v in errs}
    errs += [v for v in secondary if v.key not in blamed]
    if design and not errs and not crashed and not structural_errors:
        run([r for r in RULES if r.derived])  # only on values that break no other rule
    if not errs:  # the values behind a crash are usually reported by a magnitude rule already
        errs += crashed
    return errs, warns


def rules_for(key: str) -> list[Rule]:
    """Rules blaming ``key`` (``section.key``), in order.

    Parameters
    ----------
    key : str
        Dotted parameter name.

    Returns
    -------
    list of Rule
        Its physical rules (structural ones are implied by the schema).

    """
    return [r for r in RULES if r.key == key]


def schema_markdown() -> str:
    """Render the reference table of every key: unit, type, meaning, physical rules (Markdown).

    ``docs/parameter-file.md`` embeds this text between ``<!-- BEGIN GENERATED -->`` and
    ``<!-- END GENERATED -->``; regenerate it with ``python -m model.param_checks``.

    Returns
    -------
    str
        One table per section.

    """
    out: list[str] = []
    for sec, cls in SECTIONS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0]
        out += [
            f"### `[{sec}]`",
            "",
            doc,
            "",
            "| key | unit | type | meaning | physical rules |",
            "|---|---|---|---|---|",
        ]
        for f in dataclasses.fields(cls):
            md = f.metadata
            n = md["length"]
            typ = "integer" if md["integer"] else f"array of {n} numbers" if n else "number"
            own = [r for r in rules_for(f"{sec}.{f.name}") if not r.secondary]  # precision: prose
            ordered = sorted(own, key=lambda r: r.severity != ERROR)
            rules = "<br>".join(
                ("*warning:* " if r.severity == WARNING else "") + r.text for r in ordered
            )
            cells = [f"`{f.name}`", md["unit"], typ, md["doc"], rules or "-"]
            out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(schema_markdown())
