"""Parameters of the independent truth plant: one flat vector shared by Python and C.

The plant reads the rig's physical constants from the same TOML parameter file as the
controller, with its own small reader (:func:`read_rig_file`): the file is validated by
:func:`pamgen.model.param_io.load_params` (so a bad file is reported key by key), then the
values the plant needs are taken from the TOML tables directly.  Nothing of the controller's
model (A(z), V(z), the valve law, friction, gains) is used.

:data:`FIELDS` is the layout of ``pam_rig_params_t`` in ``sim/rig/csrc/pam_rig.h`` (a struct of
doubles in this order; the C library reports its field names and :mod:`pamgen.sim.rig.cplant`
checks them at load time).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.model.param_io import load_params
from pamgen.sim.rig.effects import default_effects

#: (name, unit, meaning) of every slot of the parameter vector, in C struct order
FIELDS: tuple[tuple[str, str, str], ...] = (
    ("R", "J/(kg K)", "specific gas constant"),
    ("T", "K", "gas temperature in the muscle (and of the ambient air)"),
    ("T_s", "K", "supply temperature"),
    ("chi", "1", "polytropic exponent"),
    ("eta", "1", "heat capacity ratio"),
    ("p0", "Pa", "ambient pressure, absolute"),
    ("ps", "Pa", "supply pressure, absolute"),
    ("b0", "m^3", "V(z) coefficient z^0 (scale applied)"),
    ("b1", "m^2", "V(z) coefficient z^1"),
    ("b2", "m", "V(z) coefficient z^2"),
    ("b3", "1", "V(z) coefficient z^3"),
    ("c0", "m^2", "A(z) coefficient z^0 (scale applied)"),
    ("c1", "m", "A(z) coefficient z^1"),
    ("c2", "1", "A(z) coefficient z^2"),
    ("c3", "1/m", "A(z) coefficient z^3"),
    ("c4", "1/m^2", "A(z) coefficient z^4"),
    ("c5", "1/m^3", "A(z) coefficient z^5"),
    ("shape_amp", "1", "A(z) shape error amplitude"),
    ("shape_k", "rad/m", "A(z) shape error wave number 2 pi cycles / (z_max - z_min)"),
    ("shape_z0", "m", "A(z) shape error origin (z_min)"),
    ("shape_phase", "rad", "A(z) shape error phase"),
    ("mass", "kg", "moving mass before a mass step"),
    ("g", "m/s^2", "gravitational acceleration"),
    ("fc", "N", "Coulomb friction"),
    ("fv", "N s/m", "viscous friction"),
    ("eps", "m/s", "tanh regularisation velocity of the Coulomb/Stribeck term"),
    ("friction_model", "1", "0: tanh Coulomb (eq. 9), 1: Stribeck"),
    ("fs", "N", "static friction (Stribeck)"),
    ("vs", "m/s", "Stribeck velocity"),
    ("valve_c", "m^2/V", "opening area per volt beyond the dead zone (scale applied)"),
    ("u_min", "V", "lowest command voltage"),
    ("u_max", "V", "highest command voltage"),
    ("u_zero", "V", "centre of the dead zone (shifted zero)"),
    ("u_half", "V", "dead-zone half-width (scale applied)"),
    ("flow_model", "1", "0: Saint-Venant, 1: ISO 6358"),
    ("iso_C", "m^3/(s Pa V)", "ISO 6358 sonic conductance per volt of opening"),
    ("iso_b", "1", "ISO 6358 critical pressure ratio"),
    ("rho0", "kg/m^3", "ISO 6358 reference density (ISO 8778: 1.185)"),
    ("T0", "K", "ISO 6358 reference temperature (ISO 8778: 293.15)"),
    ("leak_area", "m^2", "closed-centre leakage orifice, to supply and to exhaust each"),
    ("r_lam", "1", "pressure ratio above which the orifice flow is laminar (linear)"),
    ("spool_model", "1", "0: first-order lag, 1: second order"),
    ("spool_tau", "s", "first-order spool time constant"),
    ("spool_wn", "rad/s", "second-order spool natural frequency"),
    ("spool_zeta", "1", "second-order spool damping ratio"),
    ("hys_alpha", "1", "hysteresis: share of F_m"),
    ("hys_delta", "m", "hysteresis: Dahl length"),
    ("sens_tau", "s", "pressure-sensor lag (0: off)"),
    ("sens_offset", "Pa", "pressure-sensor offset"),
    ("enc_res", "m", "encoder count"),
    ("enc_floor", "1", "0: rounded encoder, 1: floor (counter)"),
    ("delay", "1", "samples of command delay"),
    ("mass_step_t", "s", "time of a mass step (< 0: none)"),
    ("mass_after", "kg", "mass after the step"),
    ("z_lo", "m", "lower end of the physical domain (fully deflated muscle)"),
    ("z_hi", "m", "upper end of the physical domain (A(z) reaches 0)"),
    ("rtol", "1", "relative tolerance of the integrator"),
    ("atol_scale", "1", "factor on the absolute tolerances"),
    ("z_stop", "m", "lower end stop (the fully deflated muscle): the trolley rests on it"),
)
NAMES: tuple[str, ...] = tuple(f[0] for f in FIELDS)
INDEX: dict[str, int] = {n: i for i, n in enumerate(NAMES)}

#: plant state: name, unit
STATES: tuple[tuple[str, str], ...] = (
    ("p", "Pa"),
    ("z", "m"),
    ("zdot", "m/s"),
    ("spool", "V"),
    ("spool_rate", "V/s"),
    ("hys", "1"),
    ("p_sensor", "Pa"),
)
N_STATES = len(STATES)
#: absolute tolerances of the states (times atol_scale)
ATOL: tuple[float, ...] = (1e-4, 1e-11, 1e-9, 1e-8, 1e-5, 1e-9, 1e-4)

#: ISO 8778 standard reference atmosphere (used by ISO 6358)
RHO0_KG_PER_M3, T0_K = 1.185, 293.15


class RigFileError(ValueError):
    """The parameter file lacks a value the independent plant needs."""


def read_rig_file(path: str | Path) -> dict[str, Any]:
    """Read the rig constants the plant needs from a parameter file.

    The file is first validated by :func:`pamgen.model.param_io.load_params` (a
    :class:`~pamgen.model.param_io.ParameterError` names every bad key), then read as TOML.

    Parameters
    ----------
    path : str or Path
        The parameter file.

    Returns
    -------
    dict
        ``{"gas": {...}, "muscle": {...}, "load": {...}, "valve": {...}, "controller": {...}}``.
    """
    load_params(path, design=False)  # validation only; a true rig needs no design rules
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    return {sec: dict(data[sec]) for sec in ("gas", "muscle", "load", "valve", "controller")}


def _poly_root(coeffs: list[float], lo: float, hi: float) -> float:
    """Smallest real root of sum c_i z^i in (lo, hi], or hi if none."""
    roots = np.roots(list(reversed(coeffs)))
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-12 and lo < r.real <= hi)
    return float(real[0]) if real else hi


def saint_venant_choked(eta: float, R: float, T: float) -> float:
    """Choked Saint-Venant flow per unit area and upstream pressure, s/m.

    ``psi_max = sqrt(2 eta/(R T (eta-1)) (b*^(2/eta) - b*^((eta+1)/eta)))`` with
    ``b* = (2/(eta+1))^(eta/(eta-1))``.
    """
    bstar = (2.0 / (eta + 1.0)) ** (eta / (eta - 1.0))
    inner = bstar ** (2.0 / eta) - bstar ** ((eta + 1.0) / eta)
    return math.sqrt(2.0 * eta / (R * T * (eta - 1.0)) * inner)


@dataclass(frozen=True)
class RigVector:
    """The plant's parameter vector with access by name.

    Attributes
    ----------
    values : numpy.ndarray
        :data:`FIELDS` layout, float64.
    """

    values: np.ndarray

    def __getattr__(self, name: str) -> float:
        if name in INDEX:
            return float(self.values[INDEX[name]])
        raise AttributeError(name)

    def replace(self, **changes: float) -> RigVector:
        """A copy with some slots changed."""
        v = self.values.copy()
        for k, x in changes.items():
            v[INDEX[k]] = float(x)
        return RigVector(v)


def build_rig(
    rig_file: dict[str, Any],
    truth: dict[str, Any],
    effects: dict[str, dict[str, Any]] | None = None,
) -> RigVector:
    """Assemble the plant's parameter vector.

    Parameters
    ----------
    rig_file : dict
        From :func:`read_rig_file`.
    truth : dict
        The scenario's basic truth keys: ``spool_tau_s``, ``encoder_resolution_m`` and
        optionally ``mass_step_time_s``, ``mass_step_kg``.
    effects : dict, optional
        Validated effect tables (:func:`pamgen.sim.rig.effects.validate_effects`); defaults: all
        off.

    Returns
    -------
    RigVector
        The vector.
    """
    e = default_effects() if effects is None else effects
    gas, mus, load, valve, ctl = (
        rig_file[s] for s in ("gas", "muscle", "load", "valve", "controller")
    )
    sc, sh, hy, va = e["scale"], e["area_shape"], e["hysteresis"], e["valve"]
    fr, se = e["friction"], e["pressure_sensor"]
    b = [float(x) * sc["volume"] for x in mus["volume_coeffs"]]
    c = [float(x) * sc["area"] for x in mus["area_coeffs"]]
    span = float(ctl["z_max_m"]) - float(ctl["z_min_m"])
    valve_c = float(valve["area_gain_m2_per_V"]) * sc["valve_gain"]
    eta, R = float(gas["heat_capacity_ratio"]), float(gas["R_J_per_kgK"])
    iso_C = va["sonic_conductance_m3_per_sPa_per_V"]
    if iso_C <= 0.0:  # same choked flow as Saint-Venant at the same opening, at T0
        iso_C = valve_c * saint_venant_choked(eta, R, T0_K) / RHO0_KG_PER_M3
    else:
        iso_C *= sc["valve_gain"]
    step_t, step_m = truth.get("mass_step_time_s"), truth.get("mass_step_kg")
    mass = float(load["mass_kg"]) * sc["mass"]
    vals = {
        "R": R,
        "T": float(gas["T_K"]),
        "T_s": float(gas["supply_T_K"]),
        "chi": float(gas["polytropic_exponent"]),
        "eta": eta,
        "p0": float(gas["ambient_pressure_Pa"]),
        "ps": float(gas["supply_pressure_Pa"]),
        **{f"b{i}": b[i] for i in range(4)},
        **{f"c{i}": c[i] for i in range(6)},
        "shape_amp": sh["amplitude"],
        "shape_k": 2.0 * math.pi * sh["cycles"] / span,
        "shape_z0": float(ctl["z_min_m"]),
        "shape_phase": sh["phase_rad"],
        "mass": mass,
        "g": float(load["gravity_m_per_s2"]),
        "fc": float(load["coulomb_friction_N"]) * sc["coulomb"],
        "fv": float(load["viscous_friction_Ns_per_m"]) * sc["viscous"],
        "eps": float(load["friction_tanh_velocity_m_per_s"]),
        "friction_model": 1.0 if fr["model"] == "stribeck" else 0.0,
        "fs": fr["static_N"] * sc["coulomb"],
        "vs": fr["stribeck_velocity_m_per_s"],
        "valve_c": valve_c,
        "u_min": float(valve["voltage_min_V"]),
        "u_max": float(valve["voltage_max_V"]),
        "u_zero": float(valve["zero_shift_V"]),
        "u_half": float(valve["deadzone_halfwidth_V"]) * sc["deadzone"],
        "flow_model": 1.0 if va["flow"] == "iso6358" else 0.0,
        "iso_C": iso_C,
        "iso_b": va["critical_ratio"],
        "rho0": RHO0_KG_PER_M3,
        "T0": T0_K,
        "leak_area": va["leak_area_m2"],
        "r_lam": va["laminar_ratio"],
        "spool_model": 1.0 if va["spool"] == "second-order" else 0.0,
        "spool_tau": float(truth["spool_tau_s"]),
        "spool_wn": 2.0 * math.pi * va["spool_frequency_Hz"],
        "spool_zeta": va["spool_damping"],
        "hys_alpha": hy["fraction"],
        "hys_delta": hy["displacement_m"],
        "sens_tau": se["tau_s"],
        "sens_offset": se["offset_Pa"],
        "enc_res": float(truth["encoder_resolution_m"]),
        "enc_floor": 1.0 if e["encoder"]["quantisation"] == "floor" else 0.0,
        "delay": float(e["delay"]["samples"]),
        "mass_step_t": -1.0 if step_t is None else float(step_t),
        "mass_after": mass if step_m is None else float(step_m) * sc["mass"],
        "z_lo": -0.01,
        "z_hi": _poly_root(c, 0.0, 1.0),
        "rtol": e["integrator"]["rtol"],
        "atol_scale": e["integrator"]["atol_scale"],
        "z_stop": 0.0,  # z = 0 is the fully deflated muscle (params/reference_rig.toml)
    }
    missing = set(NAMES) - set(vals)
    if missing:  # a programming error, not the user's
        raise RuntimeError(f"rig vector misses {sorted(missing)}")
    return RigVector(np.array([vals[n] for n in NAMES], float))
