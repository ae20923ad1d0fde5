"""Rules of the ``[controller]`` section: sampling, poles, operating range, pressure limits."""

from __future__ import annotations

from typing import Any

import numpy as np

from pamgen.model.param_rules.base import WARNING, _fmt, _magnitude_rule, _rule, _sign_rule
from pamgen.model.param_rules.design import observer_gains, state_feedback

#: Kp*Ts above this: the continuous force-loop design no longer describes the sampled loop
_DESIGN_RATE_TS = 0.2
#: |pole| * Ts above this: the pole is beyond what the sampling can represent
#: (e^(pole Ts) < 5e-5, a one-sample deadbeat) and the discretisation loses its accuracy
_POLE_TS_MAX = 10.0
#: the stroke of a fluidic muscle is at most about 25 % of its length, the longest are 9 m
_Z_MAX_M = 5.0
#: shortest operating range: a thousand counts of a 1 um encoder
_RANGE_MIN_M = 1.0e-3
#: a sensor-fault threshold above 100 bar absolute would flag nothing
_PRESSURE_VALID_MAX_PA = 1.0e7


_sign_rule("controller.sample_period_s", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "controller.sample_period_s",
    1.0e-5,
    0.1,
    "s",
    "a real-time loop between 100 kHz and 10 Hz: the pneumatics (3 ms spool lag, pressure "
    "dynamics of ms) need at least 10 Hz, and no controller sample fits into 10 us",
)
_sign_rule("controller.force_loop_gain_per_s", "Kp must be > 0 (eq. 19)", lambda x: x > 0)
_magnitude_rule(
    "controller.force_loop_gain_per_s",
    1.0,
    1.0e4,
    "1/s",
    "the pressure loop's bandwidth: below 1/s it is no inner loop (the gains grow as 1/Kp), "
    "above 1e4/s faster than any valve spool",
)
_magnitude_rule(
    "controller.tracking_poles_per_s",
    0.01,
    1.0e4,
    "1/s",
    "a tracking loop between a 100 s time constant and faster than any pneumatic actuator",
    applies=lambda x: x < 0,
    absolute=True,
)
_magnitude_rule(
    "controller.observer_poles_per_s",
    0.01,
    1.0e6,
    "1/s",
    "an observer time constant between 100 s and 1 us",
    applies=lambda x: x < 0,
    absolute=True,
)


@_rule(
    "controller.observer_poles_per_s",
    f"every pole must satisfy |pole| * Ts <= {_POLE_TS_MAX:g}: a faster pole is beyond what "
    "the sampling represents (e^(pole Ts) < 5e-5) and its exact discretisation loses accuracy",
)
def _observer_sampled(p: Any) -> str | None:
    c = p.controller
    if not c.sample_period_s > 0:
        return None
    bad = [x for x in c.observer_poles_per_s if x < 0 and -x * c.sample_period_s > _POLE_TS_MAX]
    return None if not bad else f"|pole| * Ts = {-min(bad) * c.sample_period_s:.4g}"


@_rule(
    "controller.velocity_observer_pole_per_s",
    f"must satisfy |pole| * Ts <= {_POLE_TS_MAX:g}: a faster pole is beyond what the sampling "
    "represents",
)
def _velocity_sampled(p: Any) -> str | None:
    c = p.controller
    lam, ts = c.velocity_observer_pole_per_s, c.sample_period_s
    if not (lam < 0 and ts > 0):
        return None
    return None if -lam * ts <= _POLE_TS_MAX else f"|pole| * Ts = {-lam * ts:.4g}"


_magnitude_rule(
    "controller.velocity_observer_pole_per_s",
    0.01,
    1.0e6,
    "1/s",
    "an estimator time constant between 100 s and 1 us",
    applies=lambda x: x < 0,
    absolute=True,
)


@_rule(
    "controller.sample_period_s",
    "Kp * Ts must be < 1: the sampled pressure loop e[k+1] = (1 - Kp Ts) e[k] must neither "
    "oscillate nor diverge",
)
def _sampled_force_loop(p: Any) -> str | None:
    kts = p.controller.force_loop_gain_per_s * p.controller.sample_period_s
    return None if kts < 1.0 else f"Kp * Ts = {kts:.4g}"


