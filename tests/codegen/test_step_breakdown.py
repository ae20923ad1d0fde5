"""The step's operation breakdown (``python -m benchmarks.step_breakdown``) stays runnable.

It wraps the model functions that ``sample_step`` calls by their module attribute: a renamed or
moved function would silently drop out of the table (or, as ``_update`` once did, break it).
"""

from __future__ import annotations

from benchmarks.step_breakdown import WRAPPED, breakdown


def test_every_wrapped_model_function_is_reached_and_costs_operations() -> None:
    costs, total = breakdown()
    top = costs.pop("(top level)")
    missing = [name for name in WRAPPED if not costs.get(name)]
    assert not missing, f"not reached from sample_step: {missing}"
    assert all(c > 0 for calls in costs.values() for c in calls)
    # the flows at both voltage limits (one call); the force in the back-calculation (the
    # reset's is inside initial_state, model.controller_state)
    assert len(costs["flow_capacity"]) == 1
    assert len(costs["measured_force"]) == 1
    # the printed step holds every function's operations and the step's own expressions
    assert max(sum(c) for c in costs.values()) < total
    assert sum(top) > 0
