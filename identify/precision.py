"""How precisely the data determine each identified value, against the aim it must meet.

A fit can pass every adequacy check (its residuals are the size the noise explains, without
structure) and still say little: with 20 kPa of pressure noise the friction moves give
f_c = 17.8 N for a true 14 N, a standard error of 2.6 N, and nothing else would tell.  Every
identified value here has a standard error (corrected for the correlation of neighbouring
smoothed samples) and an accuracy aim; a value whose two-standard-error band exceeds its aim
is a named :class:`~pamgen.identify.adequacy.Finding` of its file: the data do not determine it
well enough, and the message gives the noise the data show and what helps.

The aims are the identification's (``docs/identification.md``, issue 16): A(z) 0.5 % over the
operating range, the valve's area gain 0.5 %, its zero and dead zone 5 mV, f_c and f_v 10 %,
the sensor offset 0.5 kPa, the hysteresis share 20 % (of 3 % at least).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pamgen.identify.adequacy import Finding, noise_level
from pamgen.identify.effects import ForceBalanceFit, RampSamples
from pamgen.identify.friction import FrictionFit
from pamgen.identify.valve import ValveFit

#: the band that must lie within the aim: this many standard errors (about 95 %)
BAND_SE = 2.0
#: relative aims
AREA_AIM, GAIN_AIM, FRICTION_AIM, HYSTERESIS_AIM = 5.0e-3, 5.0e-3, 0.10, 0.20
#: absolute aims: valve zero and half-width (V), sensor offset (Pa), smallest hysteresis whose
#: relative aim applies (a share of 3 %: 20 % of it)
VOLTAGE_AIM_V, OFFSET_AIM_PA, HYSTERESIS_FLOOR = 5.0e-3, 500.0, 0.03
#: a friction coefficient's aim is relative, but at least this force at the moves' speed, N
#: (a bearing without friction has none to determine)
FRICTION_FLOOR_N = 0.5


@dataclass(frozen=True)
class _Value:
    name: str
    label: str
    value: float
    stderr: float
    aim: float
    unit: str
    noise: str


def _finding(v: _Value) -> Finding:
    band = BAND_SE * v.stderr
    ok = band <= v.aim
    if v.unit == "%":  # a relative value: its band and aim in per cent
        msg = (
            f"{v.label} +- {100 * band:.3g} % ({BAND_SE:g} standard errors), aim {100 * v.aim:g} %"
        )
    else:
        msg = (
            f"{v.label} = {v.value:.4g} {v.unit} +- {band:.3g} {v.unit} ({BAND_SE:g} standard "
            f"errors), aim {v.aim:.3g} {v.unit}"
        )
    if not ok:
        msg += (
            f": the data do not determine it to its aim; {v.noise}: longer or more runs, a "
            "quieter sensor or a finer encoder narrow the band"
        )
    return Finding(v.name, ok, band / v.aim if v.aim > 0 else float("inf"), 1.0, msg)


def _noise_text(where: str, sigma_p: float, sigma_z: float | None = None) -> str:
    pos = "" if sigma_z is None else f" and {sigma_z:.3g} m of position noise"
    return f"{where} shows {sigma_p:.4g} Pa of pressure noise{pos} (from the second differences)"


def precision_findings(
    fb: ForceBalanceFit, smp: RampSamples, fric: FrictionFit | None, valve: ValveFit
) -> list[Finding]:
    """One finding per identified value: its two-standard-error band against its aim.

    Parameters
    ----------
    fb : ForceBalanceFit
        The ramps' fit (A(z), offset, hysteresis, and f_c without friction moves).
    smp : RampSamples
        The ramps' samples and noise levels.
    fric : FrictionFit or None
        The friction moves' fit.
    valve : ValveFit
        The valve fit.

    Returns
    -------
    list of Finding
        Named ``<file>.precision.<value>`` (``area.precision.A``, ``friction.precision.f_c``,
        ``valve.precision.u_0``, ...): the file the value comes from first.
    """
    ramps = _noise_text("area.csv", smp.sigma_p_Pa, smp.sigma_z_m)
    vessel = _noise_text(
        "valve.csv",
        float(np.median([noise_level(r.p_Pa) for r in valve.runs if r.p_Pa.size > 10] or [0.0])),
    )
    vals = [
        _Value(
            "area.precision.A",
            "A(z) over the operating range",
            1.0,
            fb.area_rel_stderr,
            AREA_AIM,
            "%",
            ramps,
        )
    ]
    if "offset" in fb.estimated:
        se = fb.stderr["offset_Pa"]
        vals.append(
            _Value(
                "area.precision.offset",
                "pressure offset",
                fb.offset_Pa,
                se,
                OFFSET_AIM_PA,
                "Pa",
                ramps,
            )
        )
    if "hysteresis" in fb.estimated:
        aim = HYSTERESIS_AIM * max(abs(fb.hysteresis), HYSTERESIS_FLOOR)
        se = fb.stderr["hysteresis"]
        vals.append(
            _Value(
                "area.precision.hysteresis", "hysteresis share", fb.hysteresis, se, aim, "", ramps
            )
        )
    if fric is not None:
        speed = max((abs(s) for s in fric.speeds_m_per_s), default=0.0)
        for key, label, value in (
            ("coulomb", "f_c", fric.coulomb_N),
            ("viscous", "f_v", fric.viscous_Ns_per_m),
        ):
            if key not in fric.identified:
                continue
            floor = FRICTION_FLOOR_N / (speed if key == "viscous" and speed > 0 else 1.0)
            aim = max(FRICTION_AIM * abs(value), floor)
            unit = "N" if key == "coulomb" else "N s/m"
            vals.append(
                _Value(
                    f"friction.precision.{label}", label, value, fric.stderr[key], aim, unit, ramps
                )
            )
    elif "coulomb" in fb.estimated:
        aim = max(FRICTION_AIM * abs(fb.coulomb_N), FRICTION_FLOOR_N)
        se = fb.stderr["coulomb_N"]
        vals.append(_Value("area.precision.f_c", "f_c (ramps)", fb.coulomb_N, se, aim, "N", ramps))
    se = valve.stderr
    vals += [
        _Value(
            "valve.precision.c",
            "area gain c",
            valve.area_gain_m2_per_V,
            se["area_gain_m2_per_V"],
            GAIN_AIM * valve.area_gain_m2_per_V,
            "m^2/V",
            vessel,
        ),
        _Value(
            "valve.precision.u_0",
            "zero u_0",
            valve.zero_shift_V,
            se["zero_shift_V"],
            VOLTAGE_AIM_V,
            "V",
            vessel,
        ),
        _Value(
            "valve.precision.h",
            "dead-zone half-width h",
            valve.deadzone_halfwidth_V,
            se["deadzone_halfwidth_V"],
            VOLTAGE_AIM_V,
            "V",
            vessel,
        ),
    ]
    return [_finding(v) for v in vals]
