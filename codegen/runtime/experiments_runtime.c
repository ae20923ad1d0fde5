/*
 * experiments_runtime.c: the hand-written interpreter of the generated experiment program.
 *
 * Real C, compiled and tested on its own against a generated <prefix>_experiments.h
 * (tests/codegen/test_experiments_codegen.py). `pamgen experiments` copies everything after the
 * "runtime begins" line into <prefix>_experiments.c, with pam_/PAM_ replaced by the prefix of
 * the run; the signatures are those of codegen/experiment_specs.py.
 *
 * One call of pam_exp_step per sample period: the safety limits, then the action of the
 * current program step (pam_exp_program, in order, never skipped), then the step's end test.
 * Every log record goes into out->log (at most PAM_EXP_LOG_MAX bytes per sample); the caller
 * sends them through its byte sink (hal_log_write). No heap, no statics, no recursion: the
 * whole state is the caller's pam_exp_state_t.
 */
#include "pam_experiments.h"

#include <string.h>

/* pamgen: runtime begins */
/* ---- log records: little-endian fields, CRC-16/CCITT-FALSE over header and payload ---- */

uint16_t pam_exp_crc16(const uint8_t *data, uint32_t n)
{
    uint16_t crc = 0xFFFFu;
    uint32_t i;
    int b;
    for (i = 0u; i < n; ++i) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
        for (b = 0; b < 8; ++b) {
            crc = ((crc & 0x8000u) != 0u) ? (uint16_t)((uint16_t)(crc << 1) ^ 0x1021u)
                                          : (uint16_t)(crc << 1);
        }
    }
    return crc;
}

static void pam_exp_put_u8(uint8_t *b, uint32_t *at, uint32_t v)
{
    b[*at] = (uint8_t)(v & 0xFFu);
    *at += 1u;
}

static void pam_exp_put_u16(uint8_t *b, uint32_t *at, uint32_t v)
{
    pam_exp_put_u8(b, at, v);
    pam_exp_put_u8(b, at, v >> 8);
}

static void pam_exp_put_u24(uint8_t *b, uint32_t *at, uint32_t v)
{
    pam_exp_put_u16(b, at, v);
    pam_exp_put_u8(b, at, v >> 16);
}

static void pam_exp_put_u32(uint8_t *b, uint32_t *at, uint32_t v)
{
    pam_exp_put_u16(b, at, v);
    pam_exp_put_u16(b, at, v >> 16);
}

/* IEEE single, little-endian: the log's one real format whatever pam_real is */
static void pam_exp_put_f32(uint8_t *b, uint32_t *at, pam_real x)
{
    const float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    pam_exp_put_u32(b, at, u);
}

/* round to the nearest integer, saturated to [lo, hi] */
static int32_t pam_exp_quant(pam_real x, pam_real lsb, int32_t lo, int32_t hi)
{
    const pam_real q = PAM_FLOOR(x / lsb + PAM_R(0.5));
    if (!(q > (pam_real)lo)) {
        return lo;
    }
    if (q > (pam_real)hi) {
        return hi;
    }
    return (int32_t)q;
}

/* start a record: header, its payload is written by the caller from the returned offset */
static uint32_t pam_exp_rec_begin(pam_exp_state_t *st, pam_exp_output_t *out, uint32_t type,
                                  uint32_t len)
{
    uint32_t at = out->n_log;
    if (at + PAM_EXP_REC_OVERHEAD + len > PAM_EXP_LOG_MAX) {
        st->n_log_overflow += 1u; /* never with the generated program: a record is dropped */
        return PAM_EXP_LOG_MAX;
    }
    pam_exp_put_u8(out->log, &at, PAM_EXP_REC_SYNC);
    pam_exp_put_u8(out->log, &at, type);
    pam_exp_put_u8(out->log, &at, len);
    pam_exp_put_u16(out->log, &at, st->seq);
    st->seq = (uint16_t)(st->seq + 1u);
    return at;
}

static void pam_exp_rec_end(pam_exp_output_t *out, uint32_t at)
{
    const uint16_t crc = pam_exp_crc16(&out->log[out->n_log], at - out->n_log);
    pam_exp_put_u16(out->log, &at, crc);
    out->n_log = at;
}

