"""Checks of what is *computed* from a valid parameter file: the gains.

The parameter rules (:mod:`pamgen.model.param_checks`) bound every input; these checks make sure
that what the generator derives from them is usable in both builds of the C code: every gain
finite and zero or a normal single-precision number (see
:mod:`pamgen.model.param_rules.precision`).  A violation names the derived quantity and the
parameters it is computed from (its symbolic dependencies), so the user knows what to change.
They run after the parameter rules, in ``pamgen gains`` and ``pamgen generate``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pamgen.core.progress import StepFn, noop
from pamgen.model.float_checks import gain_dependencies, gain_names
from pamgen.model.gains import numeric_gains
from pamgen.model.gains import split_gains as _split
from pamgen.model.param_io import ParameterError, Violation, load_params
from pamgen.model.param_rules.precision import FLT_MAX, FLT_MIN, float_normal
from pamgen.model.parameters import RigParams
from pamgen.model.supervision import threshold_report

RULE = (
    f"must be finite and 0 or a normal single-precision number "
    f"({FLT_MIN:.6g} <= |x| <= {FLT_MAX:.6g}) for the float build"
)


def _evidence(x: float) -> str:
    if not math.isfinite(x):
        return f"got {x!r}"
    return f"got {x:.6g}"


def gain_violations(gains: Sequence[float]) -> list[Violation]:
    """Violations of the gain vector: one per non-finite or float-unrepresentable gain.

    Parameters
    ----------
    gains : sequence of float
        Flat gains in :data:`pamgen.model.gains.GAIN_FIELDS` order (double precision).

    Returns
    -------
    list of Violation
        Keyed ``gains.<name>[i]``; the rule names the parameters the gain is computed from.
    """
    out = []
    names = gain_names()
    if len(names) != len(gains):
        raise ValueError(f"gains: expected {len(names)} values, got {len(gains)}")
    for i, (name, g) in enumerate(zip(names, gains, strict=True)):
        if not (math.isfinite(g) and float_normal(g)):
            # the dependencies only when a gain is bad: they need the gain graph
            deps = gain_dependencies()[i]
            rule = f"{RULE}; it is computed from {', '.join(deps)} ({_evidence(g)})"
            out.append(Violation(f"gains.{name}", rule))
    return out


def checked_gains(params: RigParams, source: str = "<params>") -> dict[str, list[float]]:
    """The gains of a parameter set, refusing any that the C builds could not use.

    Parameters
    ----------
    params : RigParams
        A parameter set that passed the parameter rules.
    source : str
        Name of the parameter file, for the message.

    Returns
    -------
    dict
        :data:`pamgen.model.gains.GAIN_FIELDS` name to list of float.

    Raises
    ------
    ParameterError
        One violation per unusable gain.
    """
    g = numeric_gains(params)
    flat = [x for name in g for x in g[name]]
    errs = gain_violations(flat)
    if errs:
        raise ParameterError(source, errs)
    return _split(flat)


def gains_report(params_path: str, step: StepFn = noop) -> dict[str, object]:
    """Gains and design poles of a parameter file as a JSON-ready mapping.

    Parameters
    ----------
    params_path : str
        Parameter file.
    step : callable, optional
        Progress callback (two steps).

    Returns
    -------
    dict
        Every field of :data:`pamgen.model.gains.GAIN_FIELDS` (the 2x2 matrices as rows), and
        poles, observer_poles, velocity_observer_pole, sample_period_s, supervision
        (:func:`pamgen.model.supervision.threshold_report`).

    Raises
    ------
    ParameterError
        An invalid file, or gains that are not finite or not representable in single precision.
    """
    step("read the parameter file")
    params = load_params(params_path)
    step("derive the gains (SymPy, CasADi)")
    g = checked_gains(params, str(params_path))
    c = params.controller
    return {
        "K": g["K"],
        "V": g["V"],
        "H": g["H"],
        "poles": list(c.tracking_poles_per_s),
        "observer_poles": list(c.observer_poles_per_s),
        "velocity_observer_pole": c.velocity_observer_pole_per_s,
        "sample_period_s": c.sample_period_s,
        "obs_phi": [g["obs_phi"][0:2], g["obs_phi"][2:4]],
        "obs_gamma": [g["obs_gamma"][0:2], g["obs_gamma"][2:4]],
        "vel_gain": g["vel_gain"],
        "plaus": g["plaus"],
        "vel_pred_err": g["vel_pred_err"],
        "supervision": threshold_report(params),
    }
