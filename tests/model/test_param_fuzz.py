"""Fuzzing the loader in-process: any bytes, any drawn rig -- a ParameterError or a usable set.

Seeded (``derandomize``) and bounded: hostile files (``tests.support.hostile_params.hostile_files``:
mutations, truncations, byte flips, nesting, in-range draws) and physically plausible rigs with
every field of the feasibility rules drawn at once.  A set the loader accepts has finite gains
in double and in the float build; a refused one names keys of the file (or its gains), never a
rule that "could not be evaluated" on values inside their ranges.
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pamgen.model.float_checks import float_gain_violations
from pamgen.model.gains import numeric_gains
from pamgen.model.param_io import ParameterError, params_from_dict, parse_params
from tests.support.hostile_params import hostile_files, reference_data

FUZZ = settings(
    max_examples=120,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@FUZZ
@given(hostile_files())
def test_any_bytes_load_or_name_their_keys(item):
    _, raw = item
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            p = parse_params(raw, "fuzz.toml")
        except ParameterError as exc:
            assert exc.violations and all(v.key and v.rule for v in exc.violations)
            assert str(exc).startswith("invalid parameter file fuzz.toml")
            return
    g = numeric_gains(p)
    assert all(np.isfinite(x) for v in g.values() for x in v)


def _log(lo: float, hi: float):
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


RIG = st.fixed_dictionaries(
    {
        "mass": _log(0.05, 500.0),
        "coulomb": st.one_of(st.just(0.0), _log(0.01, 2000.0)),
        "viscous": st.one_of(st.just(0.0), _log(0.1, 5e4)),
        "area_scale": _log(1e-3, 10.0),
        "valve": _log(1e-9, 1e-4),
        "noise": st.one_of(st.just(0.0), _log(1.0, 5e4)),
        "kp": _log(1.0, 5e3),
        "poles": _log(0.01, 2000.0),
        "ts": _log(1e-4, 0.02),
        "p_min_rel": st.floats(0.0, 0.9),
        "p_max": st.floats(3e5, 7.9e5),
        "alpha": st.floats(0.0, 0.3),
        "return": st.floats(0.0, 0.2),
        "eta": st.floats(1.0 + 1e-9, 5.0 / 3.0),
    }
)


def _rig(d: dict) -> dict:
    data = copy.deepcopy(reference_data())
    ld, c, mu = data["load"], data["controller"], data["muscle"]
    ld["mass_kg"], ld["coulomb_friction_N"] = d["mass"], d["coulomb"]
    ld["viscous_friction_Ns_per_m"] = d["viscous"]
    mu["area_coeffs"] = [x * d["area_scale"] for x in mu["area_coeffs"]]
    mu["volume_coeffs"] = [x * d["area_scale"] for x in mu["volume_coeffs"]]
    mu["hysteresis_fraction"] = d["alpha"]
    data["valve"]["area_gain_m2_per_V"] = d["valve"]
    data["sensors"]["pressure_noise_Pa"] = d["noise"]
    data["gas"]["heat_capacity_ratio"] = d["eta"]
    data["gas"]["polytropic_exponent"] = min(1.26, d["eta"])
    p0 = data["gas"]["ambient_pressure_Pa"]
    c["pressure_max_Pa"] = d["p_max"]
    c["pressure_min_Pa"] = p0 + d["p_min_rel"] * (d["p_max"] - p0)
    c["sample_period_s"] = d["ts"]
    c["force_loop_gain_per_s"] = d["kp"]
    c["tracking_poles_per_s"] = [-d["poles"], -1.2 * d["poles"], -1.4 * d["poles"]]
    c["observer_poles_per_s"] = [-3.0 * d["poles"], -3.5 * d["poles"]]
    c["velocity_observer_pole_per_s"] = -8.0 * d["poles"]
    c["range_return_speed_m_per_s"] = d["return"]
    return data


@FUZZ
@given(RIG)
def test_any_plausible_rig_loads_or_names_a_rule(d):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            p = params_from_dict(_rig(d))
        except ParameterError as exc:
            assert exc.violations
            assert not [v for v in exc.violations if "could not be evaluated" in v.rule], exc
            return
    g = numeric_gains(p)
    assert all(np.isfinite(x) for v in g.values() for x in v)
    assert float_gain_violations(p) == []
