"""The controller's state: its plausibility, its start from a measurement, init and ack.

Shared by the step (:mod:`pamgen.model.controller_step`, which re-initialises a lost state) and
the start-up kernels ``ctrl_init`` and ``ctrl_ack`` (:func:`start_state`, :func:`ack_state`):
what a state may hold, how the estimators start at a measurement, and what a start refuses
(:func:`pamgen.model.supervision.start_checks`).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model import supervision as sv
from pamgen.model.fastmath import tanh_rational
from pamgen.model.hysteresis import hysteresis_factor
from pamgen.model.logic import FINITE_LIMIT, all_of, any_of, finite
from pamgen.model.muscle import piston_area

#: the age counters saturate here (samples): the bounds are wide open long before
AGE_MAX = 1.0e6
#: ``z_age`` of a state that holds no measurement yet (ctrl_init without finite sensors)
UNINITIALISED = -1.0
#: a state this many times beyond what the rig can do (model.envelope) cannot come from the
#: estimators: it is lost and re-initialised (a finite but corrupted state, e.g. 1e29 m/s)
STATE_MARGIN = 100.0

IDX = {s.name: i for i, s in enumerate(sg.STATE)}


#: a runtime parameter equals the value a build fixed within this share of it (float rounding
#: of the value, 6e-8, passes; a zero must be exactly zero)
SPECIALISED_REL_TOL = 1.0e-6


def state_plausible(prm: Any, g: dict[str, list[Any]], st: list[Any]) -> Any:
    """Whether every state variable is within :data:`STATE_MARGIN` times the rig's physics.

    The bounds come from the plausibility bounds of :mod:`pamgen.model.envelope` (``g["plaus"]``)
    and the parameters: forces within ``m a_max`` plus the observer offset ``H v_max``;
    the position error and the reference within the stroke around the range; velocity and
    acceleration within ``v_max``, ``a_max``; the pressure within the supply pressure; the ages
    within ``[0, AGE_MAX]`` (``z_age = -1``: not initialised); the stop velocity within
    ``v_max``, the pressure allowance and the CUSUM statistics within the supply pressure, the
    rate envelope within the valve's full flow into a litre.  Every bound is multiplied by
    :data:`STATE_MARGIN`.  The supervision's other fields need only be finite.  NaN fails every
    comparison.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        Gains split by :func:`pamgen.model.gains.split_gains`.
    st : list
        The state (STATE layout).

    Returns
    -------
    casadi.SX
        1 if the state is plausible, else 0.
    """
    a_pl, v_pl = g["plaus"][0], g["plaus"][1]
    H2, H4 = g["H"]
    c, M = prm.controller, STATE_MARGIN
    force = prm.load.mass_kg * a_pl
    stroke = c.z_max_m - c.z_min_m
    mid = 0.5 * (c.z_min_m + c.z_max_m)
    ps = prm.gas.supply_pressure_Pa
    x = dict(zip((s.name for s in sg.STATE), st, strict=True))
    flags = [
        ca.fabs(x["rho_dis_N"]) <= M * (force + ca.fabs(H2) * v_pl),
        ca.fabs(x["rho_force_N"]) <= M * (force + ca.fabs(H4) * v_pl),
        ca.fabs(x["z_err_hat_m"]) <= M * stroke,
        ca.fabs(x["zdot_hat_m_per_s"]) <= M * v_pl,
        ca.fabs(x["zddot_hat_m_per_s2"]) <= M * a_pl,
        ca.fabs(x["z_ref_prev_m"] - mid) <= M * stroke,
        ca.fabs(x["p_pred_Pa"]) <= M * ps,
        x["z_age"] >= UNINITIALISED,
        x["z_age"] <= AGE_MAX,
        x["p_age"] >= 0.0,
        x["p_age"] <= AGE_MAX,
        ca.fabs(x["hys_dir"]) <= M,
    ]
    # the supervision's fields (sg.SUPERVISION_STATE): those the step computes with within
    # 100 times their scale (the stop velocity, the pressure allowance, the rate envelope, the
    # CUSUM statistics); the others (a reading compared for equality, a counter, flags, the
    # mode) need only be finite, one sum of them (NaN and infinities propagate): a finite value
    # out of its range errs on the safe side (it reads as a fault, a hold)
    rate = prm.gas.polytropic_exponent * prm.gas.R_J_per_kgK * prm.gas.T_K * g["plaus"][3] / 1e-3
    u_span = ca.fabs(prm.valve.voltage_max_V) + ca.fabs(prm.valve.voltage_min_V)
    flags += [
        ca.fabs(x["stop_v_m_per_s"]) <= M * v_pl,
        ca.fabs(x["p_rate_env_Pa_per_s"]) <= M * rate,
        *(ca.fabs(x[n]) <= M * ps for n in ("p_allow_Pa", "p_cusum_hi_Pa", "p_cusum_lo_Pa")),
        *(ca.fabs(x[n]) <= M * ps for n in ("p_step_flow_Pa", "p_step_in_Pa", "p_step_out_Pa")),
        *(ca.fabs(x[n]) <= M * u_span for n in ("u_cmd_V", "u_spool_V")),
    ]
    total = x["z_meas_prev_m"] + x["z_frozen_n"]
    for name in ("p_fault", "z_fault", "sup_mode"):
        total = total + x[name]
    flags.append(ca.fabs(total) <= FINITE_LIMIT)
    return all_of(flags)


def compensation_force(prm: Any, zdot_d: Any) -> Any:
    """F_com = m g + f_c tanh(zdot_d / eps_c): weight and Coulomb friction of the reference.

    tanh is the rational form of :mod:`pamgen.model.fastmath` (relative error <= 2.1e-8:
    2e-7 N of the 10 N friction), a tenth of ``tanhf``'s cost on the target.
    """
    ld = prm.load
    return ld.mass_kg * ld.gravity_m_per_s2 + ld.coulomb_friction_N * tanh_rational(
        zdot_d / prm.controller.friction_comp_velocity_m_per_s
    )


def measured_force(p: Any, z: Any, zdot_d: Any, prm: Any, h: Any = 0.0) -> Any:
    """Muscle force beyond the compensation, measured through eq. (12): (p - p0) A(z) - F_com, N.

    With the hysteresis direction state ``h`` (:mod:`pamgen.model.hysteresis`) the force the
    muscle delivers, ``(p - p0) A(z) (1 - alpha h)`` (H1).
    """
    force = (p - prm.gas.ambient_pressure_Pa) * piston_area(z, prm)
    if not (isinstance(h, float) and h == 0.0):
        force = force * hysteresis_factor(h, prm)
    return force - compensation_force(prm, zdot_d)


def corrected_pressure(p_read: Any, prm: Any) -> Any:
    """The pressure reading minus the sensor's offset (``sensors.pressure_offset_Pa``), Pa.

    Every later use (plausibility, the force loop, the observer) sees the corrected value.
    """
    return p_read - prm.sensors.pressure_offset_Pa


def reference_ok(prm: Any, g: dict[str, list[Any]], r: Any) -> Any:
    """1 when the reference sample is inside the range and the rig's kinematic bounds."""
    c = prm.controller
    a_pl, v_pl, j_pl, _ = g["plaus"]
    return all_of(
        [
            r[0] >= c.z_min_m,
            r[0] <= c.z_max_m,
            ca.fabs(r[1]) <= v_pl,
            ca.fabs(r[2]) <= a_pl,
            ca.fabs(r[3]) <= j_pl,
        ]
    )


