"""The generated valve flow at the measured pressure (``<prefix>_kernel_valve_flow``).

Against its own graph (:mod:`pamgen.model.measured_flow`, CasADi's evaluator), on readings of
every class: below ambient and beyond the supply (the flow law's clamps), the operating range
densely, and non-finite ones (counted as ``pressure_max_Pa``).  Its physics is checked apart,
against the independent plant's valve (tests/model/test_measured_flow.py).
"""

from __future__ import annotations

import numpy as np

from pamgen.codegen.cbuild import GeneratedController
from pamgen.verify.golden import Oracle
from pamgen.verify.report import CheckResult, result_of
from pamgen.verify.tolerances import compare, compare_double, f32, float_tolerance

#: seeded random readings
N_POINTS = 6_000


def check_valve_flow(
    cc: GeneratedController, oracle: Oracle, precision: str, n: int = N_POINTS, seed: int = 45
) -> CheckResult:
    """``<prefix>_kernel_valve_flow``: the valve's full flow at readings of every class.

    Readings from below ambient to beyond the supply (both clamps), the operating range
    densely, and non-finite ones (counted as pressure_max).
    """
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.2e5, 12e5, n)
    p[::3] = rng.uniform(oracle.params.controller.pressure_min_Pa, 8e5, p[::3].size)
    p[::97] = rng.choice([np.nan, np.inf, -np.inf], p[::97].size)
    y = np.column_stack([rng.uniform(0.0, 0.3, n), p])
    prm, gains = oracle.prm, oracle.gains
    g = cc.gains_struct(prm, gains)
    got = np.array([cc.valve_flow(prm, gains, y[i], g) for i in range(n)], float)
    f = oracle.rc.kernels.valve_flow.map(n)
    want = np.asarray(f(prm, gains, y.T), float).T
    names = ["inflow_kg_per_s", "outflow_kg_per_s"]
    name = f"sil.{precision}.valve_flow"
    props: dict[str, float | int | str] = {"points": n, "non_finite": int(np.sum(~np.isfinite(p)))}
    if precision == "double":
        return result_of(name, {"flow": compare_double(got, want, names)}, props)
    q = np.asarray(f(f32(prm), f32(gains), f32(y).T), float).T
    return result_of(
        name, {"flow": compare(got, want, float_tolerance(want, q), names, "C(float)")}, props
    )