static void pam_exp_log_session(pam_exp_state_t *st, pam_exp_output_t *out)
{
    uint32_t at = pam_exp_rec_begin(st, out, PAM_EXP_REC_SESSION, PAM_EXP_SESSION_LEN);
    uint32_t i;
    if (at >= PAM_EXP_LOG_MAX) {
        return;
    }
    pam_exp_put_u8(out->log, &at, PAM_EXP_FORMAT_VERSION);
    pam_exp_put_u8(out->log, &at, st->step);
    pam_exp_put_u16(out->log, &at, PAM_EXP_N_STEPS);
    pam_exp_put_u32(out->log, &at, PAM_SAMPLE_PERIOD_US);
    for (i = 0u; i < 8u; ++i) {
        pam_exp_put_u8(out->log, &at, pam_exp_config.schedule_digest[i]);
    }
    for (i = 0u; i < 8u; ++i) {
        pam_exp_put_u8(out->log, &at, pam_exp_config.params_digest[i]);
    }
    for (i = 0u; i < PAM_EXP_RIG_NAME_LEN; ++i) {
        pam_exp_put_u8(out->log, &at, (uint32_t)(uint8_t)pam_exp_config.rig[i]);
    }
    pam_exp_rec_end(out, at);
}

static void pam_exp_log_run_begin(pam_exp_state_t *st, pam_exp_output_t *out,
                                  const pam_exp_step_t *s)
{
    uint32_t at = pam_exp_rec_begin(st, out, PAM_EXP_REC_RUN_BEGIN, PAM_EXP_RUN_BEGIN_LEN);
    if (at >= PAM_EXP_LOG_MAX) {
        return;
    }
    pam_exp_put_u8(out->log, &at, s->experiment);
    pam_exp_put_u8(out->log, &at, s->direction > 0 ? 1u : (s->direction < 0 ? 2u : 0u));
    pam_exp_put_u16(out->log, &at, s->run);
    pam_exp_put_u16(out->log, &at, st->step);
    pam_exp_put_u16(out->log, &at, s->log_every);
    pam_exp_put_u32(out->log, &at, st->tick);
    pam_exp_put_f32(out->log, &at, s->u_V);
    pam_exp_put_f32(out->log, &at, s->load_kg);
    pam_exp_put_f32(out->log, &at, s->vessel_m3);
    pam_exp_put_f32(out->log, &at, s->speed_m_per_s);
    pam_exp_put_f32(out->log, &at, s->z_end_m);
    pam_exp_rec_end(out, at);
}

static void pam_exp_log_run_end(pam_exp_state_t *st, pam_exp_output_t *out, uint32_t reason)
{
    uint32_t at = pam_exp_rec_begin(st, out, PAM_EXP_REC_RUN_END, PAM_EXP_RUN_END_LEN);
    if (at >= PAM_EXP_LOG_MAX) {
        return;
    }
    pam_exp_put_u16(out->log, &at, pam_exp_program[st->step].run);
    pam_exp_put_u32(out->log, &at, st->n_samples);
    pam_exp_put_u8(out->log, &at, reason);
    pam_exp_put_f32(out->log, &at, st->u_V);
    pam_exp_rec_end(out, at);
}

static void pam_exp_log_sample(pam_exp_state_t *st, pam_exp_output_t *out,
                               const pam_exp_input_t *in, uint32_t flags)
{
    uint32_t at = pam_exp_rec_begin(st, out, PAM_EXP_REC_SAMPLE | (flags & 0x0Fu),
                                    PAM_EXP_SAMPLE_LEN);
    if (at >= PAM_EXP_LOG_MAX) {
        return;
    }
    pam_exp_put_u8(out->log, &at, st->n_samples);
    pam_exp_put_u24(out->log, &at,
                    (uint32_t)pam_exp_quant(in->z_m, PAM_EXP_LOG_Z_LSB_M, -8388608, 8388607));
    pam_exp_put_u24(out->log, &at, (uint32_t)pam_exp_quant(in->p_Pa, PAM_EXP_LOG_P_LSB_PA, 0,
                                                            16777215));
    pam_exp_put_u16(out->log, &at,
                    (uint32_t)pam_exp_quant(st->u_V, PAM_EXP_LOG_U_LSB_V, -32768, 32767));
    pam_exp_rec_end(out, at);
    st->n_samples += 1u;
}