def _start(prm: Any, g: dict[str, list[Any]], y: Any, r: Any, prior: str) -> dict[str, Any]:
    z, p = y[0], corrected_pressure(y[1], prm)
    ref_ok = reference_ok(prm, g, r)
    v0 = ca.if_else(ref_ok, r[1], 0.0)
    a0 = ca.if_else(ref_ok, r[2], 0.0)
    H2, H4 = g["H"]
    f_meas = measured_force(p, z, v0, prm)
    if prior == "model":
        f_dis, f_m = 0.0, f_meas
    elif prior == "residual":
        ld = prm.load
        f_m = ld.mass_kg * a0 + ld.viscous_friction_Ns_per_m * v0
        f_dis = f_m - f_meas
    else:
        raise ValueError(f"prior must be 'model' or 'residual', got {prior!r}")
    z_ref = ca.if_else(ref_ok, r[0], z)
    th = sv.thresholds(prm, g)
    values = {
        "rho_dis_N": f_dis - H2 * v0,
        "rho_force_N": f_m - H4 * v0,
        "z_err_hat_m": z - z_ref,
        "zdot_hat_m_per_s": v0,
        "zddot_hat_m_per_s2": a0,
        "z_ref_prev_m": z_ref,
        "p_pred_Pa": p,
        # the reading one sample earlier at the start's velocity: the step that follows in the
        # same sample (the same reading) is no frozen encoder
        "z_meas_prev_m": z - v0 * prm.controller.sample_period_s,
        # the first prediction is one step from this reading
        "p_allow_Pa": th.drift_Pa,
        # the valve starts at the safe voltage: no flow, no pressure change predicted
        "u_cmd_V": prm.valve.safe_voltage_V,
        "u_spool_V": prm.valve.safe_voltage_V,
    }
    # everything else starts at 0: ages, hysteresis direction (unknown: the mean of the two
    # branches), counters, CUSUM, faults, mode (tracking), stop velocity
    state = [values.get(s.name, 0.0) for s in sg.STATE]
    p_valid = ca.logic_and(p > 0.0, p <= prm.controller.pressure_valid_max_Pa)
    ok = all_of([finite(z), finite(p), p_valid, state_plausible(prm, g, state)])
    return {"state": state, "ok": ok, "z": z, "p": p, "v0": v0, "a0": a0}


