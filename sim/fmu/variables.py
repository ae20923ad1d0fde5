"""The variables of the controller FMU (the plant's: plant_variables), from the C layouts.

Every FMU variable is one scalar of a C struct of the generated code: the parameters are
:func:`pamgen.model.parameters.runtime_fields` (``pam_params_t``), the measurements, the
reference and the diagnostics are :mod:`pamgen.model.signals` (``pam_meas_t``, ``pam_ref_t``,
``pam_output_t``).  The variables are grouped into *blocks*, each one contiguous run of value
references that the FMI wrapper maps onto one member of its instance data (the generated
``pamfmu_layout.h`` carries the blocks; the wrapper checks each block's size against the C
struct at compile time).

Value references are the position in the list of their FMI type (Real, Integer, Boolean),
counting from 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pamgen.core.resources import planner_defaults
from pamgen.model import signals as sg
from pamgen.model import startup_signals as ss
from pamgen.model.parameters import RigParams, ScalarField, flatten, runtime_fields

FmiType = Literal["Real", "Integer", "Boolean"]
#: what the master may do with a variable (the wrapper's set rules)
Kind = Literal["fixed", "tunable", "input", "output"]

#: the note of a parameter the generated controller is specialised to
#: (:func:`pamgen.model.symbols.specialise`)
SPECIALISED_NOTE = (
    " [the controller is specialised to the generation-time value: with another value it "
    "refuses to start (start bit PARAMS); regenerate the FMU for a new one]"
)
#: the valve command and the diagnostics: the layout of pam_output_t (valve_V, then DIAG)
OUTPUT: tuple[sg.Signal, ...] = (sg.Signal("valve_V", "V", "valve set-point voltage"), *sg.DIAG)
#: the truth plant's state [p, z, zdot, u_spool] (model.truth_symbolic.TRUTH_STATES), as signals
TRUTH_STATE: tuple[sg.Signal, ...] = (
    sg.Signal("p_Pa", "Pa", "muscle pressure, absolute"),
    sg.Signal("z_m", "m", "trolley position"),
    sg.Signal("zdot_m_per_s", "m/s", "trolley velocity"),
    sg.Signal("u_spool_V", "V", "valve spool position (the voltage the valve acts on)"),
)


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable.

    Attributes
    ----------
    name : str
        FMI name (structured naming: ``gas.T_K``, ``muscle.area_coeffs[2]``, ``ref.z_m``).
    type : {"Real", "Integer", "Boolean"}
        FMI type.
    kind : {"fixed", "tunable", "input", "output"}
        Causality and variability (fixed/tunable parameter, input, output).
    start : float or int or bool or None
        Start value (required for parameters and inputs, absent for outputs).
    unit : str
        Unit as in the layouts (parsed by :func:`pamgen.sim.fmu.units.parse_unit`).
    description : str
        Meaning.
    index : int or None
        Index of a vector parameter (for units like ``m^(3-i)``).
    depends : tuple of str
        Inputs an output follows directly (within a communication point, without a step).
    """

    name: str
    type: FmiType
    kind: Kind
    start: float | int | bool | None
    unit: str
    description: str
    index: int | None = None
    depends: tuple[str, ...] = ()

    @property
    def causality(self) -> str:
        """FMI causality."""
        return {"fixed": "parameter", "tunable": "parameter"}.get(self.kind, self.kind)

    @property
    def variability(self) -> str:
        """FMI variability (inputs and outputs of a sampled controller: discrete)."""
        if self.kind in ("fixed", "tunable"):
            return self.kind
        return "continuous" if self.type == "Real" else "discrete"


@dataclass(frozen=True)
class Block:
    """Contiguous value references of one type mapped onto one member of the instance data.

    Attributes
    ----------
    member : str
        Member of the wrapper's data struct (``prm``, ``meas``, ``out``, ...).
    variables : tuple of Variable
        In the order of the C struct.
    elements : tuple of int, optional
        The element of the member each variable maps to, when not all of them are variables.
    member_size : int, optional
        Number of scalars of the member (default: one per variable).
    """

    member: str
    variables: tuple[Variable, ...]
    elements: tuple[int, ...] | None = None
    member_size: int | None = None

    @property
    def slots(self) -> tuple[int, ...]:
        """Element of the member each variable maps to (default: 0, 1, ...)."""
        return self.elements if self.elements is not None else tuple(range(len(self.variables)))

    @property
    def size(self) -> int:
        """Number of scalars in the member (checked against the C struct at compile time)."""
        return self.member_size if self.member_size is not None else len(self.variables)

    @property
    def type(self) -> FmiType:
        """FMI type of the block."""
        return self.variables[0].type