static void pam_exp_log_event(pam_exp_state_t *st, pam_exp_output_t *out, uint32_t type,
                              uint32_t code, pam_real a, pam_real b)
{
    uint32_t at = pam_exp_rec_begin(st, out, type, PAM_EXP_EVENT_LEN);
    if (at >= PAM_EXP_LOG_MAX) {
        return;
    }
    pam_exp_put_u8(out->log, &at, code);
    pam_exp_put_u8(out->log, &at, pam_exp_program[st->step].experiment);
    pam_exp_put_u16(out->log, &at, st->step);
    pam_exp_put_u16(out->log, &at, pam_exp_program[st->step].run);
    pam_exp_put_u32(out->log, &at, st->tick);
    pam_exp_put_f32(out->log, &at, a);
    pam_exp_put_f32(out->log, &at, b);
    pam_exp_rec_end(out, at);
}

/* ---- the sequencer ---- */

static pam_real pam_exp_abs(pam_real x)
{
    return x < PAM_R(0.0) ? -x : x;
}

static int pam_exp_differs(pam_real a, pam_real b)
{
    const pam_real scale = pam_exp_abs(a) > PAM_R(1.0) ? pam_exp_abs(a) : PAM_R(1.0);
    return pam_exp_abs(a - b) > PAM_R(1e-5) * scale;
}

uint32_t pam_exp_first_step(uint32_t experiment)
{
    uint32_t i;
    for (i = 0u; i < PAM_EXP_N_STEPS; ++i) {
        if (pam_exp_program[i].experiment == experiment && pam_exp_program[i].op != PAM_EXP_OP_END) {
            return i;
        }
    }
    return PAM_EXP_N_STEPS - 1u;
}

uint32_t pam_exp_init(const pam_params_t *prm, uint32_t first_step, pam_exp_state_t *st)
{
    const pam_exp_config_t *c = &pam_exp_config;
    st->step = first_step < PAM_EXP_N_STEPS ? first_step : PAM_EXP_N_STEPS - 1u;
    st->tick = 0u;
    st->step_tick = 0u;
    st->result = PAM_EXP_RUNNING;
    st->abort_reason = PAM_EXP_ABORT_NONE;
    st->seq = 0u;
    st->n_samples = 0u;
    st->n_log_overflow = 0u;
    st->hold_ticks = 0u;
    st->phase = 0u;
    st->lifted = 0u;
    st->control_on = 0u;
    st->started = 0u;
    st->u_V = prm->valve_safe_voltage_V;
    st->u_det_V = PAM_R(0.0);
    st->baseline_Pa_per_s = PAM_R(0.0);
    st->filt_p_Pa = PAM_R(0.0);
    st->filt_rate_Pa_per_s = PAM_R(0.0);
    st->z_start_m = PAM_R(0.0);
    st->z_ref_end_m = PAM_R(0.0);
    st->liftoff_Pa = PAM_R(0.0);
    st->giveup_V = PAM_R(0.0);
    st->move_ticks = 0u;
    st->confirm_ticks = 0u;
    st->edge_V[0] = PAM_R(0.0);
    st->edge_V[1] = PAM_R(0.0);
    st->edge_found[0] = 0u;
    st->edge_found[1] = 0u;
    if (pam_exp_differs(prm->valve_zero_shift_V, c->u_zero_V) ||
        pam_exp_differs(prm->valve_deadzone_halfwidth_V, c->u_half_V) ||
        pam_exp_differs(prm->gas_ambient_pressure_Pa, c->p0_Pa) ||
        pam_exp_differs(prm->gas_supply_pressure_Pa, c->ps_Pa) ||
        pam_exp_differs(prm->controller_sample_period_s, c->period_s)) {
        st->result = PAM_EXP_ABORTED;
        st->abort_reason = PAM_EXP_ABORT_PARAMS;
        return PAM_EXP_ABORT_PARAMS;
    }
    return PAM_EXP_ABORT_NONE;
}

static uint32_t pam_exp_ticks(pam_real t_s)
{
    return (uint32_t)PAM_FLOOR(t_s / pam_exp_config.period_s + PAM_R(0.5));
}

