/*
 * pamfmu_controller.c: the generated controller (pam_ctrl_step) as an FMU model.
 *
 * Hand-written (pamgen.sim.fmu), C99; it only sequences generated functions.  Sampling: the
 * controller samples at t_j = t_start + j Ts (Ts = controller.sample_period_s, a fixed
 * parameter).  fmi2DoStep(t, h) runs every sample whose instant lies in [t, t + h), with the
 * inputs as set before the call (held over the step); the outputs are those of the last
 * sample.  h = n Ts runs n samples; a step shorter than Ts, or one that is not a multiple of
 * it, runs the samples that fall into it (possibly none: the outputs hold) — a sampled
 * controller, whose result does not depend on the master's step as long as the master's
 * communication points include the sample instants.
 *
 * The first sample initialises the controller (pam_ctrl_init) from its measurement and
 * reference, as the fixed-rate loop does; with use_startup the samples run the start-up
 * sequence (pam_startup_step: its valve command, the brake output, startup.status and .phase)
 * until it hands over, and the controller from that sample on.  With use_planner the reference is the generated
 * planner's: it starts at rest at the first measured position (clipped into the operating
 * range) and re-plans from the reference's present state (pam_traj_replan) whenever
 * z_target_m or a planner limit changes.  Changed tunable parameters recompute the gains
 * (pam_gains_compute) before the next sample.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pam_controller.h"
#include "pam_gains.h"
#include "pam_startup.h"
#include "pam_traj.h"
#include "pamfmu.h"

/* the inputs and outputs are the generated structs, whose members are all pam_real */
typedef char pamfmu_out_layout[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];
typedef char pamfmu_prm_layout[(sizeof(pam_params_t) == PAM_N_PARAMS * sizeof(pam_real)) ? 1 : -1];

struct pamfmu_data {
    /* FMU variables (pamfmu_layout.h) */
    pam_params_t prm;
    pam_real planner[3]; /* v_max [m/s], a_max [m/s^2], j_max [m/s^3] */
    pam_meas_t meas;
    pam_ref_t ref_in;
    pam_real target[1];
    pam_output_t out;
    pam_ref_t ref_used;
    int status[1];
    int ref_limited[1];
    int start[2];      /* pam_ctrl_init's result, the last pam_ctrl_ack's */
    int ack[2];        /* ack (0 -> non-zero: acknowledge), braked */
    int use_planner[1];
    pam_startup_config_t startup_cfg;
    int use_startup[1];
    int startup_int[2]; /* startup.status, startup.phase */
    int brake[1];
    /* internal */
    pam_startup_state_t startup;
    int handed_over; /* the start-up has handed over (or is not used) */
    pam_gains_t gains;
    pam_state_t state;
    pam_real plan[PAM_N_PLAN];
    pam_real plan_target;
    pam_real plan_limits[3];
    double t_start; /* instant of sample 0 [s] */
    double time;    /* the communication point the FMU is at [s] */
    long long next; /* index of the next sample */
    long long plan_start; /* sample at which the plan starts */
    int started;
    int ack_prev; /* the ack input at the previous sample */
    int gains_dirty;
};

PAMFMU_DEFINE_TABLES

/* a sample instant this close to a communication point counts as on it [fraction of Ts] */
#define PAMFMU_TIME_TOL 1e-6

static void startup_reset(pamfmu_data_t *d)
{
    pam_startup_init(&d->prm, &d->startup);
    d->handed_over = 0;
    d->startup_int[0] = 0;
    d->startup_int[1] = PAM_STARTUP_PHASE_START;
    d->brake[0] = d->use_startup[0] && d->startup_cfg.brake_fitted > PAM_R(0.5);
}

void pamfmu_model_defaults(pamfmu_data_t *d)
{
    d->out.valve_V = d->prm.valve_safe_voltage_V;
    d->gains_dirty = 1;
    d->started = 0;
    d->ack_prev = 0;
    d->next = 0;
    startup_reset(d);
}

void pamfmu_model_changed(pamfmu_data_t *d, int kind)
{
    if (kind == PAMFMU_TUNABLE || kind == PAMFMU_FIXED) {
        d->gains_dirty = 1;
    }
}

