"""The loader's physical rules, in-process: every rule fires, once, and only when it should.

The cases are those of :mod:`tests.support.param_cases`; the command-line runs are in
``tests/model/test_params.py``, the feasibility rules of issue 27 in
``tests/model/test_param_feasibility.py``.
"""

from __future__ import annotations

import copy

import pytest

from pamgen.model import param_checks
from pamgen.model.param_io import params_from_dict
from pamgen.model.parameters import SECTIONS
from tests.support.hostile_params import REFERENCE, reference_data
from tests.support.param_cases import (
    CASES,
    MAGNITUDE_CASES,
    WARN_CASES,
    delete,
    setv,
    violations_of,
)


@pytest.mark.parametrize(
    "cid,key,rule,mutate", MAGNITUDE_CASES, ids=[c[0] for c in MAGNITUDE_CASES]
)
def test_magnitude_and_precision_rules(cid, key, rule, mutate):
    data = copy.deepcopy(reference_data())
    mutate(data)
    errors, _ = violations_of(data)
    assert any(e.startswith(f"{key}: ") and rule in e for e in errors), errors
    assert len(errors) == len(set(errors))


def test_precision_rule_is_secondary():
    """A value out of its plausible range is reported once (range), not also as float-unsafe."""
    data = copy.deepcopy(reference_data())
    setv("load.mass_kg", 5e-324)(data)
    errors, _ = violations_of(data)
    assert [e for e in errors if e.startswith("load.mass_kg: ")] == [
        e for e in errors if e.startswith("load.mass_kg: must be plausible")
    ]
    assert len([e for e in errors if e.startswith("load.mass_kg: ")]) == 1


def test_precision_rule_fires_for_every_real_field():
    """Checked rule by rule (the secondary rule is hidden by any other error on the key)."""
    from pamgen.model.param_checks import _View
    from pamgen.model.param_io import load_params as _load
    from pamgen.model.parameters import flatten

    ref = _load(REFERENCE)
    prec = [r for r in param_checks.RULES if r.secondary]
    assert {r.key for r in prec} == {
        f"{s}.{f}"
        for s, c in SECTIONS.items()
        for f, fd in c.__dataclass_fields__.items()
        if not fd.metadata["integer"]
    }
    assert flatten(ref)
    for r in prec:
        sec, name = r.key.split(".")
        vals = {s: dict(vars(getattr(ref, s))) for s in SECTIONS}
        old = vals[sec][name]
        vals[sec][name] = tuple([1e-300] * len(old)) if isinstance(old, tuple) else 1e-300
        assert r.check(_View(vals)) is not None, r.key
        vals[sec][name] = tuple([3.5e38] * len(old)) if isinstance(old, tuple) else 3.5e38
        assert r.check(_View(vals)) is not None, r.key
        vals[sec][name] = old
        assert r.check(_View(vals)) is None, r.key


def test_every_physical_rule_is_exercised():
    """Each rule of model.param_checks fires for at least one of the cases above."""
    fired: set[str] = set()
    mutations = [c.mutate for c in CASES if c.mutate] + [w.mutate for w in WARN_CASES]
    for mutate in mutations + [m[3] for m in MAGNITUDE_CASES]:
        data = copy.deepcopy(reference_data())
        mutate(data)
        errors, warns = violations_of(data)
        fired.update(errors + warns)
    missing = [
        f"{r.key}: {r.text}"
        for r in param_checks.RULES
        if not r.secondary  # test_precision_rule_fires_for_every_real_field
        and not any(m.startswith(f"{r.key}: {r.text} (") for m in fired)
    ]
    assert not missing, "rules never exercised:\n" + "\n".join(missing)


def test_each_bad_case_is_reported_once_per_rule():
    """No rule is reported twice for one file (one message per violation)."""
    for case in CASES:
        if case.mutate is None:
            continue
        data = copy.deepcopy(reference_data())
        case.mutate(data)
        errors, _ = violations_of(data)
        assert errors, case.id
        assert len(errors) == len(set(errors)), (case.id, errors)


def test_structural_error_does_not_hide_physical_ones():
    data = copy.deepcopy(reference_data())
    setv("gas.T_K", "warm")(data)
    setv("load.mass_kg", -5.0)(data)
    errors, _ = violations_of(data)
    assert any(e.startswith("gas.T_K: must be a number") for e in errors)
    assert any(e.startswith("load.mass_kg: must be > 0") for e in errors)


def test_rules_depending_on_a_broken_value_are_skipped():
    """A missing z_max_m skips the polynomial rules rather than crashing or guessing."""
    data = copy.deepcopy(reference_data())
    delete("controller", "z_max_m")(data)
    errors, warns = violations_of(data)
    assert errors == ["controller.z_max_m: missing key (upper end of the operating range, m)"]
    assert warns == []


def test_integer_valued_floats_and_int_for_float_are_accepted():
    data = copy.deepcopy(reference_data())
    data["load"]["mass_kg"] = 90  # TOML integer for a real parameter
    params = params_from_dict(data)
    assert params.load.mass_kg == 90.0 and isinstance(params.load.mass_kg, float)


def test_a_rule_that_cannot_evaluate_is_an_error_not_a_traceback(monkeypatch):
    from pamgen.model.param_rules.base import ERROR, Rule

    def boom(p):
        raise ZeroDivisionError("1 / 0")

    rules = [*param_checks.RULES, Rule("load.mass_kg", "a fragile rule", ERROR, boom)]
    monkeypatch.setattr(param_checks, "RULES", rules)
    errors, _ = violations_of(copy.deepcopy(reference_data()))
    assert errors == [
        "load.mass_kg: a fragile rule: could not be evaluated (ZeroDivisionError: 1 / 0)"
    ]
    data = copy.deepcopy(reference_data())
    setv("gas.T_K", 20.0)(data)  # another error refuses the file: the crash is not repeated
    errors, _ = violations_of(data)
    assert [e.split(":")[0] for e in errors] == ["gas.T_K"]