/* second-order state-variable filter: filt_p tracks p, filt_rate its rate (semi-implicit) */
static void pam_exp_filter(pam_exp_state_t *st, pam_real p_Pa, int reset)
{
    const pam_real w = pam_exp_config.rate_bandwidth_rad_per_s;
    const pam_real ts = pam_exp_config.period_s;
    if (reset != 0) {
        st->filt_p_Pa = p_Pa;
        st->filt_rate_Pa_per_s = PAM_R(0.0);
        return;
    }
    st->filt_rate_Pa_per_s += ts * (w * w * (p_Pa - st->filt_p_Pa) -
                                    PAM_R(2.0) * w * st->filt_rate_Pa_per_s);
    st->filt_p_Pa += ts * st->filt_rate_Pa_per_s;
}

static void pam_exp_abort(pam_exp_state_t *st, pam_exp_output_t *out, uint32_t reason,
                          pam_real value, pam_real limit)
{
    const pam_exp_step_t *s = &pam_exp_program[st->step];
    if (s->log_every != 0u && st->started != 0u) {
        pam_exp_log_run_end(st, out, PAM_EXP_END_ABORTED);
    }
    pam_exp_log_event(st, out, PAM_EXP_REC_ABORT, reason, value, limit);
    st->result = PAM_EXP_ABORTED;
    st->abort_reason = reason;
    st->control_on = 0u;
}

/* the limits of every sample; returns non-zero when one aborted */
static int pam_exp_limits_ok(pam_exp_state_t *st, const pam_exp_input_t *in,
                             pam_exp_output_t *out)
{
    const pam_exp_config_t *c = &pam_exp_config;
    if (!(in->z_m == in->z_m) || !(in->p_Pa == in->p_Pa) || in->z_m > PAM_REAL_MAX ||
        in->z_m < -PAM_REAL_MAX || in->p_Pa > PAM_REAL_MAX || in->p_Pa < -PAM_REAL_MAX) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_NONFINITE, PAM_R(0.0), PAM_R(0.0));
    } else if (in->p_Pa > c->p_abort_Pa) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_PRESSURE, in->p_Pa, c->p_abort_Pa);
    } else if (in->z_m < c->z_abort_low_m) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_POSITION, in->z_m, c->z_abort_low_m);
    } else if (in->z_m > c->z_abort_high_m) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_POSITION, in->z_m, c->z_abort_high_m);
    } else {
        return 1;
    }
    return 0;
}

/* a condition that must hold for vent_hold_ticks samples in a row */
static int pam_exp_held(pam_exp_state_t *st, int cond)
{
    st->hold_ticks = cond != 0 ? st->hold_ticks + 1u : 0u;
    return st->hold_ticks >= pam_exp_config.hold_ticks;
}