@dataclass(frozen=True)
class FmuVariables:
    """All variables of one FMU, in blocks; value references by position per type."""

    blocks: tuple[Block, ...]

    def of_type(self, fmi_type: FmiType) -> list[Variable]:
        """Variables of one type in value-reference order."""
        return [v for b in self.blocks if b.type == fmi_type for v in b.variables]

    def value_reference(self, name: str) -> int:
        """Value reference of the variable ``name``."""
        for t in ("Real", "Integer", "Boolean"):
            for i, v in enumerate(self.of_type(t)):  # type: ignore[arg-type]
                if v.name == name:
                    return i
        raise KeyError(name)

    def first_vr(self, block: Block) -> int:
        """Value reference of the first variable of ``block``."""
        return self.value_reference(block.variables[0].name)

    def all(self) -> list[Variable]:
        """Every variable, Reals first, then Integers and Booleans (the XML order)."""
        return [v for t in ("Real", "Integer", "Boolean") for v in self.of_type(t)]  # type: ignore[arg-type]


def param_variable(sf: ScalarField, value: float, kind: Kind, note: str = "") -> Variable:
    """The FMU parameter of one scalar field of ``pam_params_t`` (``note`` appended to its doc)."""
    return Variable(sf.dotted, "Real", kind, value, sf.unit, sf.doc + note, sf.index)


def signal_variables(
    layout: tuple[sg.Signal, ...], prefix: str, kind: Kind, starts: list[float] | None
) -> tuple[Variable, ...]:
    """One Real variable per signal of ``layout``, named ``prefix + name``."""
    return tuple(
        Variable(
            prefix + s.name, "Real", kind, None if starts is None else starts[i], s.unit, s.doc
        )
        for i, s in enumerate(layout)
    )


def default_position(params: RigParams) -> float:
    """Start position of the inputs and the plant: the middle of the operating range, m."""
    c = params.controller
    return 0.5 * (c.z_min_m + c.z_max_m)