@_rule(
    "controller.sample_period_s",
    f"should resolve the fastest continuous design rate: max(Kp, |P|, |O|) * Ts <= "
    f"{_DESIGN_RATE_TS:g}",
    WARNING,
)
def _design_resolved(p: Any) -> str | None:
    c = p.controller
    rate = max(
        abs(c.force_loop_gain_per_s),
        *map(abs, c.tracking_poles_per_s),
        *map(abs, c.observer_poles_per_s),
    )
    x = rate * c.sample_period_s
    return None if x <= _DESIGN_RATE_TS else f"{rate:.4g} 1/s * Ts = {x:.4g}"


@_rule("controller.tracking_poles_per_s", "every pole must have a negative real part")
def _tracking_stable(p: Any) -> str | None:
    bad = [x for x in p.controller.tracking_poles_per_s if not x < 0]
    return None if not bad else "got " + ", ".join(_fmt(x) for x in bad)


@_rule("controller.observer_poles_per_s", "every pole must have a negative real part")
def _observer_stable(p: Any) -> str | None:
    bad = [x for x in p.controller.observer_poles_per_s if not x < 0]
    return None if not bad else "got " + ", ".join(_fmt(x) for x in bad)


_sign_rule(
    "controller.velocity_observer_pole_per_s", "must be < 0 (a stable estimator)", lambda x: x < 0
)


@_rule(
    "controller.observer_poles_per_s",
    "should be faster (more negative) than every tracking pole",
    WARNING,
)
def _observer_faster(p: Any) -> str | None:
    c = p.controller
    poles = (*c.tracking_poles_per_s, *c.observer_poles_per_s)
    if not all(x < 0 for x in poles):
        return None  # reported as an error
    slow, fast = max(c.observer_poles_per_s), min(c.tracking_poles_per_s)
    return None if slow < fast else f"slowest observer pole {_fmt(slow)} >= {_fmt(fast)}"


@_rule(
    "controller.velocity_observer_pole_per_s",
    "should be faster (more negative) than every observer pole: its lag enters the "
    "observer and the feedback",
    WARNING,
)
def _velocity_faster(p: Any) -> str | None:
    c = p.controller
    lam, slow = c.velocity_observer_pole_per_s, min(c.observer_poles_per_s)
    if not lam < 0:
        return None
    return None if lam < slow else f"got {_fmt(lam)}, observer pole {_fmt(slow)}"


@_rule(
    "controller.velocity_observer_pole_per_s",
    "should satisfy |pole| * Ts <= 1: faster estimators amplify encoder quantisation",
    WARNING,
)
def _velocity_quantisation(p: Any) -> str | None:
    c = p.controller
    lam, ts = c.velocity_observer_pole_per_s, c.sample_period_s
    if not (lam < 0 and ts > 0):
        return None
    return None if -lam * ts <= 1.0 else f"|pole| * Ts = {-lam * ts:.4g}"


_sign_rule("controller.friction_comp_velocity_m_per_s", "must be > 0", lambda x: x > 0)
_magnitude_rule(
    "controller.friction_comp_velocity_m_per_s",
    1.0e-6,
    1.0,
    "m/s",
    "the velocity that smooths the Coulomb compensation's sign (below 1 um/s a jump)",
)
_sign_rule(
    "controller.z_min_m", "must be >= 0 (z = 0 is the fully deflated muscle)", lambda x: x >= 0
)
_magnitude_rule(
    "controller.z_max_m",
    0.0,
    _Z_MAX_M,
    "m",
    "a fluidic muscle contracts by at most about 25 % of its length (the longest are 9 m); "
    "a larger number is mm, not m",
)


@_rule(
    "controller.z_max_m",
    f"must exceed controller.z_min_m by at least {_RANGE_MIN_M:g} m (a thousand counts of a "
    "1 um encoder)",
)
def _range_width(p: Any) -> str | None:
    lo, hi = p.controller.z_min_m, p.controller.z_max_m
    if not hi > lo:
        return None  # reported by the ordering rule
    return None if hi - lo >= _RANGE_MIN_M else f"range {hi - lo:.4g} m"


@_rule("controller.z_max_m", "must exceed controller.z_min_m")
def _z_order(p: Any) -> str | None:
    lo, hi = p.controller.z_min_m, p.controller.z_max_m
    return None if hi > lo else f"got [{_fmt(lo)}, {_fmt(hi)}] m"


@_rule("controller.pressure_min_Pa", "must be >= gas.ambient_pressure_Pa (the muscle cannot push)")
def _pmin(p: Any) -> str | None:
    pm, p0 = p.controller.pressure_min_Pa, p.gas.ambient_pressure_Pa
    return None if pm >= p0 else f"got {_fmt(pm)} Pa < p0 = {_fmt(p0)} Pa"