void pamfmu_model_outputs(pamfmu_data_t *d) { (void)d; }

/* every member of pam_gains_t (the gains and any constants derived from them) is pam_real */
typedef char pamfmu_gains_layout[(sizeof(pam_gains_t) % sizeof(pam_real) == 0) ? 1 : -1];
#define PAMFMU_N_GAIN_REALS (sizeof(pam_gains_t) / sizeof(pam_real))

static int gains_ok(const pam_gains_t *g)
{
    pam_real flat[PAMFMU_N_GAIN_REALS];
    int i;
    memcpy(flat, g, sizeof flat);
    for (i = 0; i < (int)PAMFMU_N_GAIN_REALS; ++i) {
        if (!isfinite(flat[i])) {
            return 0;
        }
    }
    return 1;
}

static int update_gains(pamfmu_data_t *d, char msg[PAMFMU_MSG_LEN])
{
    if (!d->gains_dirty) {
        return 0;
    }
    pam_gains_compute(&d->prm, &d->gains);
    if (!gains_ok(&d->gains)) {
        snprintf(msg, PAMFMU_MSG_LEN,
                 "the parameters give non-finite controller gains (check the poles, the mass, "
                 "the force-loop gain and the sample period)");
        return 1;
    }
    d->gains_dirty = 0;
    return 0;
}

int pamfmu_model_start(pamfmu_data_t *d, double t0, char msg[PAMFMU_MSG_LEN])
{
    const double Ts = (double)d->prm.controller_sample_period_s;
    if (!(isfinite(Ts) && Ts > 0.0)) {
        snprintf(msg, PAMFMU_MSG_LEN, "controller.sample_period_s must be finite and > 0");
        return 1;
    }
    d->gains_dirty = 1;
    if (update_gains(d, msg) != 0) {
        return 1;
    }
    d->t_start = t0;
    d->time = t0;
    d->next = 0;
    d->started = 0;
    startup_reset(d);
    return 0;
}

