"""The rig's parameter set: one typed definition used by the loader, the symbols and the C struct.

Every field carries its unit and meaning in ``metadata``; the TOML file, the CasADi/SymPy
symbols (:mod:`pamgen.model.symbols`) and the generated ``pam_params_t`` struct are all built from
:func:`scalar_fields`, so a parameter is declared exactly once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any


def _p(doc: str, unit: str, length: int = 0, integer: bool = False) -> Any:
    """Declare one parameter: ``length`` 0 is a scalar, n > 0 a fixed-length vector."""
    return field(metadata={"doc": doc, "unit": unit, "length": length, "integer": integer})


#: the stated margin of the highest pressure a move may use below the supply pressure, Pa:
#: the default ``controller.pressure_max_Pa`` is ``gas.supply_pressure_Pa`` less this, and a
#: plant is "beyond the supply" when a move needs more (pamgen.sim.robustness).  Near the
#: supply the valve's inflow falls to zero (eq. 5: like a square root of ps - p); 0.1 bar below
#: it, the reference rig's full inflow is still about a quarter of its choked inflow
#: (docs/parameter-file.md, "pressure_max_Pa")
SUPPLY_MARGIN_PA = 1.0e4


@dataclass(frozen=True)
class Gas:
    """Thermodynamic constants of the air and the pressures around the muscle."""

    R_J_per_kgK: float = _p("specific gas constant R", "J/(kg K)")
    T_K: float = _p("gas temperature in the muscle T", "K")
    supply_T_K: float = _p("supply temperature T_s", "K")
    polytropic_exponent: float = _p("polytropic exponent chi (eq. 2)", "1")
    heat_capacity_ratio: float = _p("specific heat ratio eta (eq. 5)", "1")
    ambient_pressure_Pa: float = _p("ambient pressure p0, absolute", "Pa")
    supply_pressure_Pa: float = _p("supply pressure ps, absolute", "Pa")


@dataclass(frozen=True)
class Muscle:
    """Identified volume and virtual piston area polynomials."""

    volume_coeffs: tuple[float, ...] = _p("b_i of V(z) = sum b_i z^i (eq. 7)", "m^(3-i)", 4)
    area_coeffs: tuple[float, ...] = _p("c_i of A(z) = sum c_i z^i (eq. 14)", "m^(2-i)", 6)
    hysteresis_fraction: float = _p(
        "alpha: share of the muscle force lost contracting / gained extending, "
        "F_m = (p - p0) A(z) (1 - alpha h) (0: no hysteresis)",
        "1",
    )
    hysteresis_length_m: float = _p(
        "delta: travel over which the direction state h reverses (Dahl length)", "m"
    )


@dataclass(frozen=True)
class Load:
    """Moving mass and bearing friction."""

    mass_kg: float = _p("total moving mass m_s", "kg")
    gravity_m_per_s2: float = _p("gravitational acceleration g", "m/s^2")
    coulomb_friction_N: float = _p("Coulomb friction f_c (eq. 9)", "N")
    viscous_friction_Ns_per_m: float = _p("viscous friction f_v (eq. 9)", "N s/m")
    friction_tanh_velocity_m_per_s: float = _p("epsilon in tanh(zdot/epsilon) (eq. 9)", "m/s")


@dataclass(frozen=True)
class Valve:
    """5/3 proportional valve: area gain, voltage range, dead zone with shifted zero."""

    area_gain_m2_per_V: float = _p("opening area per volt c (eq. 4)", "m^2/V")
    voltage_min_V: float = _p("lowest set-point voltage", "V")
    voltage_max_V: float = _p("highest set-point voltage", "V")
    zero_shift_V: float = _p("centre of the dead zone (shifted zero)", "V")
    deadzone_halfwidth_V: float = _p("half-width of the dead zone", "V")
    blend_width_V: float = _p(
        "effective voltage from which on the inverse is exact (dead-zone crossing)", "V"
    )
    safe_voltage_V: float = _p("voltage commanded on a fault", "V")
    flow_law: int = _p(
        "orifice law: 0 Saint-Venant (eq. 5, choked below b*), 1 ISO 6358 (critical ratio b, "
        "ellipse); area_gain_m2_per_V is then the choked-equivalent opening",
        "1",
        integer=True,
    )
    critical_ratio: float = _p("ISO 6358 critical pressure ratio b (used with flow_law = 1)", "1")
    spool_time_constant_s: float = _p(
        "time constant of the spool's first-order lag behind the set-point voltage (0: a "
        "static valve); the pressure supervision predicts the flow of the spool's position",
        "s",
    )


@dataclass(frozen=True)
class Sensors:
    """Resolution and noise of the position encoder and the pressure sensor."""

    encoder_resolution_m: float = _p("position encoder count", "m")
    pressure_noise_Pa: float = _p("standard deviation of the pressure reading's noise", "Pa")
    pressure_offset_Pa: float = _p(
        "constant offset of the pressure reading (reading = p + offset), subtracted from it", "Pa"
    )
    pressure_resolution_Pa: float = _p(
        "step of the pressure reading (ADC least significant bit; 0: continuous)", "Pa"
    )


@dataclass(frozen=True)
class Controller:
    """Design values of the cascaded controller and its fixed-rate loop."""

    sample_period_s: float = _p("sample period Ts", "s")
    force_loop_gain_per_s: float = _p("force-loop gain Kp (eq. 19)", "1/s")
    tracking_poles_per_s: tuple[float, ...] = _p("poles P0..P2 of the tracking loop", "1/s", 3)
    observer_poles_per_s: tuple[float, ...] = _p("poles O1, O2 of the observer", "1/s", 2)
    velocity_observer_pole_per_s: float = _p("triple pole of the velocity estimator", "1/s")
    friction_comp_velocity_m_per_s: float = _p("velocity scale of the Coulomb compensation", "m/s")
    z_min_m: float = _p("lower end of the operating range", "m")
    z_max_m: float = _p("upper end of the operating range", "m")
    pressure_min_Pa: float = _p("lowest desired pressure, absolute", "Pa")
    pressure_max_Pa: float = _p("highest desired pressure, absolute", "Pa")
    pressure_valid_max_Pa: float = _p("pressure reading above this is a fault, absolute", "Pa")
    range_return_speed_m_per_s: float = _p(
        "speed of the return into the operating range after leaving it (0: hold)", "m/s"
    )


@dataclass(frozen=True)
class Supervision:
    """Sensor supervision and the safe reaction to a sensor fault (model.supervision)."""

    reaction: float = _p(
        "reaction to a persistent sensor fault: 0 a controlled stop at stop_deceleration, then "
        "a hold (on the sensor that still works); 1 a hold at the safe voltage with a brake "
        "request",
        "1",
    )
    latch: float = _p(
        "1: a persistent sensor fault latches until it is acknowledged (ctrl_ack) or the "
        "controller is initialised again; 0: it clears as soon as its condition does",
        "1",
    )
    stop_deceleration_m_per_s2: float = _p("deceleration of the controlled stop", "m/s^2")
    pressure_bridge_s: float = _p(
        "longest pressure-reading fault bridged by the prediction; longer is persistent", "s"
    )
    encoder_bridge_s: float = _p(
        "longest encoder freeze bridged by the prediction; longer is persistent", "s"
    )
    flow_uncertainty: float = _p(
        "relative error of the model's pressure rate (valve flow, volume): allowance of the "
        "pressure residual",
        "1",
    )
    pressure_drift_Pa_per_s: float = _p(
        "pressure rate the model may miss at any flow (leakage, dead-zone error): allowance of "
        "the pressure residual",
        "Pa/s",
    )
    pressure_lag_s: float = _p(
        "unmodelled lag between the valve command and the pressure reading (spool, sensor, "
        "computation delay): allowance of the pressure residual",
        "s",
    )
    false_alarm_interval_s: float = _p(
        "mean time between false alarms of the pressure residual's noise threshold", "s"
    )
    jerk_uncertainty_m_per_s3: float = _p(
        "largest jerk of the trolley the reference does not contain: width of the encoder's "
        "innovation gate",
        "m/s^3",
    )
    hold_band: float = _p(
        "a start (ctrl_init) at rest and unbraked: the measured force (p - p0) A(z) must be within "
        "this fraction of m g of the weight",
        "1",
    )


@dataclass(frozen=True)
class RigParams:
    """Complete, validated parameter set of one rig (see ``params/reference_rig.toml``)."""

    gas: Gas
    muscle: Muscle
    load: Load
    valve: Valve
    sensors: Sensors
    controller: Controller
    supervision: Supervision

    def replace(self, **changes: float | tuple[float, ...]) -> RigParams:
        """Return a copy with fields changed, keys as ``"section.key"`` with dots as ``__``.

        Parameters
        ----------
        **changes
            For example ``load__mass_kg=100.0``.

        Returns
        -------
        RigParams
            The modified copy (not re-validated).
        """
        sections = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for dotted, value in changes.items():
            sec, key = dotted.split("__", 1)
            sections[sec] = dataclasses.replace(sections[sec], **{key: value})
        return RigParams(**sections)


SECTIONS: dict[str, type] = {
    "gas": Gas,
    "muscle": Muscle,
    "load": Load,
    "valve": Valve,
    "sensors": Sensors,
    "controller": Controller,
    "supervision": Supervision,
}

#: sections an older parameter file may still have, and why they are ignored (a
#: :class:`pamgen.model.param_errors.ParameterWarning` names them)
OBSOLETE_SECTIONS: dict[str, str] = {
    "table": (
        "obsolete since API 8.0 and ignored: the controller inverts the valve's flow exactly "
        "(model.valve_inverse.effective_voltage_for_flow), it has no inverse valve table; "
        "delete the section"
    ),
}


@dataclass(frozen=True)
class ScalarField:
    """One scalar slot of the flattened parameter vector (a vector parameter gives several)."""

    section: str
    key: str
    index: int | None
    doc: str
    unit: str

    @property
    def c_name(self) -> str:
        """Field name in the generated C struct (arrays keep their base name)."""
        return f"{self.section}_{self.key}"

    @property
    def c_ref(self) -> str:
        """C lvalue of this slot relative to a struct pointer, e.g. ``load_mass_kg``."""
        return self.c_name if self.index is None else f"{self.c_name}[{self.index}]"

    @property
    def dotted(self) -> str:
        """Name as in the TOML file, e.g. ``muscle.area_coeffs[2]``."""
        base = f"{self.section}.{self.key}"
        return base if self.index is None else f"{base}[{self.index}]"


def runtime_fields() -> list[ScalarField]:
    """Flattened real-valued parameters in declaration order (the C ``pam_params_t`` layout).

    Returns
    -------
    list of ScalarField
        The integer fields (the valve's flow law) are excluded: they are
        generation-time constants.
    """
    out: list[ScalarField] = []
    for sec, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            md = f.metadata
            if md["integer"]:
                continue
            if md["length"]:
                out += [
                    ScalarField(sec, f.name, i, md["doc"], md["unit"]) for i in range(md["length"])
                ]
            else:
                out.append(ScalarField(sec, f.name, None, md["doc"], md["unit"]))
    return out


def flatten(params: RigParams) -> list[float]:
    """Values of :func:`runtime_fields` in the same order.

    Parameters
    ----------
    params : RigParams
        The parameter set.

    Returns
    -------
    list of float
        One value per scalar slot.
    """
    vals: list[float] = []
    for sf in runtime_fields():
        v = getattr(getattr(params, sf.section), sf.key)
        vals.append(float(v if sf.index is None else v[sf.index]))
    return vals
