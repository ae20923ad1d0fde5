"""The physical rules of a rig parameter set, one module per parameter-file section.

Importing this package registers every rule in :data:`RULES`, section by section in the order of
:data:`SECTION_MODULES` (the order of the messages and of the documentation).  The engine that
runs them is :mod:`pamgen.model.param_checks`.
"""

from __future__ import annotations

import importlib

from pamgen.model.param_rules.base import ERROR, RULES, WARNING, Rule

__all__ = ["ERROR", "RULES", "SECTION_MODULES", "WARNING", "Rule"]

#: rule modules in registration order, which is the order of :data:`RULES` (``precision``:
#: the single-precision rule of every real value)
SECTION_MODULES = (
    "gas",
    "muscle",
    "load",
    "valve",
    "sensors",
    "controller",
    "supervision",
    "supply",
    "feasibility",
    "sampling",
    "precision",
)

for _name in SECTION_MODULES:
    importlib.import_module(f"{__name__}.{_name}")