/* creep out of the dead zone, then ramp: returns 1 when the ramp's end is reached */
static int pam_exp_ramp(const pam_params_t *prm, pam_exp_state_t *st, const pam_exp_step_t *s,
                        const pam_exp_input_t *in, pam_exp_output_t *out, uint32_t *flags)
{
    const pam_exp_config_t *c = &pam_exp_config;
    const pam_real dir = s->direction > 0 ? PAM_R(1.0) : PAM_R(-1.0);
    if (st->step_tick == 0u) {
        pam_real lim[3];
        pam_exp_kernel_limits(prm, dir, c->doubt, s->u_V, s->load_kg, lim);
        st->phase = 0u;
        st->u_V = lim[0];
        st->giveup_V = lim[1];
        st->liftoff_Pa = lim[2];
        st->baseline_Pa_per_s = PAM_R(0.0);
        st->z_start_m = in->z_m;
        st->lifted = 0u;
        st->confirm_ticks = 0u;
        if (s->log_every == 0u && st->edge_found[s->direction > 0 ? 0 : 1] != 0u) {
            /* an unlogged ramp (lift, lower) goes straight to the edge the last creep found */
            st->u_V = st->edge_V[s->direction > 0 ? 0 : 1] + dir * s->u_V;
            st->phase = 2u;
        }
    }
    if (st->phase == 0u) { /* at the shifted zero: the filter settles, then the baseline */
        if (st->step_tick >= c->settle_ticks) {
            st->baseline_Pa_per_s += st->filt_rate_Pa_per_s / (pam_real)c->baseline_ticks;
        }
        if (st->step_tick + 1u >= c->settle_ticks + c->baseline_ticks) {
            st->phase = 1u;
        }
        *flags |= PAM_EXP_FLAG_CREEP;
    } else if (st->phase == 1u) { /* creep until the pressure rate departs from the baseline */
        *flags |= PAM_EXP_FLAG_CREEP;
        const int flowing =
            dir * (st->filt_rate_Pa_per_s - st->baseline_Pa_per_s) > c->threshold_Pa_per_s;
        st->confirm_ticks = flowing ? st->confirm_ticks + 1u : 0u;
        if (st->confirm_ticks >= c->confirm_ticks) {
            const uint32_t k = s->direction > 0 ? 0u : 1u;
            st->u_det_V = st->u_V;
            /* the detection lags the flow by the filter's delay 2 / w and the confirmation */
            st->edge_V[k] = st->u_V - dir * c->creep_rate_V_per_s *
                                          (PAM_R(2.0) / c->rate_bandwidth_rad_per_s +
                                           (pam_real)c->confirm_ticks * c->period_s);
            st->edge_found[k] = 1u;
            st->u_V = st->edge_V[k] + dir * s->u_V;
            st->phase = 2u;
            pam_exp_log_event(st, out, PAM_EXP_REC_EDGE, s->direction > 0 ? 1u : 2u,
                              st->u_det_V, st->u_V);
        } else if (dir * (st->u_V - st->giveup_V) >= PAM_R(0.0)) {
            pam_exp_abort(st, out, PAM_EXP_ABORT_NO_FLOW, st->u_V, st->giveup_V);
            return 0;
        } else {
            st->u_V += dir * c->creep_rate_V_per_s * c->period_s;
        }
    }
    if (dir > PAM_R(0.0) && s->load_kg > PAM_R(0.0) && st->lifted == 0u) {
        if (in->z_m > st->z_start_m + c->lift_detect_m) {
            st->lifted = 1u;
        } else if (in->p_Pa > st->liftoff_Pa) {
            pam_exp_abort(st, out, PAM_EXP_ABORT_NO_LIFTOFF, in->p_Pa, st->liftoff_Pa);
            return 0;
        }
    }
    if (st->phase < 2u) {
        return 0;
    }
    return dir > PAM_R(0.0) ? (in->z_m >= s->z_end_m || in->p_Pa >= s->p_end_Pa)
                            : (in->z_m <= s->z_end_m || in->p_Pa <= s->p_end_Pa);
}

/* the closed-loop move of the friction experiment: returns 1 when it is over */
static int pam_exp_move(pam_exp_state_t *st, const pam_exp_step_t *s, const pam_exp_input_t *in,
                        pam_exp_output_t *out, uint32_t *flags)
{
    const pam_exp_config_t *c = &pam_exp_config;
    const uint32_t pre = pam_exp_ticks(s->pre_s);
    pam_meas_t meas;
    unsigned int status;
    if (st->step_tick == 0u) {
        pam_traj_plan(st->z_ref_end_m, s->z_end_m, s->speed_m_per_s, s->accel_m_per_s2,
                      s->jerk_m_per_s3, st->plan);
        st->move_ticks = pre + pam_exp_ticks(st->plan[PAM_PLAN_T_TOTAL] + s->post_s);
    }
    pam_traj_eval(st->plan, (pam_real)st->step_tick * c->period_s - s->pre_s, &st->ref);
    meas.z_m = in->z_m;
    meas.p_Pa = in->p_Pa;
    status = pam_ctrl_step(&st->prm_load, &st->gains, &st->ctrl, &meas, &st->ref, &st->ctrl_out);
    st->u_V = st->ctrl_out.valve_V;
    if ((status & PAM_STATUS_FAULT_MASK) != 0u) {
        *flags |= PAM_EXP_FLAG_FAULT;
        pam_exp_abort(st, out, PAM_EXP_ABORT_CONTROLLER, (pam_real)status, PAM_R(0.0));
        return 0;
    }
    if ((status & (PAM_STATUS_SAFE_STOP | PAM_STATUS_BRAKE_REQUEST)) != 0u) {
        /* the supervision's stop (a persistent sensor fault): this run's data are not the
           rig's, and the program cannot go on without the operator: the safe voltage */
        *flags |= PAM_EXP_FLAG_FAULT;
        pam_exp_abort(st, out, PAM_EXP_ABORT_SUPERVISION, (pam_real)status, in->z_m);
        return 0;
    }
    if ((status & (PAM_STATUS_P_FAULT | PAM_STATUS_Z_FAULT | PAM_STATUS_Z_FROZEN)) != 0u) {
        *flags |= PAM_EXP_FLAG_FAULT; /* a reading the supervision replaced by its prediction */
    }
    if ((status & PAM_STATUS_VALVE_SATURATED) != 0u) {
        *flags |= PAM_EXP_FLAG_SATURATED;
    }
    if ((status & PAM_STATUS_RANGE_RETURN) != 0u) {
        *flags |= PAM_EXP_FLAG_NOT_TRACKING;
    } else if (pam_exp_abs(in->z_m - st->ref.z_m) > c->tracking_abort_m) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_TRACKING, in->z_m - st->ref.z_m, c->tracking_abort_m);
        return 0;
    }
    if (st->step_tick + 1u >= st->move_ticks) {
        st->z_ref_end_m = s->z_end_m;
        return 1;
    }
    return 0;
}

