"""One sample of the tracking law, equation by equation (the body of ``ctrl_update``).

:func:`sample_step` builds the update's expressions: re-initialisation of a lost state, input
and plausibility checks, position/velocity estimate, the sensor supervision, disturbance
observer output (eq. 32, with the muscle force measured), state feedback + feed-forward
(eq. 26, 34), weight/friction compensation, inverse force (eq. 21) with pressure limits,
pressure-rate law (eq. 19), inverse flow (eq. 20) or the bounded return into the operating
range, observer update (eq. 31, discretised), pressure prediction, and the effective voltage
that delivers the commanded flow (the exact inverse of the valve's flow, eq. 4-6).
:mod:`pamgen.model.controller_kernels` makes the CasADi functions of it and of the other
kernels.

Anti-windup (docs/derivations.md, "Anti-windup"): the observer is driven by the force command
the actuator can deliver, back-calculated through the inner loop from the flow the valve can
pass at the measured pressure and from the pressure limits; without saturation it is the
command itself, so the linear design of eq. (22)-(33) is unchanged.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model import supervision as sv
from pamgen.model.controller_state import (
    AGE_MAX,
    IDX,
    compensation_force,
    corrected_pressure,
    initial_state,
    measured_force,
    reference_ok,
    state_plausible,
)
from pamgen.model.envelope import recovery_speed
from pamgen.model.envelope_capacity import flow_capacity
from pamgen.model.force_control import desired_pressure, inverse_flow, pressure_rate_command
from pamgen.model.gains import split_gains
from pamgen.model.hysteresis import direction_next
from pamgen.model.logic import all_of as _all
from pamgen.model.logic import any_of as _any
from pamgen.model.logic import finite as _finite
from pamgen.model.muscle import muscle_volume, muscle_volume_slope, piston_area
from pamgen.model.position_estimate import position_estimate
from pamgen.model.supervision import (
    next_mode,
    pressure_allowance_next,
    pressure_check,
    spool_prediction,
    stop_reference,
    thresholds,
)
from pamgen.model.trace import Trace
from pamgen.model.valve_inverse import effective_voltage_for_flow


def sample_step(
    prm: Any,
    gains: Any,
    st_in: Any,
    y: Any,
    r: Any,
    tr: Trace | None = None,
    valve_flow: tuple[Any, Any] | None = None,
) -> dict[str, Any]:
    """Symbolic body of ctrl_update, equation by equation; returns named outputs.

    ``tr`` records the sections and the named intermediates that the generated C shows
    (:mod:`pamgen.model.trace`); the expressions are the same with or without it.
    ``valve_flow``, the valve's full inflow and outflow at the measured pressure
    (:func:`pamgen.model.measured_flow.measured_flow_capacity`, kg/s), is taken for the flow
    limits whenever the pressure reading is accepted: the law's own flow at the pressure it
    uses is then that value, so it is computed only when the reading is not (a guarded region
    of the printer).  Without it the law always computes its own.
    """
    tr = tr if tr is not None else Trace()
    nm = tr.name
    g = split_gains(gains)
    c, gas = prm.controller, prm.gas
    T = c.sample_period_s
    v_pl = g["plaus"][1]
    th = thresholds(prm, g)
    latch = prm.supervision.latch > 0.5
    # the pressure reading minus the sensor's identified offset, before any check uses it
    z, p = y[0], corrected_pressure(y[1], prm)

    # --- a lost state (non-finite, or never initialised) is re-initialised from this sample
    # (a start that pam_ctrl_init refused, sup_mode 3, is no lost state: pam_ctrl_step does not
    # call this kernel then, codegen/runtime/controller_runtime.c; here it holds at the safe
    # voltage)
    n_st = len(sg.STATE)
    state_ok = state_plausible(prm, g, [st_in[i] for i in range(n_st)])
    reset = ca.logic_or(ca.logic_not(state_ok), st_in[IDX["z_age"]] < 0.0)
    fresh = initial_state(prm, g, y, r, "residual")
    st = [ca.if_else(reset, fresh[i], st_in[i]) for i in range(n_st)]
    x = dict(zip((s.name for s in sg.STATE), st, strict=True))
    rho0, rho1 = x["rho_dis_N"], x["rho_force_N"]
    z_age, h = x["z_age"], x["hys_dir"]
    mode = x["sup_mode"]
    tr.section("Supervision mode: while stopping, the stop reference replaces the caller's")
    # --- the controlled stop (sup_mode 1, model.supervision.stop_reference): constant
    # deceleration from the estimate at detection to rest, then rest.  A re-initialised state
    # tracks, so the stop reads the state as it came in (the re-initialisation's work stays in
    # its guarded region, computed only when it is needed)
    stopping = nm(
        "stopping", ca.logic_and(ca.logic_not(reset), st_in[IDX["sup_mode"]] == sv.STOPPING)
    )
    r_stop = stop_reference(prm, th, st_in[IDX["z_ref_prev_m"]], st_in[IDX["stop_v_m_per_s"]])
    zd, zd1, zd2, zd3 = (ca.if_else(stopping, a, r[i]) for i, a in enumerate(r_stop))
    tr.section("Checks: measurement and reference (a comparison with NaN is false)")

    # --- input checks (comparisons with NaN are false, so NaN fails every test)
    z_finite = nm("z_finite", _finite(z))
    ref_ok = nm("ref_ok", reference_ok(prm, g, [zd, zd1, zd2, zd3]))
    est = position_estimate(prm, g, th, x, z, (zd, zd1, zd2, zd3), ref_ok, z_finite, latch, tr)
    # the estimate's fields under the names the equations below use
    zd_u, zd1_u, z_possible, frozen = est.zd_u, est.zd1_u, est.z_possible, est.frozen
    frozen_n, z_fault, usable, z_ok = est.frozen_n, est.z_fault, est.usable, est.z_ok
    z_reacq, zh_n, z_used = est.z_reacq, est.zh_n, est.z_used
    zdot_obs, zdot_hat = est.zdot_obs, est.zdot_hat
    tr.section("Pressure supervision: residual against the model (model.supervision)")

    # --- the reading against the model's prediction: a jump beyond the threshold is bridged by
    # the prediction, a drift accumulates in the CUSUM; bridged longer than pressure_bridge_s, or
    # a CUSUM beyond the threshold, is a pressure-sensor fault (latched with supervision.latch)
    # the prediction with the flow the spool passed (model.supervision.spool_prediction)
    p_pred, u_spool_n = spool_prediction(prm, th, x)
    p_pred = nm("p_pred_Pa", p_pred)
    pc = pressure_check(
        prm, th, p, {**x, "p_pred_Pa": p_pred}, ca.logic_and(latch, x["p_fault"] != 0.0), AGE_MAX
    )
    p_fault = nm("p_fault", ca.logic_or(ca.logic_and(latch, x["p_fault"] != 0.0), pc.fault))
    p_used = nm("p_used_Pa", ca.if_else(pc.accepted, p, p_pred))
    tr.section("Checks: operating range of the values used, faults, supervision mode")

    # --- operating range of the values used
    z_in = ca.logic_and(z_used >= c.z_min_m, z_used <= c.z_max_m)
    returning = c.range_return_speed_m_per_s > 0.0
    nonfinite = ca.logic_not(z_finite)
    range_fault = ca.logic_and(
        z_finite,
        ca.logic_or(
            ca.logic_not(z_possible), ca.logic_and(ca.logic_not(z_in), ca.logic_not(returning))
        ),
    )
    ref_fault = ca.logic_not(ref_ok)
    fault = nm("fault", _any([nonfinite, range_fault, ref_fault]))
    # --- the supervision's mode after this sample (model.supervision.next_mode); a state that
    # could not be re-initialised (no usable measurement) also holds at the safe voltage
    mode_n = nm("sup_mode_next", next_mode(prm, mode, p_fault, z_fault))
    # (from the measurement alone: the re-initialisation's work is done only when it is needed,
    # a guarded region of the printer)
    keep = ca.logic_and(reset, ca.logic_not(ca.logic_and(z_finite, pc.valid)))
    safe = nm("safe_hold", ca.logic_or(mode_n >= sv.SAFE_HOLD, keep))
    entering = ca.logic_and(ca.logic_not(stopping), mode_n == sv.STOPPING)
    # the safe voltage on a fault and in the hold at the safe voltage; the return into the range
    # only without them (its condition has "not halt" as a factor: the printer nests its block
    # inside the one of the effective voltage)
    halt = ca.logic_or(fault, safe)
    range_return = nm("range_return", ca.logic_and(ca.logic_not(halt), ca.logic_not(z_in)))

    # --- disturbance observer output, eq. (32)
    tr.section("Disturbance observer output, eq. (32)")
    H2, H4 = g["H"]
    F_dis = nm("F_dis_hat_N", rho0 + H2 * zdot_obs)
    F_m = nm("F_m_hat_N", rho1 + H4 * zdot_obs)
    tr.section("State feedback and feed-forward, eq. (26)-(27), (34)")
    nm("A_m2", piston_area(z_used, prm))  # eq. (12), shared by every later section
    # --- state feedback and feed-forward, eq. (26)-(27), (34); disturbance compensation.
    # Large errors: the position feedback force K2 e saturates at K3 v_r, so the loop closes
    # the error at the recovery speed v_r (model.envelope.recovery_speed), which the valve
    # can stop; below that the law is the linear one
    K, V = g["K"], g["V"]
    rt = gas.R_J_per_kgK * gas.T_K
    # the valve's flow at its voltage limits at the pressure used (a fitted flow function when
    # the build fixed the heat capacity ratio: pamgen.model.symbols.specialise)
    mdot_in, mdot_out = flow_capacity(p_used, prm)
    if valve_flow is not None:
        # an accepted reading is the pressure used, finite: the measured pressure's flow
        mdot_in, mdot_out = (
            ca.if_else(pc.accepted, shared, own)
            for shared, own in zip(valve_flow, (mdot_in, mdot_out), strict=True)
        )
    # stopping a return from above (e > 0, moving down) raises the force: the inflow limits
    # it; from below, the outflow
    e_raw = z_used - zd
    stop_flow = ca.if_else(e_raw > 0.0, mdot_in, -mdot_out)
    f_lim = ca.fabs(K[2]) * recovery_speed(z_used, prm, stop_flow)
    f_pos = nm("F_pos_N", ca.fmin(ca.fmax(K[1] * e_raw, -f_lim), f_lim))
    F_ff = nm("F_ff_N", V[0] * zd + V[1] * zd1 + V[2] * zd2 + V[3] * zd3)
    F_md = nm("F_md_N", F_ff - (K[0] * F_m + f_pos + K[1] * zd + K[2] * zdot_hat) - F_dis)
    tr.section("Compensation of weight and Coulomb friction: F_d = F_md + F_com")
    F_com = nm("F_com_N", compensation_force(prm, zd1))
    F_d = nm("F_d_N", F_md + F_com)
    # --- hysteresis direction (model.hysteresis): Dahl's state driven by the reference
    # velocity, exact over the sample (H3); it holds at rest and on a bad reference
    tr.section("Hysteresis direction state, driven by the reference velocity (H3)")
    # (a build without hysteresis, muscle.hysteresis_fraction fixed at 0: the state stays 0)
    no_hysteresis = isinstance(prm.muscle.hysteresis_fraction, float)
    h_next = nm(
        "hys_dir_next",
        ca.SX(0.0)
        if no_hysteresis and prm.muscle.hysteresis_fraction == 0.0
        else direction_next(h, zd1_u, T, prm.muscle.hysteresis_length_m),
    )
    hdot = (h_next - h) / T
    # --- inverse force with pressure limits, eq. (21) with the hysteresis (H4)
    tr.section("Inverse force with pressure limits, eq. (21)")
    p_raw = desired_pressure(F_d, z_used, prm, h)
    p_d = nm("p_d_Pa", ca.fmin(ca.fmax(p_raw, c.pressure_min_Pa), c.pressure_max_Pa))
    limited = ca.logic_or(p_raw < c.pressure_min_Pa, p_raw > c.pressure_max_Pa)
    # --- pressure-rate law and inverse flow, eq. (19)-(20)
    tr.section("Pressure-rate law, eq. (19)")
    nu = nm("nu_Pa_per_s", pressure_rate_command(p_used, p_d, z_used, zdot_hat, prm, h, hdot))
    tr.section("Inverse flow, eq. (20)")
    vol_used = nm("V_m3", muscle_volume(z_used, prm))  # eq. (7), shared by the later sections
    # the pressure change over one sample per kg/s of flow, eq. (3): computed here, before the
    # guarded block of the effective voltage that uses it (pamgen.codegen.printer_regions)
    kv = gas.polytropic_exponent / vol_used
    step_per_flow = nm("p_step_per_flow_Pa_s_per_kg", (T * gas.R_J_per_kgK * gas.T_K) * kv)
    mdot_ctrl = nm("mdot_ctrl_kg_per_s", inverse_flow(nu, p_used, z_used, zdot_hat, prm))
    tr.section("Anti-windup: the force the actuator can deliver (back-calculation)")
    # --- anti-windup: the force command the actuator can deliver (back-calculation).  The
    # valve passes at most its full in/outflow at the measured pressure (eq. 6); inverting
    # eq. (20) and (19) for that flow gives the pressure rate and the desired pressure that
    # the unsaturated inner loop would have turned into it, and eq. (21) the force command
    mdot_sat = ca.fmin(ca.fmax(mdot_ctrl, mdot_out), mdot_in)
    vol, vol_slope = muscle_volume(z_used, prm), muscle_volume_slope(z_used, prm)
    nu_sat = (mdot_sat - vol_slope * zdot_hat * p_used / rt) * gas.polytropic_exponent * rt / vol
    p_eff = p_d + (nu_sat - nu) / c.force_loop_gain_per_s
    u_eff = nm("F_eff_N", measured_force(p_eff, z_used, zd1, prm, h))
    tr.section("Bounded return into the operating range; flow and direct voltage")
    # --- bounded return into the operating range: the flow that, at constant pressure, moves
    # the trolley toward the range at the return speed (eq. 3 with p' = 0), never beyond the
    # pressure limits
    z_edge = ca.fmin(ca.fmax(z_used, c.z_min_m), c.z_max_m)
    v_ret = c.range_return_speed_m_per_s * ca.if_else(z_used > c.z_max_m, -1.0, 1.0)
    mdot_ret = p_used * muscle_volume_slope(z_edge, prm) * v_ret / rt
    stop = ca.logic_or(
        ca.logic_and(mdot_ret > 0.0, p_used >= c.pressure_max_Pa),
        ca.logic_and(mdot_ret < 0.0, p_used <= c.pressure_min_Pa),
    )
    mdot_ret = ca.if_else(stop, 0.0, mdot_ret)
    mdot = nm("mdot_kg_per_s", ca.if_else(range_return, mdot_ret, mdot_ctrl))
    # its voltage, from the exact inverse of eq. (4)-(5) beyond the dead zone: the opening is
    # linear in U there, so U = edge + mdot (U_limit - edge) / mdot(U_limit) at this pressure
    v = prm.valve
    edge_in = v.zero_shift_V + v.deadzone_halfwidth_V
    edge_out = v.zero_shift_V - v.deadzone_halfwidth_V
    u_ret = ca.if_else(
        mdot_ret > 0.0,
        edge_in + mdot_ret * (v.voltage_max_V - edge_in) / mdot_in,
        ca.if_else(
            mdot_ret < 0.0,
            edge_out + mdot_ret * (v.voltage_min_V - edge_out) / mdot_out,
            v.safe_voltage_V,
        ),
    )
    direct = ca.logic_or(halt, range_return)
    # the return voltage only while returning (a fault excludes it), else the safe voltage:
    # ctrl_output reads u_direct only when direct.  The return path's work (two divisions) is
    # then needed only while returning: the printer gives it its own block inside the no-fault
    # block of the effective voltage (a nested guarded region, pamgen.codegen.printer_regions)
    u_direct = nm("u_direct_V", ca.if_else(range_return, u_ret, v.safe_voltage_V))

    # --- observer update, eq. (31) discretised (model.gains.observer_discretisation)
    tr.section("Observer update, eq. (31), discretised; pressure prediction, eq. (3)")
    ph, gm = g["obs_phi"], g["obs_gamma"]
    rho0_n = nm("rho_dis_next_N", ph[0] * rho0 + ph[1] * rho1 + gm[0] * u_eff + gm[1] * zdot_obs)
    rho1_n = nm("rho_force_next_N", ph[2] * rho0 + ph[3] * rho1 + gm[2] * u_eff + gm[3] * zdot_obs)
    # --- pressure prediction for the next sample: eq. (3) with the flow the valve can pass
    # (none at the safe voltage: it holds the air)
    # (the change per kg/s of flow: the next sample replaces the commanded flow's part by the
    # flow of the spool's position, model.supervision.spool_prediction, from the changes at
    # full in- and outflow)
    step_flow = ca.if_else(halt, 0.0, step_per_flow * ca.fmin(ca.fmax(mdot, mdot_out), mdot_in))
    # eq. (3) over one sample: the flow's change and the compression's
    step_comp = (T * kv) * (p_used * vol_slope * zdot_hat)
    # the observer models the closed force loop: it holds while that loop is not closed, and
    # while the encoder is dead-reckoned (its velocity is the reference's)
    hold_obs = _any([halt, range_return, z_fault])
    p_next = ca.fmin(
        ca.fmax(p_used + (step_flow - step_comp), gas.ambient_pressure_Pa), gas.supply_pressure_Pa
    )
    p_next = nm("p_next_Pa", p_next)
    allow_n, env_n = pressure_allowance_next(
        prm,
        th,
        pc.accepted,
        x["p_allow_Pa"],
        x["p_rate_env_Pa_per_s"],
        p_next - p_used,
        gas.supply_pressure_Pa,
    )

    def age(ok: Any, a: Any) -> Any:
        return ca.if_else(ok, 0.0, ca.fmin(a + 1.0, AGE_MAX))

    # --- entering the controlled stop: the stop reference starts at the estimate (the error
    # state is re-expressed against it); while stopping it carries its own velocity
    e_n = ca.if_else(entering, zh_n[0] + zd_u - z_used, zh_n[0])
    v_stop = ca.if_else(entering, ca.fmin(ca.fmax(zdot_hat, -v_pl), v_pl), zd1)
    v_stop = ca.if_else(mode_n == sv.STOPPING, v_stop, 0.0)
    next_values = {
        "rho_dis_N": ca.if_else(hold_obs, rho0, rho0_n),
        "rho_force_N": ca.if_else(hold_obs, rho1, rho1_n),
        "z_err_hat_m": e_n,
        "zdot_hat_m_per_s": zh_n[1],
        "zddot_hat_m_per_s2": zh_n[2],
        "z_ref_prev_m": ca.if_else(entering, z_used, zd_u),
        "p_pred_Pa": p_next,
        "z_age": age(ca.logic_or(z_ok, z_reacq), z_age),
        "p_age": pc.age,
        "hys_dir": h_next,
        "z_meas_prev_m": ca.if_else(z_finite, z, x["z_meas_prev_m"]),
        "z_frozen_n": frozen_n,
        "p_allow_Pa": allow_n,
        "p_rate_env_Pa_per_s": env_n,
        # a fault restarts the CUSUM (with latch 0 the reading is tested afresh)
        "p_cusum_hi_Pa": ca.if_else(p_fault, 0.0, pc.cusum_hi),
        "p_cusum_lo_Pa": ca.if_else(p_fault, 0.0, pc.cusum_lo),
        "p_fault": ca.if_else(p_fault, 1.0, 0.0),
        "z_fault": ca.if_else(z_fault, 1.0, 0.0),
        "sup_mode": mode_n,
        "stop_v_m_per_s": v_stop,
        # pam_ctrl_step stores this sample's set-point voltage after the output
        "u_cmd_V": x["u_cmd_V"],
        "u_spool_V": u_spool_n,
        "p_step_flow_Pa": step_flow,
        "p_step_in_Pa": step_per_flow * mdot_in,
        "p_step_out_Pa": step_per_flow * mdot_out,
    }
    new_state = [next_values[s.name] for s in sg.STATE]
    diag = [F_md, F_d, p_d, nu, mdot, F_m, F_dis, zdot_hat]
    tr.section("Effective voltage of the commanded flow: the inverse of eq. (4)-(6)")
    e_cmd = nm("e_cmd_V", effective_voltage_for_flow(mdot, mdot_in, mdot_out, prm))

    def guard(x: Any) -> Any:
        return ca.if_else(halt, 0.0, x)

    at_rest = ca.logic_and(mode_n == sv.STOPPING, ca.logic_and(stopping, zd1 == 0.0))
    bits = {
        "PRESSURE_LIMITED": ca.logic_and(limited, ca.logic_not(ca.logic_or(halt, range_return))),
        "FAULT_MEAS_NONFINITE": nonfinite,
        "FAULT_MEAS_RANGE": range_fault,
        "FAULT_REF": ref_fault,
        "STATE_RESET": ca.logic_or(reset, z_reacq),
        "Z_IMPLAUSIBLE": _all([usable, ca.logic_not(z_ok), ca.logic_not(z_reacq)]),
        "P_IMPLAUSIBLE": _all([pc.valid, ca.logic_not(pc.consistent), ca.logic_not(p_fault)]),
        "RANGE_RETURN": range_return,
        "P_FAULT": ca.logic_or(p_fault, ca.logic_not(pc.valid)),
        "Z_FAULT": z_fault,
        "Z_FROZEN": frozen,
        # the caller's reference was ignored in this sample, or will be
        "SAFE_STOP": ca.logic_or(stopping, mode_n != sv.TRACKING),
        "BRAKE_REQUEST": ca.logic_or(mode_n >= sv.SAFE_HOLD, at_rest),
    }
    status = sum(float(sg.status_bit(n)) * flag for n, flag in bits.items())
    # a state that could not be re-initialised (no usable measurement) stays marked as such:
    # not initialised (the next sample re-initialises every field)
    i_age = IDX["z_age"]
    state_next = list(new_state)
    state_next[i_age] = ca.if_else(keep, fresh[i_age], new_state[i_age])
    return {
        "e_V": guard(e_cmd),
        "state": ca.vertcat(*state_next),
        "diag": ca.vertcat(*[guard(x) for x in diag]),
        "status": status,
        "direct": direct,
        "u_direct": u_direct,
    }