@_rule("controller.pressure_max_Pa", "must exceed controller.pressure_min_Pa")
def _pmax_above_pmin(p: Any) -> str | None:
    lo, hi = p.controller.pressure_min_Pa, p.controller.pressure_max_Pa
    return None if hi > lo else f"got {_fmt(hi)} Pa <= {_fmt(lo)} Pa"


@_rule(
    "controller.pressure_max_Pa",
    "must be below gas.supply_pressure_Pa (the valve cannot fill beyond the supply)",
)
def _pmax_below_supply(p: Any) -> str | None:
    hi, ps = p.controller.pressure_max_Pa, p.gas.supply_pressure_Pa
    return None if hi < ps else f"got {_fmt(hi)} Pa >= ps = {_fmt(ps)} Pa"


@_rule("controller.pressure_valid_max_Pa", "must exceed controller.pressure_max_Pa")
def _pvalid(p: Any) -> str | None:
    v, hi = p.controller.pressure_valid_max_Pa, p.controller.pressure_max_Pa
    return None if v > hi else f"got {_fmt(v)} Pa <= {_fmt(hi)} Pa"


_magnitude_rule(
    "controller.pressure_valid_max_Pa",
    0.0,
    _PRESSURE_VALID_MAX_PA,
    "Pa",
    "a sensor-fault threshold above 100 bar absolute would flag nothing (bar or kPa for Pa?)",
    applies=lambda x: True,
)


@_rule(
    "controller.pressure_valid_max_Pa",
    "should be >= gas.supply_pressure_Pa: readings up to the supply are physically possible "
    "and would be faults",
    WARNING,
)
def _pvalid_supply(p: Any) -> str | None:
    v, ps = p.controller.pressure_valid_max_Pa, p.gas.supply_pressure_Pa
    return None if v >= ps else f"got {_fmt(v)} Pa < ps = {_fmt(ps)} Pa"


_sign_rule(
    "controller.range_return_speed_m_per_s",
    "must be >= 0 (0 selects hold: the safe voltage outside the operating range)",
    lambda x: x >= 0,
)
_magnitude_rule(
    "controller.range_return_speed_m_per_s",
    0.0,
    1.0,
    "m/s",
    "a return into the range faster than 1 m/s is a crash into its end, not a return",
    applies=lambda x: x >= 0,
)


@_rule(
    "controller.range_return_speed_m_per_s",
    "should be a slow return, <= 0.1 m/s: it is commanded open-loop outside the model's range",
    WARNING,
)
def _return_slow(p: Any) -> str | None:
    v = p.controller.range_return_speed_m_per_s
    return None if v <= 0.1 else f"got {_fmt(v)} m/s"


#: one encoder count may move the force command by at most this fraction of the weight
_COUNT_FORCE_SHARE = 0.10


@_rule(
    "controller.observer_poles_per_s",
    f"one encoder count should move the force command by less than "
    f"{_COUNT_FORCE_SHARE:.0%} of the weight: the observer's and the feedback's gains on the "
    "velocity estimate (H2 + K3 + K1 H4) times its response to one count (L2 q) amplify the "
    "encoder's quantisation into valve chatter",
    WARNING,
)
def _quantisation_noise(p: Any) -> str | None:
    # the gains in closed form (model.param_rules.design), L2 of the velocity estimator
    c, ld = p.controller, p.load
    m, fv, kp = ld.mass_kg, ld.viscous_friction_Ns_per_m, c.force_loop_gain_per_s
    if not (m > 0 and kp > 0 and c.sample_period_s > 0):
        return None  # reported by the sign rules
    try:
        K = state_feedback(m, fv, kp, c.tracking_poles_per_s)
    except np.linalg.LinAlgError:
        return None
    h2, h4 = observer_gains(m, kp, *c.observer_poles_per_s)
    q = -np.expm1(c.velocity_observer_pole_per_s * c.sample_period_s)
    l2 = 3.0 * q * q * (2.0 - q) / (2.0 * c.sample_period_s)
    per_count = abs(h2 + K[2] + K[0] * h4) * l2 * p.sensors.encoder_resolution_m
    weight = m * ld.gravity_m_per_s2
    if not (weight > 0 and np.isfinite(per_count)):
        return None
    share = per_count / weight
    return None if share <= _COUNT_FORCE_SHARE else f"{per_count:.3g} N per count ({share:.1%})"