static pam_real clip(pam_real x, pam_real lo, pam_real hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static int limits_changed(const pamfmu_data_t *d)
{
    int i;
    for (i = 0; i < 3; ++i) {
        if (d->planner[i] != d->plan_limits[i]) {
            return 1;
        }
    }
    return 0;
}

static void replan(pamfmu_data_t *d, const pam_ref_t *now)
{
    int i;
    pam_traj_replan(now, d->target[0], d->planner[0], d->planner[1], d->planner[2], d->plan);
    d->plan_target = d->target[0];
    for (i = 0; i < 3; ++i) {
        d->plan_limits[i] = d->planner[i];
    }
    d->plan_start = d->next;
}

static pam_real plan_time(const pamfmu_data_t *d)
{
    return (pam_real)((double)(d->next - d->plan_start) * (double)d->prm.controller_sample_period_s);
}

static void reference(pamfmu_data_t *d, pam_ref_t *r)
{
    if (!d->use_planner[0]) {
        *r = d->ref_in;
        return;
    }
    if (!d->started) {
        pam_ref_t now;
        const pam_real z = isfinite(d->meas.z_m) ? d->meas.z_m : d->target[0];
        now.z_m = clip(z, d->prm.controller_z_min_m, d->prm.controller_z_max_m);
        now.zdot_m_per_s = PAM_R(0.0);
        now.zddot_m_per_s2 = PAM_R(0.0);
        now.zdddot_m_per_s3 = PAM_R(0.0);
        replan(d, &now);
    } else if (d->target[0] != d->plan_target || limits_changed(d)) {
        pam_ref_t now;
        pam_traj_eval(d->plan, plan_time(d), &now);
        replan(d, &now);
    }
    pam_traj_eval(d->plan, plan_time(d), r);
}

/* one sample of the start-up sequence; 1 once it has handed over (the controller's state set) */
static int startup_sample(pamfmu_data_t *d)
{
    pam_startup_output_t so;
    const unsigned int su = pam_startup_step(&d->prm, &d->gains, &d->startup_cfg, &d->startup,
                                             &d->meas, &d->state, &so);
    d->startup_int[0] = (int)su;
    d->startup_int[1] = (int)so.phase;
    d->brake[0] = so.brake > PAM_R(0.5);
    if ((su & PAM_STARTUP_DONE) == 0u) {
        memset(&d->out, 0, sizeof d->out);
        d->out.valve_V = so.valve_V;
        d->ref_used.z_m = so.z_hold_m;
        d->ref_used.zdot_m_per_s = PAM_R(0.0);
        d->ref_used.zddot_m_per_s2 = PAM_R(0.0);
        d->ref_used.zdddot_m_per_s3 = PAM_R(0.0);
        d->status[0] = 0;
        d->ref_limited[0] = 0;
        return 0;
    }
    d->handed_over = 1;
    d->started = 1; /* pam_startup_step has initialised the controller */
    d->brake[0] = 0;
    if (d->use_planner[0]) { /* the planner starts at rest at the hand-over position */
        pam_ref_t now;
        now.z_m = so.z_hold_m;
        now.zdot_m_per_s = PAM_R(0.0);
        now.zddot_m_per_s2 = PAM_R(0.0);
        now.zdddot_m_per_s3 = PAM_R(0.0);
        replan(d, &now);
    }
    return 1;
}

static void sample(pamfmu_data_t *d)
{
    pam_ref_t r;
    unsigned int status;
    if (d->use_startup[0] && !d->handed_over && !startup_sample(d)) {
        ++d->next;
        return;
    }
    reference(d, &r);
    if (!d->started) {
        d->start[0] = (int)pam_ctrl_init(&d->prm, &d->gains, &d->meas, &r,
                                         d->ack[1] != 0 ? 1u : 0u, &d->state);
        d->start[1] = 0;
        d->ack_prev = d->ack[0];
        d->started = 1;
    } else if (d->ack[0] != 0 && d->ack_prev == 0) {
        d->start[1] = (int)pam_ctrl_ack(&d->prm, &d->gains, &d->state, &d->meas, &r,
                                        d->ack[1] != 0 ? 1u : 0u);
    }
    d->ack_prev = d->ack[0];
    {
        /* the governor's state after the step is the reference the law followed; its jerk is
         * the change of its acceleration over the sample */
        const pam_real a_before = d->state.zddot_gov_m_per_s2;
        status = pam_ctrl_step(&d->prm, &d->gains, &d->state, &d->meas, &r, &d->out);
        d->ref_limited[0] = (status & PAM_STATUS_REF_LIMITED) != 0u;
        if (d->ref_limited[0]) {
            d->ref_used.z_m = d->state.z_gov_m;
            d->ref_used.zdot_m_per_s = d->state.zdot_gov_m_per_s;
            d->ref_used.zddot_m_per_s2 = d->state.zddot_gov_m_per_s2;
            d->ref_used.zdddot_m_per_s3 =
                (d->state.zddot_gov_m_per_s2 - a_before) / d->prm.controller_sample_period_s;
        } else {
            d->ref_used = r;
        }
    }
    d->status[0] = (int)status;
    /* the one brake output: the controller's request once it runs (a safe stop at rest, a
     * refused start) */
    d->brake[0] = (status & PAM_STATUS_BRAKE_REQUEST) != 0u;
    ++d->next;
}

int pamfmu_model_step(pamfmu_data_t *d, double t, double h, char msg[PAMFMU_MSG_LEN])
{
    const double Ts = (double)d->prm.controller_sample_period_s;
    const double tol = PAMFMU_TIME_TOL * Ts;
    const double end = t + h;
    if (!(isfinite(t) && isfinite(h) && h >= 0.0)) {
        snprintf(msg, PAMFMU_MSG_LEN, "fmi2DoStep: t and h must be finite, h >= 0");
        return 1;
    }
    if (fabs(t - d->time) > tol) {
        snprintf(msg, PAMFMU_MSG_LEN,
                 "fmi2DoStep at t = %.17g s, but the FMU is at %.17g s (steps must follow "
                 "each other)", t, d->time);
        return 1;
    }
    if (update_gains(d, msg) != 0) {
        return 1;
    }
    while (d->t_start + (double)d->next * Ts < end - tol) {
        sample(d);
    }
    d->time = end;
    return 0;
}