def neutral_state(mode: float = sv.TRACKING) -> list[Any]:
    """The state of no measurement: zeros, ``z_age = -1`` (the step re-initialises it)."""
    st: list[Any] = [0.0] * len(sg.STATE)
    st[IDX["z_age"]] = UNINITIALISED
    st[IDX["sup_mode"]] = mode
    return st


def initial_state(prm: Any, g: dict[str, list[Any]], y: Any, r: Any, prior: str) -> list[Any]:
    """State that starts the estimators at a measurement (STATE layout).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        Gains split by :func:`pamgen.model.gains.split_gains`.
    y, r : casadi.SX
        Measurement ``[z, p]`` and reference (its velocity and acceleration start the
        estimate; a reference outside the range or the rig's kinematic bounds counts as rest
        at the measured position).
    prior : {"model", "residual"}
        ``model``: the disturbance estimate starts at 0 and the force estimate at the
        measured force (the model is trusted: the hand-over of ``ctrl_init``, where the load
        may be off its equilibrium); ``residual``: the force estimate starts at the force the
        reference motion needs and the disturbance at its difference to the measured force
        (bumpless re-initialisation inside a running loop, whose load was in closed loop until
        the state was lost: the first command keeps the pressure it measures).

    Returns
    -------
    list of casadi.SX
        The state; with a non-finite measurement, a pressure outside validity, or one that
        would start a state beyond :func:`state_plausible`, the neutral state marked not
        initialised (``z_age = -1``), which the next usable sample re-initialises.
    """
    s = _start(prm, g, y, r, prior)
    return [ca.if_else(s["ok"], x, n) for x, n in zip(s["state"], neutral_state(), strict=True)]


def _start_bits(prm: Any, s: dict[str, Any], braked: Any) -> tuple[Any, Any, dict[str, Any]]:
    checks = sv.start_checks(prm, s["z"], s["p"], s["v0"], s["a0"], braked)
    # a parameter set that contradicts the build's generation-time specialisation
    # (pamgen.model.symbols.specialise): the law would not be the one these parameters need.
    # Equal within SPECIALISED_REL_TOL (a value rounded to float is the same value; NaN is not)
    spec = getattr(prm, "specialised", ())
    differ = [
        ca.logic_not(ca.fabs(sym - value) <= SPECIALISED_REL_TOL * abs(value))
        for _, sym, value in spec
    ]
    checks["PARAMS"] = any_of(differ) if spec else 0.0
    status = sum(float(sg.start_bit(n)) * flag for n, flag in checks.items())
    refused = any_of(list(checks.values()))
    return status, refused, checks