def controller_variables(params: RigParams) -> FmuVariables:
    """Variables of the controller FMU.

    Parameters
    ----------
    params : RigParams
        The parameter file the FMU is generated from (start values).

    Returns
    -------
    FmuVariables
        Parameters (``pam_params_t``, the planner's limits, ``use_planner``), inputs
        (``z_m``, ``p_Pa``, the reference ``ref.*``, ``z_target_m``, ``ack``, ``braked``),
        outputs (``valve_V``, the diagnostics, the reference followed ``ref_used.*``,
        ``status``, ``ref_limited``, ``start_status``, ``ack_status``).
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    from pamgen.model.symbols import specialised_names
    from pamgen.model.truth.plant import equilibrium_pressure

    values = flatten(params)
    fixed = set(specialised_names(params))
    prm = []
    for sf, v in zip(runtime_fields(), values, strict=True):
        kind: Kind = "fixed" if sf.dotted == "controller.sample_period_s" else "tunable"
        note = SPECIALISED_NOTE if sf.dotted in fixed else ""
        if kind == "fixed":
            note += " [the FMU's sample period: doStep runs one controller sample per period]"
        prm.append(param_variable(sf, v, kind, note))
    v_max, a_max, j_max = planner_defaults()
    planner = (
        Variable("planner.v_max_m_per_s", "Real", "tunable", v_max, "m/s", "velocity limit"),
        Variable("planner.a_max_m_per_s2", "Real", "tunable", a_max, "m/s^2", "acceleration limit"),
        Variable("planner.j_max_m_per_s3", "Real", "tunable", j_max, "m/s^3", "jerk limit"),
    )
    z0 = default_position(params)
    p0 = equilibrium_pressure(params, z0)
    status_doc = "status bits of pam_ctrl_step: " + ", ".join(
        f"{bit} {name}" for name, bit, _ in sg.STATUS_BITS
    )
    start_doc = "result of pam_ctrl_init at the first sample: 0 started, else " + ", ".join(
        f"{bit} {name}" for name, bit, _ in sg.START_BITS
    )
    return FmuVariables(
        (
            Block("prm", tuple(prm)),
            Block("planner", planner),
            Block("meas", signal_variables(sg.MEAS, "", "input", [z0, p0])),
            Block("ref_in", signal_variables(sg.REF, "ref.", "input", [z0, 0.0, 0.0, 0.0])),
            Block(
                "target",
                (
                    Variable(
                        "z_target_m",
                        "Real",
                        "input",
                        z0,
                        "m",
                        "target position of the internal planner (use_planner): every change "
                        "re-plans a time-optimal move from the reference's present state",
                    ),
                ),
            ),
            Block("out", signal_variables(OUTPUT, "", "output", None)),
            Block("ref_used", signal_variables(sg.REF, "ref_used.", "output", None)),
            Block(
                "status",
                (Variable("status", "Integer", "output", None, "1", status_doc),),
            ),
            Block(
                "ref_limited",
                (
                    Variable(
                        "ref_limited",
                        "Boolean",
                        "output",
                        None,
                        "1",
                        "true while the reference governor acts (status bit REF_LIMITED): the "
                        "law follows ref_used.*, a governed reference inside the rig's envelope, "
                        "not ref.*",
                    ),
                ),
            ),
            Block(
                "start",
                (
                    Variable("start_status", "Integer", "output", None, "1", start_doc),
                    Variable(
                        "ack_status",
                        "Integer",
                        "output",
                        None,
                        "1",
                        "result of the last acknowledgement (pam_ctrl_ack): 0 acknowledged, "
                        "else the start-up bits that refused it",
                    ),
                ),
            ),
            Block(
                "ack",
                (
                    Variable(
                        "ack",
                        "Integer",
                        "input",
                        0,
                        "1",
                        "acknowledge: a change from 0 to non-zero calls pam_ctrl_ack at the next "
                        "sample (clears a latched sensor fault unless it is still present; "
                        "ack_status tells)",
                    ),
                    Variable(
                        "braked",
                        "Integer",
                        "input",
                        0,
                        "1",
                        "non-zero: a brake holds the load at pam_ctrl_init and pam_ctrl_ack "
                        "(the pressure is then not checked against the load)",
                    ),
                ),
            ),
            Block(
                "use_planner",
                (
                    Variable(
                        "use_planner",
                        "Boolean",
                        "fixed",
                        False,
                        "1",
                        "true: the reference comes from the internal planner (input "
                        "z_target_m); false: from the inputs ref.*",
                    ),
                ),
            ),
            *startup_blocks(params),
        )
    )


def startup_blocks(params: RigParams) -> tuple[Block, ...]:
    """The controller FMU's start-up: its settings, its switch and what it reports.

    Parameters
    ----------
    params : RigParams
        The parameter file (the settings' start values: ``pam_startup_default_config``).

    Returns
    -------
    tuple of Block
        ``startup.*`` settings (``pam_startup_config_t``), ``use_startup``, the outputs
        ``startup.status``, ``startup.phase`` and ``brake``.
    """
    # deferred: importing it at the top would load NumPy, CasADi with this module
    from pamgen.model.startup_kernels import build_startup_kernels

    cfg = build_startup_kernels(params).config(flatten(params))
    starts = [float(x) for x in cfg.full().ravel()]
    settings = tuple(
        Variable("startup." + s.name, "Real", "tunable", starts[i], s.unit, s.doc)
        for i, s in enumerate(ss.CONFIG)
    )
    status_doc = "status bits of pam_startup_step: " + ", ".join(
        f"{bit} {name}" for name, bit, _ in ss.STATUS_BITS
    )
    phase_doc = "phase of the start-up: " + ", ".join(f"{k} {n}" for n, k, _ in ss.PHASES)
    return (
        Block("startup_cfg", settings),
        Block(
            "use_startup",
            (
                Variable(
                    "use_startup",
                    "Boolean",
                    "fixed",
                    False,
                    "1",
                    "true: the first samples run the start-up sequence (pam_startup_step) until "
                    "it hands over to the controller; the internal planner (use_planner) then "
                    "starts at rest at the hand-over position; false: the first sample "
                    "initialises the controller (pam_ctrl_init)",
                ),
            ),
        ),
        Block(
            "startup_int",
            (
                Variable("startup.status", "Integer", "output", None, "1", status_doc),
                Variable("startup.phase", "Integer", "output", None, "1", phase_doc),
            ),
        ),
        Block(
            "brake",
            (
                Variable(
                    "brake",
                    "Boolean",
                    "output",
                    None,
                    "1",
                    "true: engage the holding brake (the start-up's brake output until the "
                    "hand-over, then the controller's BRAKE_REQUEST status bit)",
                ),
            ),
        ),
    )
