"""The start-up sequence: a state machine of the loop rate, as CasADi functions (kernels).

One call per sample, ``startup_update(prm, gains, cfg, state, meas)``, from power-on until it
hands over to the controller (``pam_startup_step`` in C, :mod:`pamgen.model.startup_signals` for
the layouts).  The phases (docs/startup.md):

* **START**: 20 ms at the safe voltage, brake engaged, to start the velocity estimate; then by
  the readings: invalid -> WAIT_SENSORS; a brake fitted -> PRESSURISE; unbraked at rest with a
  pressure below the rest band (:func:`pamgen.model.startup.rest_band`) -> on a support (the
  deflated end stop): LIFTOFF; above it -> FAULT (no load hangs there: pam_ctrl_init would
  refuse it); otherwise hanging on the muscle -> MOVE.
* **PRESSURISE** (braked): the pressure loop brings the pressure to the target, first the
  model's hold pressure p_eq(z).  **PROBE**: the brake is released with the valve closed; if the
  trolley moves PROBE_COUNTS encoder counts, the brake is engaged again at once and the
  acceleration a = 2 d / t^2 over that free time corrects the target by -m a / A(z) (the load's
  error, measured): back to PRESSURISE.  A trolley that stays within PROBE_COUNTS for PROBE_S is
  balanced (within 2 m d / t^2, about 2 N) and stays released.  Releasing at the model's hold
  pressure alone would move it at up to 0.1 m/s when the load is 20 % off (docs/startup.md).
* **LIFTOFF** (on a support, or released below the range): the muscle force is ramped from
  PRELOAD_SHARE of the model's lift-off force m g + f_c at LIFT_FORCE_RATE_SHARE m g per second
  until the trolley rises LIFTOFF_COUNTS counts: the force that lifts it is then known.
* **MOVE**, **SETTLE**: a PID position loop (:func:`pamgen.model.startup.loop_gains`) through
  the force loop (eq. 19-21) moves the trolley to the hand-over position at the lift speed and
  holds it; its integral starts at the measured force (bumpless) and absorbs the model's load
  error.  At rest (within SETTLE_COUNTS counts for SETTLE_S) and with the start condition
  (:func:`pamgen.model.startup.start_condition`, unbraked: the brake is released from MOVE on)
  the sequence hands over: DONE, ``pam_ctrl_init`` with ``braked`` 0.
* **DONE**: the controller's state is the step's bumpless initial state
  (:func:`pamgen.model.controller_step.initial_state`, prior "residual"): the load has been at
  rest under closed loop, so the force the model measures beyond the weight is the model's
  error and the disturbance estimate starts at it.
* **FAULT**: a time-out, a load that cannot be balanced, a pressure outside the band at rest,
  the trolley above z_max, a brake that slips.  Safe voltage, brake engaged; latched.

Invalid readings in any phase: the safe voltage and the brake engaged for that sample, no phase
change (the time-out runs on).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model import startup_signals as ss
from pamgen.model.controller_state import corrected_pressure, initial_state
from pamgen.model.fastmath import tanh_rational
from pamgen.model.force_control import desired_pressure, inverse_flow, pressure_rate_command
from pamgen.model.gains import split_gains
from pamgen.model.logic import all_of, any_of, clip
from pamgen.model.muscle import piston_area
from pamgen.model.startup import (
    NOISE_SIGMA_MARGIN,
    flow_voltage,
    hold_pressure,
    loop_gains,
    pressure_loop_voltage,
    readings_valid,
    rest_band,
    start_condition,
)

#: START observes the sensors this long before it decides, s
OBSERVE_S = 0.02
#: faster than this at the end of START counts as moving (not resting on a support), m/s
MOVING_SPEED = 2.0e-3
#: the pressure is at its target within NOISE_SIGMA_MARGIN noise sigmas plus this, Pa ...
PRESSURE_TOL_FLOOR_PA = 1000.0
#: ... for this long, s
PRESSURE_SETTLE_S = 0.02
#: a probe ends when the trolley has moved this many encoder counts ...
PROBE_COUNTS = 20.0
#: ... or, balanced, after this long, s
PROBE_S = 0.04
#: at most this many probes
MAX_PROBES = 6.0
#: the engaged brake slips when the trolley moves this many counts (a probe's distance: the
#: brake is found out before the trolley is faster than a probe lets it be)
SLIP_COUNTS = 20.0
#: the lift-off ramp starts at this share of the model's lift-off force ...
PRELOAD_SHARE = 0.75
#: ... and rises by this share of the weight per second
LIFT_FORCE_RATE_SHARE = 0.5
#: lifted off once the trolley has risen this many counts
LIFTOFF_COUNTS = 20.0
#: the moves reach the lift speed in this time, s
LIFT_ACCEL_TIME_S = 0.2
#: the move's reference waits while the trolley lags it by more than this, m
MOVE_LAG_M = 5.0e-4
#: at rest: within this many counts of the hand-over position ...
SETTLE_COUNTS = 20.0
#: ... for this long, s
SETTLE_S = 0.25
#: FAULT_RANGE above max(z_max, first position) + this, m
GUARD_M = 1.0e-3
#: sample counters saturate here
COUNT_MAX = 1.0e7


def _is(x: Any, k: int) -> Any:
    """Whether x equals the whole number k (x holds whole numbers; no float equality test)."""
    return ca.logic_and(x > k - 0.5, x < k + 0.5)


def _pick(cases: list[tuple[Any, Any]], default: Any) -> Any:
    """The value of the first true condition of ``cases``, else ``default``."""
    out = default
    for cond, val in reversed(cases):
        out = ca.if_else(cond, val, out)
    return out


def startup_sample(prm: Any, gains: Any, cfg: Any, st: Any, y: Any) -> dict[str, Any]:
    """Symbolic body of ``startup_update`` (module docstring); returns named outputs."""
    S = {s.name: st[i] for i, s in enumerate(ss.STATE)}
    C = {s.name: cfg[i] for i, s in enumerate(ss.CONFIG)}
    P = {n: k for n, k, _ in ss.PHASES}
    c, ld, gas = prm.controller, prm.load, prm.gas
    T, m = c.sample_period_s, ld.mass_kg
    g = split_gains(gains)
    z, p = y[0], corrected_pressure(y[1], prm)
    valid = readings_valid(prm, z, p)
    ph, k_ph = S["phase"], S["phase_samples"]
    enc = prm.sensors.encoder_resolution_m

    # --- velocity estimate: the controller's (its gain, its bounds), with no jerk input;
    # restarted at the reading at the first sample of START
    L, a_pl, v_pl = g["vel_gain"], g["plaus"][0], g["plaus"][1]
    zb = S["z_hat_m"] + T * S["zdot_hat_m_per_s"] + 0.5 * T * T * S["zddot_hat_m_per_s2"]
    vb = S["zdot_hat_m_per_s"] + T * S["zddot_hat_m_per_s2"]
    inn = ca.if_else(valid, z - zb, 0.0)
    fresh = ca.logic_and(_is(ph, P["START"]), k_ph < 0.5)
    zh = ca.if_else(fresh, z, zb + L[0] * inn)
    vh = ca.if_else(fresh, 0.0, clip(vb + L[1] * inn, -v_pl, v_pl))
    ah = ca.if_else(fresh, 0.0, clip(S["zddot_hat_m_per_s2"] + L[2] * inn, -a_pl, a_pl))
    z_start = ca.if_else(fresh, z, S["z_start_m"])
    # never ask for more than pressure_max, or than the muscle held at the start (a load that
    # hangs above pressure_max is lowered on the air it has, not dropped to the limit)
    p_top = ca.fmin(ca.fmax(c.pressure_max_Pa, p), gas.supply_pressure_Pa)
    ceiling = ca.if_else(fresh, ca.if_else(valid, p_top, c.pressure_max_Pa), S["p_ceiling_Pa"])

    # --- the quantities the phases decide on
    area = piston_area(z, prm)
    f_meas = (p - gas.ambient_pressure_Pa) * area
    p_eq, band = hold_pressure(prm, z), rest_band(prm, z)
    v_lift = ca.fmax(ca.fmin(C["lift_speed_m_per_s"], c.range_return_speed_m_per_s), 0.0)
    a_lift = v_lift / LIFT_ACCEL_TIME_S
    goal = clip(z, C["z_goal_min_m"], ca.fmax(C["z_goal_max_m"], C["z_goal_min_m"]))
    braked_rig = C["brake_fitted"] > 0.5
    moving = ca.fabs(vh) > MOVING_SPEED
    p_tol = NOISE_SIGMA_MARGIN * prm.sensors.pressure_noise_Pa + PRESSURE_TOL_FLOOR_PA

    def weight(v: Any) -> Any:
        """Weight, Coulomb friction of the reference's direction, viscous friction, N."""
        eps_c = c.friction_comp_velocity_m_per_s
        return (
            m * ld.gravity_m_per_s2
            + ld.coulomb_friction_N * tanh_rational(v / eps_c)
            + ld.viscous_friction_Ns_per_m * v
        )

    # entering the position loop: reference at the estimate, integral at the measured force
    v_in = clip(vh, -v_lift, v_lift)
    loop_in = {"z_ref": zh, "v_ref": v_in, "f_int": f_meas - weight(v_in), "z_goal": goal}
    lift_force0 = PRELOAD_SHARE * (m * ld.gravity_m_per_s2 + ld.coulomb_friction_N)

    # --- per phase: the next phase and the state it starts or continues with
    keep = {
        "z_ref": S["z_ref_m"],
        "v_ref": S["zdot_ref_m_per_s"],
        "f_int": S["force_int_N"],
        "p_target": S["p_target_Pa"],
        "z_anchor": S["z_anchor_m"],
        "z_goal": S["z_goal_m"],
        "probes": S["probes"],
        "settle": 0.0,
    }
    FAULT = P["FAULT"]
    bits = {n: 0.0 for n, _, _ in ss.STATUS_BITS if n.startswith("FAULT_")}

    # START
    obs_done = k_ph * T >= OBSERVE_S - 0.5 * T
    low = ca.logic_and(p < p_eq - band, ca.logic_not(moving))
    high = ca.logic_and(p > p_eq + band, ca.logic_not(moving))
    start_next = _pick(
        [
            (ca.logic_not(valid), P["WAIT_SENSORS"]),
            (ca.logic_not(obs_done), P["START"]),
            (braked_rig, P["PRESSURISE"]),
            (low, P["LIFTOFF"]),
            (high, FAULT),
        ],
        P["MOVE"],
    )
    bits["FAULT_PRESSURE_BAND"] = ca.logic_and(_is(ph, P["START"]), _is(start_next, FAULT))
    p_hold = clip(p_eq, c.pressure_min_Pa, ceiling)
    start = {
        **keep,
        "p_target": p_hold,
        "z_anchor": z,
        "f_int": ca.if_else(_is(start_next, P["LIFTOFF"]), ca.fmax(f_meas, lift_force0), 0.0),
        "z_goal": goal,
        "probes": 0.0,
    }
    to_loop = _is(start_next, P["MOVE"])
    start.update({k: ca.if_else(to_loop, v, start[k]) for k, v in loop_in.items()})

    # WAIT_SENSORS
    wait_next = ca.if_else(valid, P["START"], P["WAIT_SENSORS"])

    # PRESSURISE
    slip = ca.fabs(z - S["z_anchor_m"]) > SLIP_COUNTS * enc
    near = ca.fabs(p - S["p_target_Pa"]) <= p_tol
    settle_p = ca.if_else(near, S["settle_samples"] + 1.0, 0.0)
    press_next = _pick(
        [(slip, FAULT), (settle_p * T >= PRESSURE_SETTLE_S - 0.5 * T, P["PROBE"])],
        P["PRESSURISE"],
    )
    bits["FAULT_BRAKE"] = ca.logic_and(_is(ph, P["PRESSURISE"]), slip)
    press = {**keep, "settle": ca.if_else(_is(press_next, P["PRESSURISE"]), settle_p, 0.0)}
    press["z_anchor"] = ca.if_else(_is(press_next, P["PROBE"]), z, S["z_anchor_m"])

    # PROBE: the brake released at the sample PROBE began, so the trolley was free this long
    t_free = (k_ph + 1.0) * T
    d = z - S["z_anchor_m"]
    moved = ca.fabs(d) >= PROBE_COUNTS * enc
    p_new = S["p_target_Pa"] - m * (2.0 * d / (t_free * t_free)) / area
    n_probe = S["probes"] + 1.0
    cant = any_of([p_new > ceiling, p_new < c.pressure_min_Pa, n_probe >= MAX_PROBES])
    below = z < C["z_goal_min_m"]
    probe_next = _pick(
        [
            (ca.logic_and(moved, cant), FAULT),
            (moved, P["PRESSURISE"]),
            (ca.logic_and(t_free >= PROBE_S - 0.5 * T, below), P["LIFTOFF"]),
            (t_free >= PROBE_S - 0.5 * T, P["MOVE"]),
        ],
        P["PROBE"],
    )
    bits["FAULT_HOLD"] = ca.logic_and(_is(ph, P["PROBE"]), ca.logic_and(moved, cant))
    probe = {**keep, "p_target": ca.if_else(moved, p_new, S["p_target_Pa"])}
    probe["z_anchor"] = ca.if_else(_is(probe_next, P["PROBE"]), S["z_anchor_m"], z)
    probe["probes"] = ca.if_else(moved, n_probe, S["probes"])
    probe["f_int"] = ca.if_else(_is(probe_next, P["LIFTOFF"]), f_meas, S["force_int_N"])
    probe.update(
        {k: ca.if_else(_is(probe_next, P["MOVE"]), v, probe[k]) for k, v in loop_in.items()}
    )

    # LIFTOFF: the force ramp; its pressure target
    f_ramp = S["force_int_N"] + LIFT_FORCE_RATE_SHARE * m * ld.gravity_m_per_s2 * T
    p_ramp = gas.ambient_pressure_Pa + f_ramp / area
    lifted = z - S["z_anchor_m"] >= LIFTOFF_COUNTS * enc
    lift_next = _pick([(lifted, P["MOVE"]), (p_ramp > ceiling, FAULT)], P["LIFTOFF"])
    bits["FAULT_HOLD"] = ca.logic_or(
        bits["FAULT_HOLD"], ca.logic_and(_is(ph, P["LIFTOFF"]), _is(lift_next, FAULT))
    )
    lift = {**keep, "f_int": f_ramp, "p_target": p_ramp}
    lift.update({k: ca.if_else(lifted, v, lift[k]) for k, v in loop_in.items()})

    # MOVE: a reference at the lift speed and acceleration toward the goal, waiting while the
    # trolley lags it
    dz = S["z_goal_m"] - S["z_ref_m"]
    lag = ca.fabs(S["z_ref_m"] - zh) > MOVE_LAG_M
    v_des = ca.if_else(lag, 0.0, ca.sign(dz) * ca.fmin(v_lift, ca.sqrt(2.0 * a_lift * ca.fabs(dz))))
    dv = clip(v_des - S["zdot_ref_m_per_s"], -a_lift * T, a_lift * T)
    v_mv = S["zdot_ref_m_per_s"] + dv
    z_mv = S["z_ref_m"] + 0.5 * T * (S["zdot_ref_m_per_s"] + v_mv)
    dz_n = S["z_goal_m"] - z_mv
    reached = ca.logic_or(dz * dz_n <= 0.0, ca.fabs(dz_n) <= 1.0e-7)
    move_next = ca.if_else(reached, P["SETTLE"], P["MOVE"])
    move = {
        **keep,
        "z_ref": ca.if_else(reached, S["z_goal_m"], z_mv),
        "v_ref": ca.if_else(reached, 0.0, v_mv),
    }

    # SETTLE: at rest near the goal for SETTLE_S, then the start condition decides
    near_goal = ca.fabs(z - S["z_goal_m"]) <= SETTLE_COUNTS * enc
    settle_z = ca.if_else(near_goal, S["settle_samples"] + 1.0, 0.0)
    rested = settle_z * T >= SETTLE_S - 0.5 * T
    ok = start_condition(prm, z, y[1], 0.0)
    settle_next = _pick([(ca.logic_and(rested, ok), P["DONE"]), (rested, FAULT)], P["SETTLE"])
    bits["FAULT_PRESSURE_BAND"] = ca.logic_or(
        bits["FAULT_PRESSURE_BAND"], ca.logic_and(_is(ph, P["SETTLE"]), _is(settle_next, FAULT))
    )
    settle = {**keep, "z_ref": S["z_goal_m"], "v_ref": 0.0, "settle": settle_z}

    # --- the phase's choice; invalid readings change nothing
    table = [
        (P["START"], start_next, start),
        (P["WAIT_SENSORS"], wait_next, keep),
        (P["PRESSURISE"], press_next, press),
        (P["PROBE"], probe_next, probe),
        (P["LIFTOFF"], lift_next, lift),
        (P["MOVE"], move_next, move),
        (P["SETTLE"], settle_next, settle),
    ]
    active = any_of([_is(ph, k) for k, _, _ in table])
    held = ca.logic_and(ca.logic_not(valid), ca.logic_not(_is(ph, P["START"])))
    nxt = _pick([(held, ph), *((_is(ph, k), n) for k, n, _ in table)], ph)
    new = {
        key: _pick([(held, keep[key]), *((_is(ph, k), u[key]) for k, _, u in table)], keep[key])
        for key in keep
    }
    new["settle"] = ca.if_else(held, S["settle_samples"], new["settle"])
    samples = ca.if_else(active, ca.fmin(S["samples"] + 1.0, COUNT_MAX), S["samples"])
    bits["FAULT_TIMEOUT"] = ca.logic_and(active, samples * T >= C["timeout_s"] - 0.5 * T)
    above = ca.fmax(c.z_max_m, z_start) + GUARD_M
    bits["FAULT_RANGE"] = all_of([active, valid, z > above])
    for name in ("FAULT_PRESSURE_BAND", "FAULT_BRAKE", "FAULT_HOLD"):
        bits[name] = ca.logic_and(bits[name], ca.logic_not(held))
    fault_now = any_of(list(bits.values()))
    nxt = ca.if_else(ca.logic_and(active, fault_now), FAULT, nxt)
    faults = S["faults"] + sum(float(ss.status_bit(n)) * f for n, f in bits.items())
    faults = ca.if_else(active, faults, S["faults"])

    # --- the output of the phase this sample ends in
    is_nxt = {name: _is(nxt, k) for name, k in P.items()}
    looping = ca.logic_and(ca.logic_or(is_nxt["MOVE"], is_nxt["SETTLE"]), valid)
    moving_on = ca.logic_and(_is(ph, P["MOVE"]), is_nxt["MOVE"])
    a_ref = ca.if_else(moving_on, (new["v_ref"] - S["zdot_ref_m_per_s"]) / T, 0.0)
    kv, kp, ki = loop_gains(prm)
    e = new["z_ref"] - zh
    f_des = new["f_int"] + weight(new["v_ref"]) + m * (a_ref + kv * (new["v_ref"] - vh) + kp * e)
    p_raw = desired_pressure(f_des, z, prm)
    p_des = clip(p_raw, c.pressure_min_Pa, ceiling)
    free = ca.logic_and(p_raw >= c.pressure_min_Pa, p_raw <= ceiling)
    integrate = ca.logic_and(looping, free)
    new["f_int"] = ca.if_else(integrate, new["f_int"] + T * m * ki * e, new["f_int"])
    nu = pressure_rate_command(p, p_des, z, vh, prm)
    u_loop = flow_voltage(prm, p, inverse_flow(nu, p, z, vh, prm))
    pressing = ca.logic_and(ca.logic_or(is_nxt["PRESSURISE"], is_nxt["LIFTOFF"]), valid)
    u_press = pressure_loop_voltage(prm, p, new["p_target"], z)
    safe = prm.valve.safe_voltage_V
    valve = _pick([(looping, u_loop), (pressing, u_press)], safe)
    engaged = any_of([is_nxt[n] for n in ("START", "WAIT_SENSORS", "PRESSURISE", "FAULT")])
    engage = ca.logic_and(braked_rig, ca.logic_or(engaged, ca.logic_not(valid)))
    brake = ca.if_else(engage, 1.0, 0.0)
    p_out = _pick([(looping, p_des), (pressing, new["p_target"])], 0.0)
    handover = ca.logic_and(ca.logic_not(_is(ph, P["DONE"])), is_nxt["DONE"])

    status = (
        faults
        + float(ss.status_bit("DONE")) * is_nxt["DONE"]
        + float(ss.status_bit("BRAKE_ENGAGED")) * brake
        + float(ss.status_bit("WAIT_SENSORS")) * ca.logic_not(valid)
    )
    k_next = ca.if_else(_is(nxt, ph), ca.fmin(k_ph + 1.0, COUNT_MAX), 0.0)
    state = {
        "phase": nxt,
        "samples": samples,
        "phase_samples": k_next,
        "z_hat_m": zh,
        "zdot_hat_m_per_s": vh,
        "zddot_hat_m_per_s2": ah,
        "z_ref_m": new["z_ref"],
        "zdot_ref_m_per_s": new["v_ref"],
        "force_int_N": new["f_int"],
        "p_target_Pa": new["p_target"],
        "p_ceiling_Pa": ceiling,
        "z_anchor_m": new["z_anchor"],
        "z_goal_m": new["z_goal"],
        "z_start_m": z_start,
        "probes": new["probes"],
        "settle_samples": new["settle"],
        "faults": faults,
    }
    out = {
        "valve_V": valve,
        "brake": brake,
        "phase": nxt,
        "z_hold_m": new["z_goal"],
        "pressure_des_Pa": p_out,
        "force_des_N": ca.if_else(looping, f_des, 0.0),
        "vel_est_m_per_s": vh,
    }
    hold_ref = ca.vertcat(new["z_goal"], 0.0, 0.0, 0.0)
    ctrl = initial_state(prm, g, y, hold_ref, "residual")
    return {
        "state": ca.vertcat(*[state[s.name] for s in ss.STATE]),
        "out": ca.vertcat(*[out[s.name] for s in ss.OUTPUT]),
        "status": status,
        "handover": handover,
        "ctrl_state": ca.vertcat(*ctrl),
    }