/* the controller of the current parameter file, for this load, handed over where it is */
static void pam_exp_control(const pam_params_t *prm, pam_exp_state_t *st,
                            const pam_exp_step_t *s, const pam_exp_input_t *in,
                            pam_exp_output_t *out)
{
    pam_meas_t meas;
    unsigned int bad;
    unsigned int refused;
    st->prm_load = *prm;
    st->prm_load.load_mass_kg = s->load_kg;
    /* the supervision's model allowances of a first guess: its area, valve, volume and dead
       zone may be 30 % off, and at the hand-over the trolley still rises out of the lift */
    st->prm_load.supervision_hold_band = pam_exp_config.start_hold_band;
    st->prm_load.supervision_flow_uncertainty = pam_exp_config.flow_uncertainty;
    st->prm_load.supervision_pressure_drift_Pa_per_s = pam_exp_config.pressure_drift_Pa_per_s;
    st->prm_load.supervision_jerk_uncertainty_m_per_s3 = pam_exp_config.jerk_uncertainty_m_per_s3;
    bad = pam_gains_compute(&st->prm_load, &st->gains);
    if (bad != 0u) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_GAINS, (pam_real)bad, PAM_R(0.0));
        return;
    }
    meas.z_m = in->z_m;
    meas.p_Pa = in->p_Pa;
    pam_traj_plan(in->z_m, in->z_m, PAM_R(1.0), PAM_R(1.0), PAM_R(1.0), st->plan);
    pam_traj_eval(st->plan, PAM_R(0.0), &st->ref);
    /* the trolley is in the air after the lift (no brake holds it): the start checks that the
       pressure holds the load the operator set, within limits.start_hold_band */
    refused = pam_ctrl_init(&st->prm_load, &st->gains, &meas, &st->ref, 0u, &st->ctrl);
    if (refused != 0u) {
        pam_exp_abort(st, out, PAM_EXP_ABORT_START, (pam_real)refused, in->p_Pa);
        return;
    }
    (void)pam_ctrl_step(&st->prm_load, &st->gains, &st->ctrl, &meas, &st->ref, &st->ctrl_out);
    st->u_V = st->ctrl_out.valve_V;
    st->z_ref_end_m = in->z_m;
    st->control_on = 1u;
}

