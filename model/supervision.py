"""Sensor supervision by analytic redundancy, and the safe reaction to a sensor fault.

Pieces of :func:`pamgen.model.controller_step.sample_step` (CasADi expressions; docs/supervision.md
derives every threshold and states its false-alarm rate):

* **Pressure** (:func:`pressure_check`): the reading is compared with the model's prediction
  ``p_pred`` (eq. 3 with the commanded flow, from the last pressure the controller used).  Two
  tests, both against an allowance for what the model may miss (a relative error
  ``flow_uncertainty`` of the predicted change, a rate ``pressure_drift`` at any flow, an
  unmodelled lag ``pressure_lag`` times the recent predicted rate) plus a noise threshold ``h``
  from the sensor's noise, its ADC step and the false-alarm rate:

  - a *jump*: ``|p - p_pred| > h + allowance`` -> the prediction replaces the reading (bridged);
    the allowance keeps growing while bridged, so a reading that stays away longer than
    ``pressure_bridge_s`` is a persistent fault (stuck far from the truth, a gain change);
  - a *drift* (Isermann's CUSUM of the one-step residual of accepted readings, less its
    allowance): a reading that does not follow the commanded flow (stuck or frozen near the
    truth) accumulates the pressure change the model predicts and the reading misses; beyond
    ``h`` it is a persistent fault.

  A non-finite reading, or one outside ``(0, pressure_valid_max]``, is a fault in that sample.
* **Position** (:func:`encoder_frozen`, :func:`encoder_gate`): an encoder that repeats its
  reading while the estimate moves by at least :data:`FROZEN_COUNTS` counts in the sample is
  frozen (a healthy reading repeats only when the trolley moved less than one count); the
  innovation gate rejects a sample beyond what the encoder count and an unmodelled jerk
  ``jerk_uncertainty`` can explain (spikes), widening quadratically with every rejected sample.
* **Reaction** (:func:`stop_reference`, :func:`next_mode`): a persistent fault latches
  (``latch``) and starts the reaction: a controlled stop at ``stop_deceleration`` on the sensor
  that still works, then a hold; or a hold at the safe voltage with a brake request.
* **Start-up** (:func:`start_checks`): what ``pam_ctrl_init`` and ``pam_ctrl_ack`` refuse.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model.gains import numeric_gains
from pamgen.model.logic import all_of, any_of, finite
from pamgen.model.muscle import piston_area
from pamgen.model.symbols import numeric_view

#: a repeated encoder reading is frozen when the estimate moved at least this many counts in
#: the sample: one count of quantisation plus two of the velocity estimate's error (2 mm/s at
#: 1 um and 1 kHz; the healthy runs show at most 1.3 counts of predicted motion on a repeat)
FROZEN_COUNTS = 3.0
#: the encoder gate's quantisation part: the reading and the prediction's own start each within
#: one count
GATE_COUNTS = 2.0
#: the rate envelope of the lag allowance decays over this many lag times (a lagged response
#: has settled to e^-4 = 2 % by then)
LAG_ENVELOPE_TIMES = 4.0
#: ``sup_mode`` values (the state field)
TRACKING, STOPPING, SAFE_HOLD, NOT_STARTED = 0.0, 1.0, 2.0, 3.0


@dataclass(frozen=True)
class Thresholds:
    """Parameter-only quantities of the supervision (hoisted into ``gains->derived``).

    Attributes
    ----------
    h_Pa : Any
        Noise threshold of the pressure residual (one-step gate and CUSUM), Pa.
    drift_Pa : Any
        Allowance per sample at any flow (``pressure_drift_Pa_per_s`` Ts), Pa.
    lag_s : Any
        Unmodelled lag of the pressure reading, s.
    env_decay : Any
        Per-sample decay of the rate envelope, exp(-Ts / (4 lag)), 1.
    p_bridge_n, z_bridge_n : Any
        Persistence thresholds in samples.
    z_gate_m : Any
        Innovation gate of the encoder for a sample following an accepted one, m.
    frozen_m : Any
        Predicted motion in one sample above which a repeated reading is frozen, m.
    frozen_accel_s2 : Any
        Its part per m/s^2 of estimated acceleration: Ts times the velocity estimate's lag
        Ts / (1 - zeta) (an acceleration that changed is followed with that lag), s^2.
    dv_stop : Any
        Velocity change of the stop reference per sample, m/s.
    inv_T : Any
        1 / Ts (a multiplication per sample instead of a division), 1/s.
    spool_decay : Any
        The spool's lag over one sample, exp(-Ts / tau) (0 for a static valve), 1.
    spool_mean : Any
        Weight of the spool's start in its mean position over the sample,
        tau / Ts (1 - exp(-Ts / tau)), 1.
    inv_open_in, inv_open_out : Any
        1 / the effective voltage of the full inflow, of the full outflow, 1/V.
    sigma_d_Pa : Any
        Standard deviation of the one-step residual's noise, sqrt(2 (sigma^2 + q^2/12)), Pa.
    p_side : Any
        False-alarm probability per sample and CUSUM side the threshold is set for, 1.
    """

    h_Pa: Any
    drift_Pa: Any
    lag_s: Any
    env_decay: Any
    p_bridge_n: Any
    z_bridge_n: Any
    z_gate_m: Any
    frozen_m: Any
    frozen_accel_s2: Any
    dv_stop: Any
    inv_T: Any
    spool_decay: Any
    spool_mean: Any
    inv_open_in: Any
    inv_open_out: Any
    sigma_d_Pa: Any = 0.0
    p_side: Any = 0.0


def gaussian_tail_quantile(p: Any) -> Any:
    """``z`` with ``phi(z) / z = p``: then the Gaussian tail ``Q(z) < phi(z) / z = p``, 1.

    Two fixed-point steps of ``z^2 = L - ln(2 pi z^2)``, ``L = -2 ln p`` (from the
    asymptotic ``L - ln(2 pi L)``): within 1e-3 of the root for ``p <= 1e-3``; the root is
    above the exact quantile (``Q(z) <= phi(z)/z``), so the threshold errs on the safe side.
    """
    big_l = -2.0 * ca.log(p)
    z2 = big_l - ca.log(2.0 * ca.pi * big_l)
    z2 = big_l - ca.log(2.0 * ca.pi * z2)
    return ca.sqrt(z2)


def thresholds(prm: Any, g: dict[str, list[Any]]) -> Thresholds:
    """The supervision's thresholds from the parameters and gains (docs/supervision.md).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        Gains split by :func:`pamgen.model.gains.split_gains`.

    Returns
    -------
    Thresholds
        Parameter-only expressions.
    """
    s, sen, c = prm.supervision, prm.sensors, prm.controller
    T = c.sample_period_s
    # one reading's error: noise and ADC rounding (uniform over one step: variance q^2/12);
    # the one-step residual holds two readings' errors
    sigma_read = ca.sqrt(sen.pressure_noise_Pa**2 + sen.pressure_resolution_Pa**2 / 12.0)
    sigma_d = ca.sqrt(2.0) * sigma_read
    drift = s.pressure_drift_Pa_per_s * T
    # false-alarm probability per sample and CUSUM side; the CUSUM looks back over about
    # sigma_d / drift samples (its allowance drains older residuals): Q(h/s)(1 + s/drift)
    p_alarm = T / s.false_alarm_interval_s
    p_side = p_alarm / (2.0 * (1.0 + sigma_d / ca.fmax(drift, 1e-3 * sigma_d)))
    h = sigma_d * gaussian_tail_quantile(p_side)
    q = sen.encoder_resolution_m
    # the estimator's worst prediction error per unit of unmodelled jerk (vel_pred_err holds
    # it for twice the plausibility jerk bound, model.velocity_estimator)
    jerk_pl = g["plaus"][2]
    gate = GATE_COUNTS * q + g["vel_pred_err"][0] * s.jerk_uncertainty_m_per_s3 / jerk_pl
    # the spool's first-order lag over one sample held command (a static valve, tau = 0: no
    # lag, the mean position is the command)
    v = prm.valve
    tau = ca.fmax(v.spool_time_constant_s, 1.0e-12 * T)
    decay = ca.exp(-T / tau)
    edge_in = v.zero_shift_V + v.deadzone_halfwidth_V
    edge_out = v.zero_shift_V - v.deadzone_halfwidth_V
    return Thresholds(
        h_Pa=h,
        drift_Pa=drift,
        lag_s=s.pressure_lag_s,
        env_decay=ca.exp(-T / (LAG_ENVELOPE_TIMES * ca.fmax(s.pressure_lag_s, T))),
        p_bridge_n=ca.fmax(ca.floor(s.pressure_bridge_s / T + 0.5), 1.0),
        z_bridge_n=ca.fmax(ca.floor(s.encoder_bridge_s / T + 0.5), 1.0),
        z_gate_m=gate,
        frozen_m=FROZEN_COUNTS * q,
        frozen_accel_s2=T * T / (-ca.expm1(c.velocity_observer_pole_per_s * T)),
        dv_stop=s.stop_deceleration_m_per_s2 * T,
        # fmax (T > 0): CasADi would fold x * (1/T) back into a division per sample
        inv_T=ca.fmax(1.0 / T, 0.0),
        spool_decay=decay,
        spool_mean=tau / T * (1.0 - decay),
        # (fmax: CasADi would fold x * (1/e) back into a division per sample; e > 0)
        inv_open_in=ca.fmax(1.0 / (v.voltage_max_V - edge_in), 0.0),
        inv_open_out=ca.fmax(1.0 / (edge_out - v.voltage_min_V), 0.0),
        sigma_d_Pa=sigma_d,
        p_side=p_side,
    )


#: the numbers :func:`threshold_report` prints, with their units
REPORT_FIELDS: tuple[tuple[str, str], ...] = (
    ("h_Pa", "Pa"),
    ("sigma_d_Pa", "Pa"),
    ("p_side", "1"),
    ("drift_Pa", "Pa"),
    ("p_bridge_n", "samples"),
    ("z_bridge_n", "samples"),
    ("z_gate_m", "m"),
    ("frozen_m", "m"),
    ("frozen_accel_s2", "s^2"),
)


def threshold_report(params: Any) -> dict[str, float]:
    """The supervision's thresholds of a parameter set as numbers (``pamgen gains`` prints them).

    Parameters
    ----------
    params : RigParams
        The parameter set.

    Returns
    -------
    dict
        :data:`REPORT_FIELDS` name to value (the same expressions as the step's, on floats).
    """
    th = thresholds(numeric_view(params), numeric_gains(params))
    return {n: float(getattr(th, n)) for n, _ in REPORT_FIELDS}


@dataclass(frozen=True)
class PressureCheck:
    """One sample of the pressure supervision.

    Attributes
    ----------
    valid : Any
        The reading is finite and in ``(0, pressure_valid_max]``.
    consistent : Any
        Valid and within the threshold of the prediction.
    accepted : Any
        The reading is used (consistent, no CUSUM alarm, no latched fault).
    fault : Any
        A persistent fault this sample (CUSUM alarm, or bridged longer than allowed).
    cusum_hi, cusum_lo : Any
        The CUSUM statistics after this sample.
    age : Any
        Samples since the last accepted reading.
    """

    valid: Any
    consistent: Any
    accepted: Any
    fault: Any
    cusum_hi: Any
    cusum_lo: Any
    age: Any


def pressure_reading_valid(prm: Any, p: Any) -> Any:
    """The pressure reading ``p`` (Pa) is finite and in ``(0, pressure_valid_max]``, a flag."""
    return ca.logic_and(ca.logic_and(finite(p), p > 0.0), p <= prm.controller.pressure_valid_max_Pa)


def pressure_check(
    prm: Any, th: Thresholds, p: Any, st: dict[str, Any], latched: Any, age_max: float
) -> PressureCheck:
    """The pressure reading against the model's prediction (see the module docstring).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    th : Thresholds
        :func:`thresholds`.
    p : casadi.SX
        The corrected reading, Pa.
    st : dict
        The state by field name (``p_pred_Pa``, ``p_allow_Pa``, ``p_rate_env_Pa_per_s``,
        ``p_cusum_hi_Pa``, ``p_cusum_lo_Pa``, ``p_age``).
    latched : casadi.SX
        1 while a latched pressure fault holds (the reading is not used).
    age_max : float
        Saturation of the age counter.

    Returns
    -------
    PressureCheck
        The verdicts and the updated statistics.
    """
    valid = pressure_reading_valid(prm, p)
    nu = p - st["p_pred_Pa"]
    allow = st["p_allow_Pa"]
    h = th.h_Pa + th.lag_s * st["p_rate_env_Pa_per_s"]
    consistent = ca.logic_and(valid, ca.fabs(nu) <= h + allow)
    # the CUSUM takes one-step residuals only: those of a prediction from an accepted reading
    upd = ca.logic_and(consistent, st["p_age"] < 0.5)
    hi = ca.if_else(upd, ca.fmax(st["p_cusum_hi_Pa"] + nu - allow, 0.0), st["p_cusum_hi_Pa"])
    lo = ca.if_else(upd, ca.fmax(st["p_cusum_lo_Pa"] - nu - allow, 0.0), st["p_cusum_lo_Pa"])
    alarm = ca.logic_or(hi > h, lo > h)
    accepted = ca.logic_and(ca.logic_and(consistent, ca.logic_not(alarm)), ca.logic_not(latched))
    age = ca.if_else(accepted, 0.0, ca.fmin(st["p_age"] + 1.0, age_max))
    fault = ca.logic_or(alarm, age >= th.p_bridge_n)
    return PressureCheck(valid, consistent, accepted, fault, hi, lo, age)


def spool_prediction(prm: Any, th: Thresholds, st: dict[str, Any]) -> tuple[Any, Any]:
    """The pressure prediction of this sample with the flow of the spool, and the spool's position.

    The prediction stored in the previous sample (``p_pred_Pa``) assumed the commanded flow
    (``p_step_flow_Pa`` of its pressure change).  The valve passed the flow of its spool,
    which lags the set-point voltage (``valve.spool_time_constant_s``): over the sample it
    moved from ``u_spool_V`` toward the command ``u_cmd_V`` (held), and the flow is linear in
    the effective voltage beyond the dead zone (eq. 4-6), so its mean position over the sample
    gives the mean flow: the shares ``o_in``, ``o_out`` of the full inflow and outflow, whose
    pressure changes the previous sample stored (``p_step_in_Pa``, ``p_step_out_Pa``).  A
    command that alternates across the dead zone from sample to sample (at rest, the encoder's
    counts through the velocity estimate) is averaged by the spool: near the supply pressure
    the valve's inflow per volt is far below its outflow per volt, and the model that counted
    each command as delivered drifted by tens of kPa over a second (docs/supervision.md).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    th : Thresholds
        :func:`thresholds`.
    st : dict
        The state by field name.

    Returns
    -------
    p_pred, u_spool_next : casadi.SX
        The prediction of this sample's pressure (Pa, within [p0, ps]) and the spool's
        position at this sample (V).
    """
    v, g = prm.valve, prm.gas
    u_cmd, u_sp = st["u_cmd_V"], st["u_spool_V"]
    u_mean = u_cmd + th.spool_mean * (u_sp - u_cmd)
    du = u_mean - v.zero_shift_V
    # (the command and the spool's start lie within the voltage range, so does their mean: the
    # shares are at most 1)
    o_in = ca.fmax(du - v.deadzone_halfwidth_V, 0.0) * th.inv_open_in
    o_out = ca.fmax(-du - v.deadzone_halfwidth_V, 0.0) * th.inv_open_out
    flow_step = st["p_step_in_Pa"] * o_in + st["p_step_out_Pa"] * o_out
    p_pred = st["p_pred_Pa"] + (flow_step - st["p_step_flow_Pa"])
    p_pred = ca.fmin(ca.fmax(p_pred, g.ambient_pressure_Pa), g.supply_pressure_Pa)
    return p_pred, u_cmd + th.spool_decay * (u_sp - u_cmd)


def pressure_allowance_next(
    prm: Any, th: Thresholds, accepted: Any, allow: Any, env: Any, step: Any, cap: Any
) -> tuple[Any, Any]:
    """The allowance of the next sample's prediction and the rate envelope.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    th : Thresholds
        :func:`thresholds`.
    accepted : casadi.SX
        This sample's reading was used (the next prediction starts from it).
    allow, env : casadi.SX
        This sample's allowance (Pa) and rate envelope (Pa/s).
    step : casadi.SX
        The predicted change to the next sample, ``p_next - p_used``, Pa.
    cap : casadi.SX
        Upper bound of the allowance (it stays a finite state), Pa.

    Returns
    -------
    allow_next, env_next : casadi.SX
        Pa and Pa/s.
    """
    s = prm.supervision
    grow = s.flow_uncertainty * ca.fabs(step) + th.drift_Pa
    allow_n = ca.fmin(ca.if_else(accepted, 0.0, allow) + grow, cap)
    rate = ca.fabs(step) * th.inv_T
    env_n = ca.fmax(rate, th.env_decay * env)
    return allow_n, env_n


def encoder_frozen(
    th: Thresholds,
    z: Any,
    z_prev: Any,
    dz_pred: Any,
    accel: Any,
    innov: Any,
    frozen_n: Any,
    z_finite: Any,
) -> Any:
    """Whether this encoder sample is frozen: repeated while the estimate moved.

    The predicted motion must exceed :data:`FROZEN_COUNTS` counts plus what the velocity
    estimate's lag behind an acceleration change can explain (``frozen_accel_s2`` times the
    estimated acceleration: a trolley reversing under a hard push repeats its reading while the
    estimate still moves).  Once frozen, a reading stays frozen while it repeats and lies beyond
    the innovation gate from the prediction (the estimate may come to rest on the prediction,
    away from the reading the encoder froze at); a repeated reading the prediction comes back
    to is the trolley's.

    Parameters
    ----------
    th : Thresholds
        :func:`thresholds`.
    z, z_prev : casadi.SX
        This and the previous reading, m.
    dz_pred : casadi.SX
        Predicted motion over this sample, m.
    accel : casadi.SX
        Estimated acceleration, m/s^2.
    innov : casadi.SX
        This sample's innovation (reading minus prediction), m.
    frozen_n : casadi.SX
        Consecutive frozen samples before this one.
    z_finite : casadi.SX
        The reading is finite.

    Returns
    -------
    casadi.SX
        1 if frozen.
    """
    same = ca.logic_and(z_finite, z == z_prev)
    limit = th.frozen_m + th.frozen_accel_s2 * ca.fabs(accel)
    still_away = ca.logic_and(frozen_n > 0.5, ca.fabs(innov) > th.z_gate_m)
    return ca.logic_and(same, ca.logic_or(ca.fabs(dz_pred) >= limit, still_away))


def encoder_gate(th: Thresholds, z_age: Any) -> Any:
    """Innovation gate of the encoder after ``z_age`` rejected samples, m.

    ``gate (1 + age)^2``: the prediction's error from a constant acceleration error grows with
    the square of the samples predicted.
    """
    n = z_age + 1.0  # (the sum the age counter and the physics bound take: computed once)
    return th.z_gate_m * n * n


def stop_reference(prm: Any, th: Thresholds, z_prev: Any, v_prev: Any) -> list[Any]:
    """One sample of the stop reference: constant deceleration to rest, then rest.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    th : Thresholds
        :func:`thresholds`.
    z_prev, v_prev : casadi.SX
        The stop reference's position (m) and velocity (m/s) of the previous sample.

    Returns
    -------
    list of casadi.SX
        ``[z, zdot, zddot, zdddot]`` of this sample (the REF layout), inside the range.
    """
    c = prm.controller
    dv = ca.fmin(ca.fmax(v_prev, -th.dv_stop), th.dv_stop)
    v = v_prev - dv
    a = -dv * th.inv_T
    z = ca.fmin(ca.fmax(z_prev + 0.5 * c.sample_period_s * (v_prev + v), c.z_min_m), c.z_max_m)
    return [z, v, a, 0.0]


def next_mode(prm: Any, mode: Any, p_fault: Any, z_fault: Any) -> Any:
    """The supervision mode after this sample (``sup_mode``; see :data:`TRACKING` ...).

    Not started stays not started (only ``pam_ctrl_init``/``pam_ctrl_ack`` leave it).  A fault
    of both sensors, or the hold reaction, holds at the safe voltage; a fault of one sensor
    starts (or continues) the controlled stop; without a fault (latch 0, cleared) the loop
    tracks again.
    """
    s = prm.supervision
    any_fault = ca.logic_or(p_fault, z_fault)
    hold = any_of([ca.logic_and(p_fault, z_fault), s.reaction > 0.5, mode > 1.5])
    on_fault = ca.if_else(hold, SAFE_HOLD, STOPPING)
    running = ca.if_else(any_fault, on_fault, TRACKING)
    return ca.if_else(mode > 2.5, NOT_STARTED, running)


def start_checks(prm: Any, z: Any, p: Any, v0: Any, a0: Any, braked: Any) -> dict[str, Any]:
    """What ``pam_ctrl_init`` refuses: invalid readings, a pressure that cannot hold the load.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    z : casadi.SX
        The encoder reading, m.
    p : casadi.SX
        The corrected pressure reading, Pa.
    v0, a0 : casadi.SX
        Velocity and acceleration the state starts with (the reference's; 0 for a reference
        the start treats as rest): at rest when both are exactly 0.
    braked : casadi.SX
        Non-zero: a brake holds the load (the hold band is not checked).

    Returns
    -------
    dict
        :data:`pamgen.model.signals.START_BITS` name to its condition (1: refuse).
    """
    c, ld, gas = prm.controller, prm.load, prm.gas
    p_ok = pressure_reading_valid(prm, p)
    mid, stroke = 0.5 * (c.z_min_m + c.z_max_m), c.z_max_m - c.z_min_m
    z_ok = ca.logic_and(finite(z), ca.fabs(z - mid) <= 100.0 * stroke)
    at_rest = ca.logic_and(v0 == 0.0, a0 == 0.0)
    weight = ld.mass_kg * ld.gravity_m_per_s2
    force = (p - gas.ambient_pressure_Pa) * piston_area(z, prm)
    off_band = ca.logic_not(ca.fabs(force - weight) <= prm.supervision.hold_band * weight)
    check_band = all_of([at_rest, braked == 0.0, p_ok, z_ok])
    return {
        "P_INVALID": ca.logic_not(p_ok),
        "Z_INVALID": ca.logic_not(z_ok),
        "HOLD_BAND": ca.logic_and(check_band, off_band),
    }
