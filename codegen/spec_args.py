"""The C arguments the kernel and runtime specifications share, each documented once.

Used by codegen/specs.py, codegen/runtime_specs.py and codegen/startup_specs.py: the
controller's state, measurement, reference, plan and truth-state arrays, the simulation's
scalars, and the name of the model function a kernel is generated from.
"""

from __future__ import annotations

from typing import Any

from pamgen.codegen.kernels import CArg, Naming, array_arg, scalar_in, signal_arg
from pamgen.model import signals as sg
from pamgen.model.trajectory import PLAN_FIELDS
from pamgen.model.truth.plant import TRUTH_STATES


def source_name(fn: Any) -> str:
    """``module.function`` of a model function, without the package name."""
    return f"{fn.__module__.removeprefix('pamgen.')}.{fn.__qualname__}"


def state_arg(nm: Naming, name: str, const: bool, doc: str) -> CArg:
    """The controller's whole state (``STATE`` layout)."""
    return signal_arg(nm, "state", sg.STATE, name, const, doc)


def gov_state_arg(nm: Naming, name: str, const: bool, doc: str) -> CArg:
    """The state as the reference governor reads and writes it (``GOVERNOR_STATE``)."""
    return signal_arg(nm, "state", sg.GOVERNOR_STATE, name, const, doc)


def controller_state_arg(nm: Naming, name: str, const: bool, doc: str) -> CArg:
    """The state as the law reads and writes it (``CONTROLLER_STATE``)."""
    return signal_arg(nm, "state", sg.CONTROLLER_STATE, name, const, doc)


def meas_arg(nm: Naming) -> CArg:
    """The measurement of this sample."""
    doc = "measurement of this sample (z [m], p [Pa])"
    return signal_arg(nm, "meas", sg.MEAS, "meas", True, doc)


def ref_arg(nm: Naming, name: str = "ref", const: bool = True, doc: str = "") -> CArg:
    """A reference sample (``REF`` layout): position and its derivatives up to jerk."""
    text = doc or "reference of this sample: z_d [m] and its derivatives up to jerk (planner)"
    return signal_arg(nm, "ref", sg.REF, name, const, text)


def truth_x_arg(nm: Naming, name: str, const: bool, what: str) -> CArg:
    """A truth-plant state array, its units listed in the documentation."""
    units = ", ".join(f"{n} [{u}]" for n, u in TRUTH_STATES)
    return array_arg(nm, name, "N_TRUTH_STATES", len(TRUTH_STATES), const, f"{what}: {units}")


def scalar_args(nm: Naming) -> dict[str, CArg]:
    """The simulation kernels' scalar inputs, by name."""
    return {
        "u_cmd_V": scalar_in(nm, "u_cmd_V", "valve command held over the step [V]"),
        "mass_kg": scalar_in(nm, "mass_kg", "moving mass of the simulated rig [kg]"),
        "tau_spool_s": scalar_in(nm, "tau_spool_s", "time constant of the valve-spool lag [s]"),
        "h_s": scalar_in(nm, "h_s", "step length [s]"),
    }


def plan_arg(nm: Naming, const: bool, doc: str) -> CArg:
    """A plan vector (``PLAN_FIELDS`` layout)."""
    return array_arg(nm, "plan", "N_PLAN", len(PLAN_FIELDS), const, doc)