/* one step's action in this sample; returns 1 when the step is complete */
static int pam_exp_act(const pam_params_t *prm, pam_exp_state_t *st, const pam_exp_input_t *in,
                       pam_exp_output_t *out, uint32_t *flags)
{
    const pam_exp_config_t *c = &pam_exp_config;
    const pam_exp_step_t *s = &pam_exp_program[st->step];
    const int first = st->step_tick == 0u;
    switch (s->op) {
    case PAM_EXP_OP_OPERATOR:
        st->u_V = prm->valve_voltage_min_V; /* vented while the operator works */
        if (first) {
            pam_exp_log_event(st, out, PAM_EXP_REC_OPERATOR, s->ask, s->load_kg, PAM_R(0.0));
        }
        out->ask = s->ask;
        out->ask_value = s->load_kg;
        st->result = PAM_EXP_WAITING;
        if (in->operator_answer > 0) {
            pam_exp_log_event(st, out, PAM_EXP_REC_OPERATOR_ACK, s->ask, s->load_kg, PAM_R(1.0));
            out->ask = PAM_EXP_ASK_NONE;
            st->result = PAM_EXP_RUNNING;
            return 1;
        }
        if (in->operator_answer < 0) {
            pam_exp_abort(st, out, PAM_EXP_ABORT_OPERATOR, PAM_R(0.0), PAM_R(0.0));
        } else if (c->operator_timeout_ticks != 0u && st->step_tick >= c->operator_timeout_ticks) {
            pam_exp_abort(st, out, PAM_EXP_ABORT_OPERATOR_TIMEOUT, (pam_real)st->step_tick,
                          (pam_real)c->operator_timeout_ticks);
        }
        return 0;
    case PAM_EXP_OP_VENT:
        st->u_V = prm->valve_voltage_min_V;
        return pam_exp_held(st, in->p_Pa <= s->p_end_Pa &&
                                    pam_exp_abs(st->filt_rate_Pa_per_s) < c->threshold_Pa_per_s);
    case PAM_EXP_OP_CHARGE:
        st->u_V = prm->valve_voltage_max_V;
        return pam_exp_held(st, in->p_Pa >= s->p_end_Pa ||
                                    (in->p_Pa > PAM_R(0.8) * c->ps_Pa &&
                                     pam_exp_abs(st->filt_rate_Pa_per_s) < c->threshold_Pa_per_s));
    case PAM_EXP_OP_SETTLE:
        st->u_V = prm->valve_safe_voltage_V;
        return st->step_tick + 1u >= s->min_ticks;
    case PAM_EXP_OP_RUN:
        st->u_V = s->u_V;
        return st->step_tick + 1u >= s->min_ticks &&
               (s->direction > 0 ? in->p_Pa >= s->p_end_Pa : in->p_Pa <= s->p_end_Pa);
    case PAM_EXP_OP_RAMP:
        return pam_exp_ramp(prm, st, s, in, out, flags);
    case PAM_EXP_OP_CONTROL:
        pam_exp_control(prm, st, s, in, out);
        return 1;
    case PAM_EXP_OP_MOVE:
        return pam_exp_move(st, s, in, out, flags);
    case PAM_EXP_OP_RELEASE:
        st->control_on = 0u;
        st->u_V = prm->valve_safe_voltage_V;
        return 1;
    default: /* PAM_EXP_OP_END */
        st->u_V = prm->valve_voltage_min_V;
        if (first) {
            pam_exp_log_event(st, out, PAM_EXP_REC_END, 0u, (pam_real)st->tick, PAM_R(0.0));
        }
        st->result = PAM_EXP_DONE;
        return 0;
    }
}