def start_state(
    prm: Any, g: dict[str, list[Any]], y: Any, r: Any, braked: Any
) -> tuple[list[Any], Any]:
    """``ctrl_init``: the started state and the start-up bits (0: started).

    A refused start (any :data:`pamgen.model.signals.START_BITS`) writes the neutral state in
    ``sup_mode`` 3 (not started: the step commands the safe voltage and requests the brake until
    an init or ack succeeds), with the fault flag of the sensor that was refused.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        Gains split by :func:`pamgen.model.gains.split_gains`.
    y, r : casadi.SX
        Measurement and reference of this sample.
    braked : casadi.SX
        Non-zero: a brake holds the load (the hold band is not checked).

    Returns
    -------
    state : list of casadi.SX
        STATE layout.
    status : casadi.SX
        Sum of the start-up bits that refused.
    """
    s = _start(prm, g, y, r, "model")
    status, refused, checks = _start_bits(prm, s, braked)
    stopped = neutral_state(sv.NOT_STARTED)
    stopped[IDX["z_age"]] = 0.0
    stopped[IDX["p_fault"]] = ca.if_else(
        ca.logic_or(checks["P_INVALID"], checks["HOLD_BAND"]), 1.0, 0.0
    )
    stopped[IDX["z_fault"]] = ca.if_else(checks["Z_INVALID"], 1.0, 0.0)
    state = [
        ca.if_else(refused, x_stop, ca.if_else(s["ok"], x, n))
        for x, x_stop, n in zip(s["state"], stopped, neutral_state(), strict=True)
    ]
    return state, status


def ack_state(
    prm: Any, g: dict[str, list[Any]], st: list[Any], y: Any, r: Any, braked: Any
) -> tuple[list[Any], Any]:
    """``ctrl_ack``: clear a latched fault (a start from this sample), or refuse.

    Without a latched fault or mode (``sup_mode`` 0) the state is kept and 0 returned.  Else the
    checks of :func:`start_state`, and an encoder fault is refused while the encoder still
    repeats the reading it froze at (while the estimate has moved on by more than the gate):
    a refusal keeps the state (the reaction goes on) and returns the bits; an acknowledgement
    returns 0 with the state of :func:`start_state`.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    g : dict
        Gains split by :func:`pamgen.model.gains.split_gains`.
    st : list of casadi.SX
        The current state.
    y, r : casadi.SX
        Measurement and reference of this sample.
    braked : casadi.SX
        Non-zero: a brake holds the load.

    Returns
    -------
    state : list of casadi.SX
        The state after the call.
    status : casadi.SX
        0 (acknowledged, or nothing to acknowledge) or the start-up bits that refused.
    """
    x = dict(zip((s.name for s in sg.STATE), st, strict=True))
    pending = any_of([x["sup_mode"] != sv.TRACKING, x["p_fault"] != 0.0, x["z_fault"] != 0.0])
    s = _start(prm, g, y, r, "model")
    status, refused, _ = _start_bits(prm, s, braked)
    th = sv.thresholds(prm, g)
    z_hat = x["z_ref_prev_m"] + x["z_err_hat_m"]
    frozen = all_of(
        [
            x["z_fault"] != 0.0,
            s["z"] == x["z_meas_prev_m"],
            ca.fabs(z_hat - s["z"]) > th.z_gate_m,
        ]
    )
    status = status + float(sg.start_bit("Z_STILL_FROZEN")) * frozen
    refused = ca.logic_or(refused, frozen)
    started = [ca.if_else(s["ok"], v, n) for v, n in zip(s["state"], neutral_state(), strict=True)]
    keep = ca.logic_or(ca.logic_not(pending), refused)
    state = [ca.if_else(keep, old, new) for old, new in zip(st, started, strict=True)]
    return state, ca.if_else(pending, status, 0.0)
