"""Run every identification experiment of a data directory and assemble the parameter set.

Physical values come from the fits: ``muscle.area_coeffs`` (area), ``muscle.volume_coeffs``
(volume), ``valve.area_gain_m2_per_V``, ``valve.zero_shift_V``, ``valve.deadzone_halfwidth_V``,
``valve.flow_law``, ``valve.critical_ratio`` (valve) and ``load.coulomb_friction_N``,
``load.viscous_friction_Ns_per_m`` (friction, where the data allow); the effects
``sensors.pressure_offset_Pa`` and ``muscle.hysteresis_fraction`` (area ramps, issue 16).
Everything else -- gas constants and pressures, the operating load, eps, the
voltage range, the controller's design values, the table sizes -- is carried over from the base
parameter file.  ``valve.safe_voltage_V`` follows the identified zero when the base file had it
at its own zero (the reference rig does); otherwise it is kept.

Area and friction depend on each other (eq. 13 needs f_c, the friction moves need A(z)): the
area is fitted with the base friction, the friction with that area, and so on; two rounds
settle it (the friction fit does not depend on the area's level, see
:mod:`pamgen.identify.friction`).
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.identify.adequacy import Finding
from pamgen.identify.area import AreaFit, read_area
from pamgen.identify.area_effects import EFFECT_SIGNIFICANCE, identify_area_effects
from pamgen.identify.checks import (
    AdequacyWarning,
    area_findings,
    friction_findings,
    valve_findings,
)
from pamgen.identify.effects import ForceBalanceFit, RampSamples
from pamgen.identify.friction import FrictionFit, identify_friction, read_friction
from pamgen.identify.io import IdentificationError, warn
from pamgen.identify.precision import precision_findings
from pamgen.identify.valve import ValveFit, identify_valve
from pamgen.identify.volume import VolumeFit, identify_volume
from pamgen.model.param_io import ParameterError, params_from_dict, params_to_dict
from pamgen.model.parameters import RigParams
from pamgen.model.valve_flow import ISO_6358, SAINT_VENANT

#: experiment name -> file in the data directory (friction is optional)
EXPERIMENTS: dict[str, str] = {
    "area": "area.csv",
    "volume": "volume.csv",
    "valve": "valve.csv",
    "friction": "friction.csv",
}
OPTIONAL = ("friction",)
#: rounds of the area <-> friction iteration
ROUNDS = 2


@dataclass(frozen=True)
class Identification:
    """Everything identified from one data directory.

    Attributes
    ----------
    params : RigParams
        The complete, validated parameter set.
    base : RigParams
        The base set the non-identified values come from.
    area, volume, valve : AreaFit, VolumeFit, ValveFit
        The fits.
    friction : FrictionFit or None
        The friction fit (None without ``friction.csv``).
    data_dir : Path
        The data directory.
    digest : str
        SHA-256 over the names and contents of the files used.
    notes : list of str
        Every warning issued.
    effects : ForceBalanceFit or None
        The ramps' force balance: pressure offset, hysteresis, Coulomb friction.
    samples : RampSamples or None
        The ramps' moving samples and the data's noise level.
    findings : list of Finding
        Every adequacy check (:mod:`pamgen.identify.checks`), passed or not.
    """

    params: RigParams
    base: RigParams
    area: AreaFit
    volume: VolumeFit
    valve: ValveFit
    friction: FrictionFit | None
    data_dir: Path
    digest: str
    notes: list[str] = field(default_factory=list)
    effects: ForceBalanceFit | None = None
    samples: RampSamples | None = None
    findings: list[Finding] = field(default_factory=list)

    def effect_values(self) -> dict[str, float | str]:
        """The raw estimates of the effects (``effects.*``), as fitted.

        The parameter file holds what the controller uses of them
        (:meth:`identified_values`): ``sensors.pressure_offset_Pa``,
        ``muscle.hysteresis_fraction`` (a negative estimate as 0), ``valve.flow_law`` and
        ``valve.critical_ratio``.  The ramps' own Coulomb friction and the ISO conductance
        have no key (``valve.area_gain_m2_per_V`` is its choked equivalent).

        Returns
        -------
        dict
            Pressure offset (Pa), hysteresis share (1), the ramps' own Coulomb friction (N,
            a cross-check of ``load.coulomb_friction_N``), the valve's flow law and, for ISO
            6358, its critical ratio and sonic conductance per volt.
        """
        out: dict[str, float | str] = {}
        e = self.effects
        if e is not None:
            out["effects.pressure_offset_Pa"] = e.offset_Pa
            out["effects.hysteresis_fraction"] = e.hysteresis
            out["effects.ramp_coulomb_friction_N"] = e.coulomb_N
        out["effects.valve_flow"] = self.valve.flow
        if self.valve.iso is not None and self.valve.flow == "iso6358":
            out["effects.valve_critical_ratio"] = self.valve.iso.critical_ratio
            out["effects.valve_sonic_conductance_m3_per_sPa_per_V"] = (
                self.valve.iso.conductance_m3_per_sPa_per_V
            )
        return out

    def failed_findings(self) -> list[Finding]:
        """The adequacy checks that failed."""
        return [f for f in self.findings if not f.ok]

    def identified_values(self) -> dict[str, float | tuple[float, ...]]:
        """Identified keys (``section.key``) and their values."""
        p = self.params
        out: dict[str, float | tuple[float, ...]] = {
            "muscle.area_coeffs": p.muscle.area_coeffs,
            "muscle.volume_coeffs": p.muscle.volume_coeffs,
            "valve.area_gain_m2_per_V": p.valve.area_gain_m2_per_V,
            "valve.zero_shift_V": p.valve.zero_shift_V,
            "valve.deadzone_halfwidth_V": p.valve.deadzone_halfwidth_V,
            "valve.flow_law": p.valve.flow_law,
        }
        if p.valve.flow_law == ISO_6358:
            out["valve.critical_ratio"] = p.valve.critical_ratio
        if self.effects is not None:
            if "offset" in self.effects.estimated:
                out["sensors.pressure_offset_Pa"] = p.sensors.pressure_offset_Pa
            if "hysteresis" in self.effects.estimated:
                out["muscle.hysteresis_fraction"] = p.muscle.hysteresis_fraction
        if self.friction is None and self.effects is not None:
            if "coulomb" in self.effects.estimated:
                out["load.coulomb_friction_N"] = p.load.coulomb_friction_N
        if self.friction is not None:
            if "coulomb" in self.friction.identified:
                out["load.coulomb_friction_N"] = p.load.coulomb_friction_N
            if "viscous" in self.friction.identified:
                out["load.viscous_friction_Ns_per_m"] = p.load.viscous_friction_Ns_per_m
        return out


def _files(d: Path) -> dict[str, Path]:
    if not d.is_dir():
        raise IdentificationError(d, "no such data directory")
    missing = [f for k, f in EXPERIMENTS.items() if k not in OPTIONAL and not (d / f).is_file()]
    if missing:
        raise IdentificationError(
            d, f"missing experiment file(s) {', '.join(missing)} (see docs/identification.md)"
        )
    return {k: d / f for k, f in EXPERIMENTS.items() if (d / f).is_file()}


def _digest(files: dict[str, Path]) -> str:
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(files[name].name.encode() + b"\0" + files[name].read_bytes() + b"\0")
    return h.hexdigest()


def _area_and_friction(
    files: dict[str, Path], base: RigParams, z_range: tuple[float, float]
) -> tuple[AreaFit, FrictionFit | None, ForceBalanceFit, RampSamples]:
    """A(z) with offset, hysteresis and f_c from the ramps; f_c, f_v from the moves.

    Rounds: the ramps' fit needs f_v (too slow to show it), the friction moves need A(z), the
    offset and the hysteresis.  The final f_c is the moves' (eq. 9 at cruise); without
    ``friction.csv`` it is the ramps' own estimate.
    """
    tab = read_area(files["area"])
    fr = (base.load.coulomb_friction_N, base.load.viscous_friction_Ns_per_m)
    ftab = read_friction(files["friction"]) if "friction" in files else None
    with warnings.catch_warnings():  # the first rounds repeat the last round's warnings
        warnings.simplefilter("ignore")
        for _ in range(ROUNDS - 1):
            area, fb, _smp = identify_area_effects(tab, base.gas, base.load, fr, z_range)
            if ftab is not None:
                fric = identify_friction(
                    ftab, area.coeffs, base.gas, base.load, fr, fb.offset_Pa, fb.hysteresis
                )
                fr = (fric.coulomb_N, fric.viscous_Ns_per_m)
    area, fb, smp = identify_area_effects(tab, base.gas, base.load, fr, z_range)
    if ftab is None:
        return area, None, fb, smp
    fric = identify_friction(
        ftab, area.coeffs, base.gas, base.load, fr, fb.offset_Pa, fb.hysteresis
    )
    return area, fric, fb, smp


def _effect_notes(d: Path, fb: ForceBalanceFit, fric: FrictionFit | None) -> None:
    """Warn where the ramps' and the moves' Coulomb friction disagree (f_c is effective)."""
    if fric is None or "coulomb" not in fric.identified or "coulomb" not in fb.estimated:
        return
    diff = fric.coulomb_N - fb.coulomb_N
    se = float(np.hypot(fb.stderr.get("coulomb_N", 0.0), fric.stderr.get("coulomb", 0.0)))
    if abs(diff) > max(EFFECT_SIGNIFICANCE * se, 0.15 * abs(fric.coulomb_N), 1.0):
        warn(
            d,
            f"Coulomb friction differs between the slow ramps ({fb.coulomb_N:.3g} N) and the "
            f"cruising moves ({fric.coulomb_N:.3g} N): friction depends on speed beyond eq. 9 "
            "(Stribeck?) or hysteresis is not proportional to the force; f_c is effective",
        )


def _work_balance(files: dict[str, Path], params: RigParams) -> None:
    """Warn where A(z) exceeds dV/dz: the muscle would give more work than the gas supplies."""
    lo, hi = params.controller.z_min_m, params.controller.z_max_m
    z = np.linspace(lo, hi, 401)
    dv = npoly.polyval(z, npoly.polyder(np.asarray(params.muscle.volume_coeffs)))
    ratio = dv / npoly.polyval(z, params.muscle.area_coeffs)
    if ratio.min() < 1.0:
        i = int(np.argmin(ratio))
        warn(
            f"{files['area']} and {files['volume']}",
            f"dV/dz = {ratio[i]:.3f} A(z) at z = {z[i]:.4f} m: by the energy balance "
            "(eq. 10-11) the virtual piston area cannot exceed dV/dz; check both experiments",
        )


def assemble(
    base: RigParams,
    area: AreaFit,
    volume: VolumeFit,
    valve: ValveFit,
    friction: FrictionFit | None,
    effects: ForceBalanceFit | None = None,
) -> RigParams:
    """Base parameters with the identified values substituted (not yet validated).

    Parameters
    ----------
    base : RigParams
        Base parameter set.
    area, volume, valve : AreaFit, VolumeFit, ValveFit
        The fits.
    friction : FrictionFit or None
        The friction fit, if any.
    effects : ForceBalanceFit, optional
        The ramps' fit: gives f_c when there is no friction fit, and the pressure offset and
        the hysteresis share that A(z) was fitted with (the controller must use the same, or
        its A(z) is off by them: a negative hysteresis estimate is written as 0).

    Returns
    -------
    RigParams
        The combined set.
    """
    bv = base.valve
    safe = (
        valve.zero_shift_V
        if abs(bv.safe_voltage_V - bv.zero_shift_V) < 1e-12
        else bv.safe_voltage_V
    )
    changes: dict[str, float | tuple[float, ...]] = {
        "muscle__area_coeffs": area.coeffs,
        "muscle__volume_coeffs": volume.coeffs,
        "valve__area_gain_m2_per_V": valve.area_gain_m2_per_V,
        "valve__zero_shift_V": valve.zero_shift_V,
        "valve__deadzone_halfwidth_V": valve.deadzone_halfwidth_V,
        "valve__safe_voltage_V": safe,
    }
    if valve.flow == "iso6358" and valve.iso is not None:
        changes["valve__flow_law"] = ISO_6358
        changes["valve__critical_ratio"] = valve.iso.critical_ratio
    else:
        changes["valve__flow_law"] = SAINT_VENANT
    if effects is not None:
        if "offset" in effects.estimated:
            changes["sensors__pressure_offset_Pa"] = effects.offset_Pa
        if "hysteresis" in effects.estimated:
            changes["muscle__hysteresis_fraction"] = max(0.0, effects.hysteresis)
    if friction is not None:
        changes["load__coulomb_friction_N"] = friction.coulomb_N
        changes["load__viscous_friction_Ns_per_m"] = friction.viscous_Ns_per_m
    elif effects is not None and "coulomb" in effects.estimated:
        changes["load__coulomb_friction_N"] = max(0.0, effects.coulomb_N)
    return base.replace(**changes)


#: progress steps of :func:`identify_dir`
IDENTIFY_STEPS = 4


def _noop(label: str) -> None:
    """No progress."""


@dataclass(frozen=True)
class PlantFits:
    """The fits of the muscle and the load, before the valve's (its fit needs their offset).

    Attributes
    ----------
    area, volume : AreaFit, VolumeFit
        The fits.
    friction : FrictionFit or None
        The friction fit, if any.
    friction_tanh_velocity_m_per_s : float
        The tanh velocity of the friction curve (a base value, not identified), m/s.
    """

    area: AreaFit
    volume: VolumeFit
    friction: FrictionFit | None
    friction_tanh_velocity_m_per_s: float


def identify_dir(
    data_dir: str | Path,
    base: RigParams,
    step: Callable[[str], None] = _noop,
    on_plant_fits: Callable[[PlantFits], None] | None = None,
) -> Identification:
    """Identify every experiment of a data directory.

    Parameters
    ----------
    data_dir : str or Path
        Directory with ``area.csv``, ``volume.csv``, ``valve.csv`` and optionally
        ``friction.csv`` (``docs/identification.md``).
    base : RigParams
        Where the values that are not identified come from; its operating range is where the
        fits must be valid.
    step : callable, optional
        Progress callback, called :data:`IDENTIFY_STEPS` times.
    on_plant_fits : callable, optional
        Called with the :class:`PlantFits` as soon as they exist, before the valve is fitted
        (``pamgen reidentify`` draws their figures meanwhile).

    Returns
    -------
    Identification
        The validated parameter set and every fit.

    Raises
    ------
    IdentificationError
        Naming the file and the problem, or the data directory when the identified set as a
        whole breaks a rule of the parameter file.
    """
    d = Path(data_dir)
    files = _files(d)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        z_range = (base.controller.z_min_m, base.controller.z_max_m)
        step("volume V(z)")
        volume = identify_volume(files["volume"], z_range)
        step("area A(z), offset, hysteresis and friction")
        area, fric, fb, smp = _area_and_friction(files, base, z_range)
        if on_plant_fits is not None:
            on_plant_fits(PlantFits(area, volume, fric, base.load.friction_tanh_velocity_m_per_s))
        step("valve flow map and shape")
        valve = identify_valve(files["valve"], base.gas, fb.offset_Pa)
        step("assemble and check")
        if fric is None:
            warn(
                d, "no friction.csv: f_v carried over from the base parameters, f_c from the ramps"
            )
        _effect_notes(d, fb, fric)
        findings = _findings(files, base, fb, smp, fric, valve)
        params = assemble(base, area, volume, valve, fric, fb)
        _work_balance(files, params)
        try:
            params = params_from_dict(params_to_dict(params), f"parameters identified from {d}")
        except ParameterError as exc:
            rules = "; ".join(str(v) for v in exc.violations)
            raise IdentificationError(
                d, f"the identified parameters break the parameter file's rules: {rules}"
            ) from exc
    for w in caught:  # re-issue to the caller's filters, keep the text for the report
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    notes = [str(w.message) for w in caught]
    return Identification(
        params, base, area, volume, valve, fric, d, _digest(files), notes, fb, smp, findings
    )


def _findings(
    files: dict[str, Path],
    base: RigParams,
    fb: ForceBalanceFit,
    smp: RampSamples,
    fric: FrictionFit | None,
    valve: ValveFit,
) -> list[Finding]:
    """Run every adequacy check and warn (:class:`AdequacyWarning`) for each that fails."""
    out = area_findings(fb, smp, smp.sample_period_s)
    if fric is not None:
        out += friction_findings(
            fric,
            fb.coeffs,
            smp.sigma_p_Pa,
            smp.sigma_z_m,
            fric.sample_period_s,
            base.load.gravity_m_per_s2,
        )
    out += valve_findings(valve, base.gas, valve.sample_period_s)
    out += precision_findings(fb, smp, fric, valve)
    for f in out:
        if not f.ok:
            where = {"area": files["area"], "valve": files["valve"]}.get(
                f.name.split(".")[0], files.get("friction", files["area"])
            )
            warnings.warn(f"{where}: [{f.name}] {f.message}", AdequacyWarning, stacklevel=2)
    return out