uint32_t pam_exp_step(const pam_params_t *prm, pam_exp_state_t *st, const pam_exp_input_t *in,
                      pam_exp_output_t *out)
{
    const pam_exp_step_t *s;
    uint32_t flags = 0u;
    int done;
    out->n_log = 0u;
    out->ask = PAM_EXP_ASK_NONE;
    out->ask_value = PAM_R(0.0);
    if (st->tick == 0u) {
        pam_exp_log_session(st, out);
        pam_exp_filter(st, in->p_Pa, 1);
        if (st->result == PAM_EXP_ABORTED) { /* pam_exp_init refused the parameters */
            pam_exp_log_event(st, out, PAM_EXP_REC_ABORT, st->abort_reason, PAM_R(0.0),
                              PAM_R(0.0));
        }
    }
    if (st->result == PAM_EXP_ABORTED || st->result == PAM_EXP_DONE) {
        out->valve_V = st->result == PAM_EXP_DONE ? prm->valve_voltage_min_V
                                                   : prm->valve_safe_voltage_V;
        out->result = st->result;
        out->abort_reason = st->abort_reason;
        st->tick += 1u;
        return st->result;
    }
    s = &pam_exp_program[st->step];
    if (st->step_tick == 0u && (s->op == PAM_EXP_OP_RAMP || s->op == PAM_EXP_OP_VENT ||
                                s->op == PAM_EXP_OP_CHARGE)) {
        pam_exp_filter(st, in->p_Pa, 1);
        st->hold_ticks = 0u;
    } else {
        pam_exp_filter(st, in->p_Pa, 0);
    }
    if (pam_exp_limits_ok(st, in, out) == 0) {
        done = 0;
    } else {
        if (st->step_tick == 0u && s->log_every != 0u) {
            st->n_samples = 0u;
            st->started = 1u;
            pam_exp_log_run_begin(st, out, s);
        }
        done = pam_exp_act(prm, st, in, out, &flags);
        if (st->result != PAM_EXP_ABORTED && s->log_every != 0u &&
            st->step_tick % s->log_every == 0u) {
            pam_exp_log_sample(st, out, in, flags);
        }
        if (st->result != PAM_EXP_ABORTED && done == 0 && s->max_ticks != 0u &&
            st->step_tick + 1u >= s->max_ticks) {
            if (s->op == PAM_EXP_OP_RUN) {
                done = 2; /* a run's scheduled duration: not a failure */
            } else {
                pam_exp_abort(st, out, PAM_EXP_ABORT_TIMEOUT, (pam_real)st->step_tick,
                              (pam_real)s->max_ticks);
            }
        }
    }
    if (st->result == PAM_EXP_ABORTED) {
        out->valve_V = prm->valve_safe_voltage_V;
    } else {
        out->valve_V = st->u_V;
        if (done != 0) {
            if (s->log_every != 0u) {
                pam_exp_log_run_end(st, out, done == 2 ? PAM_EXP_END_TIME : PAM_EXP_END_CONDITION);
                st->started = 0u;
            }
            st->step += 1u;
            st->step_tick = 0u;
            st->hold_ticks = 0u;
        } else {
            st->step_tick += 1u;
        }
    }
    st->tick += 1u;
    out->result = st->result;
    out->abort_reason = st->abort_reason;
    return st->result;
}

const char *pam_exp_ask_text(uint32_t ask)
{
    switch (ask) {
    case PAM_EXP_ASK_CONNECT_VESSEL:
        return "connect the vessel to the valve's working port (muscle disconnected)";
    case PAM_EXP_ASK_CONNECT_MUSCLE:
        return "disconnect the vessel and reconnect the muscle";
    case PAM_EXP_ASK_CLAMP:
        return "clamp the trolley at the position given (m), muscle vented";
    case PAM_EXP_ASK_UNCLAMP:
        return "lower the trolley onto its bottom stop and remove the clamp";
    case PAM_EXP_ASK_SET_LOAD:
        return "set the moving mass to the value given (kg), trolley on its bottom stop";
    default:
        return "";
    }
}

const char *pam_exp_abort_text(uint32_t reason)
{
    switch (reason) {
    case PAM_EXP_ABORT_NONE:
        return "none";
    case PAM_EXP_ABORT_NONFINITE:
        return "a measurement is not finite";
    case PAM_EXP_ABORT_PRESSURE:
        return "the pressure exceeds the abort limit";
    case PAM_EXP_ABORT_POSITION:
        return "the position left the abort range";
    case PAM_EXP_ABORT_TIMEOUT:
        return "a step did not reach its end within its time-out";
    case PAM_EXP_ABORT_NO_FLOW:
        return "the valve did not flow up to the creep's give-up voltage";
    case PAM_EXP_ABORT_NO_LIFTOFF:
        return "the trolley did not lift off at the expected pressure (load heavier, blocked?)";
    case PAM_EXP_ABORT_TRACKING:
        return "the tracking error of a move exceeds the abort limit";
    case PAM_EXP_ABORT_CONTROLLER:
        return "the controller reported a fault";
    case PAM_EXP_ABORT_GAINS:
        return "the controller's gains for the load are not usable";
    case PAM_EXP_ABORT_OPERATOR:
        return "the operator aborted";
    case PAM_EXP_ABORT_OPERATOR_TIMEOUT:
        return "an operator step was not acknowledged in time";
    case PAM_EXP_ABORT_PARAMS:
        return "the parameters differ from those the experiments were generated from";
    case PAM_EXP_ABORT_START:
        return "the controller refused to start: a reading outside validity, or a pressure that "
               "does not hold the load set (value: the PAM_START_* bits)";
    case PAM_EXP_ABORT_SUPERVISION:
        return "the controller's sensor supervision stopped the move: a persistent sensor fault "
               "(value: the status bits)";
    default:
        return "unknown";
    }
}
