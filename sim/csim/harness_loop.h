/*
 * harness_loop.h: the one closed loop of pamgen's simulations, the generated controller and
 * planner against a plant, sample by sample (harness.h).  Included by each plant's file after
 * it defined the plant (harness.h: pam_hn_plant_t, PAM_HN_N_OWN, pam_hn_read, pam_hn_truth,
 * pam_hn_advance, pam_hn_rhs_count): one source, compiled with the plant it runs.
 * Hand-written harness (not generated): it sequences generated functions and the plant's.
 *
 * Per sample k (t = k Ts):
 *   1. the plant's sensors (its quantisation and effects, the sample's pressure noise);
 *   2. the injections: encoder frozen (the previous reading) or offset; pressure times the
 *      gain, frozen (the previous reading), overridden; the readings the controller sees are
 *      the ones recorded (z_meas_m, p_meas_Pa);
 *   3. the reference: the caller's row, or the planner (re-planned at each re-target);
 *   4. outer loop off: the position the controller sees is the reference's;
 *   5. pam_ctrl_init at k = 0; a poisoned state is overwritten with NaN; pam_ctrl_step;
 *      with cfg->startup, pam_startup_step instead until it hands over (its brake output to
 *      the plant), then the controller with the planner's move from the hand-over position;
 *      a start-up fault ends the run;
 *   6. the command enters the valve's delay line; the plant receives the delayed command plus
 *      the injected one;
 *   7. the record row (truth at the sample instant), the plant advanced over Ts with the
 *      sample's mass, its right-hand-side count recorded; a plant error ends the run.
 */
#ifndef PAM_HARNESS_LOOP_H
#define PAM_HARNESS_LOOP_H

#ifndef PAM_HN_N_OWN
#error "define the plant (harness.h) before including harness_loop.h"
#endif
#ifndef PAM_HN_HAS_BRAKE
#error "define PAM_HN_HAS_BRAKE and pam_hn_set_brake (harness.h) before harness_loop.h"
#endif

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "harness.h"
#include "pam_traj.h"

/* pam_output_t holds only pam_real members: valve_V then the diagnostics */
typedef char pam_hn_out_check[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];
typedef char pam_hn_state_check[(sizeof(pam_state_t) == PAM_N_STATE * sizeof(pam_real)) ? 1 : -1];

/* Readings the controller sees: the sensors' with the sample's injections (harness.h). */
static void pam_hn_inject(const pam_hn_inputs_t *in, int k, double *z_m, double *p_Pa,
                          const double prev[2])
{
    if (k > 0 && in->z_freeze != NULL && in->z_freeze[k] != 0.0) {
        *z_m = prev[0];
    } else if (in->z_offset_m != NULL) {
        *z_m += in->z_offset_m[k];
    }
    if (in->p_gain != NULL) {
        *p_Pa *= in->p_gain[k];
    }
    if (k > 0 && in->p_freeze != NULL && in->p_freeze[k] != 0.0) {
        *p_Pa = prev[1];
    }
    if (in->p_override_Pa != NULL && !isnan(in->p_override_Pa[k])) {
        *p_Pa = in->p_override_Pa[k];
    }
}

/* the planner and where it stands: the plan, its start time, the next re-target */
typedef struct {
    pam_real plan[PAM_N_PLAN];
    double t_plan;  /* start time of the current plan */
    double t_next;  /* time of the next re-target (inf: none left) */
    int next_rt;
} pam_hn_planner_t;

static double pam_hn_next_retarget(const pam_hn_config_t *cfg, int i)
{
    const int n = cfg->n_retarget < PAM_HN_MAX_RETARGET ? cfg->n_retarget : PAM_HN_MAX_RETARGET;
    return i < n ? cfg->retarget_t_s[i] - 1e-9 : (double)INFINITY;
}

/* The reference of sample k at t: the caller's row (ref), or the planner's. */
static void pam_hn_reference(const pam_hn_config_t *cfg, const double *ref, pam_hn_planner_t *pl,
                             int k, double t, pam_ref_t *r)
{
    if (ref != NULL) {
        const double *rk = ref + (long)k * PAM_N_REF;
        r->z_m = (pam_real)rk[0];
        r->zdot_m_per_s = (pam_real)rk[1];
        r->zddot_m_per_s2 = (pam_real)rk[2];
        r->zdddot_m_per_s3 = (pam_real)rk[3];
        return;
    }
    if (t >= pl->t_next) {
        /* re-plan from the reference's state now to the new target */
        pam_traj_eval(pl->plan, (pam_real)(t - pl->t_plan), r);
        pam_traj_replan(r, (pam_real)cfg->retarget_z_m[pl->next_rt], (pam_real)cfg->v_max,
                        (pam_real)cfg->a_max, (pam_real)cfg->j_max, pl->plan);
        pl->t_plan = t;
        pl->t_next = pam_hn_next_retarget(cfg, ++pl->next_rt);
    }
    pam_traj_eval(pl->plan, (pam_real)(t - pl->t_plan), r);
}

/* The signals of the row and, for a wider record (ncol), the plant's own columns and the
 * command the plant receives, and the controller's state. */
static void pam_hn_record(const pam_hn_plant_t *plant, int ncol, const pam_ref_t *r,
                          const pam_output_t *out, const pam_state_t *st, unsigned int status,
                          double u_plant, double *row)
{
    const int tail = PAM_HN_NBASE + PAM_HN_N_OWN;
    double x4[4];
    pam_real flat[1 + PAM_N_DIAG];
    int i;
    pam_hn_truth(plant, x4, ncol > PAM_HN_NBASE ? row + PAM_HN_NBASE : NULL);
    row[PAM_HN_Z] = x4[1];
    row[PAM_HN_ZDOT] = x4[2];
    row[PAM_HN_P] = x4[0];
    row[PAM_HN_USPOOL] = x4[3];
    row[PAM_HN_ZD] = (double)r->z_m;
    row[PAM_HN_ZD1] = (double)r->zdot_m_per_s;
    row[PAM_HN_ZD2] = (double)r->zddot_m_per_s2;
    row[PAM_HN_ZD3] = (double)r->zdddot_m_per_s3;
    row[PAM_HN_U] = (double)out->valve_V;
    row[PAM_HN_STATUS] = (double)status;
    memcpy(flat, out, sizeof flat);
    for (i = 0; i < PAM_N_DIAG; ++i) row[PAM_HN_DIAG0 + i] = (double)flat[1 + i];
    if (ncol > PAM_HN_NBASE) {
        row[tail + PAM_HN_APPLIED] = u_plant;
    }
    if (ncol > tail + PAM_HN_NTAIL) {
        pam_real sflat[PAM_N_STATE];
        memcpy(sflat, st, sizeof sflat);
        for (i = 0; i < PAM_N_STATE; ++i) row[tail + PAM_HN_NTAIL + i] = (double)sflat[i];
    }
}

/* the start-up of a run (cfg->startup): its settings, state and last commands */
typedef struct {
    pam_startup_config_t cfg;
    pam_startup_state_t st;
    pam_startup_output_t out;
    int done; /* handed over (or no start-up) */
} pam_hn_startup_t;

static void pam_hn_startup_init(const pam_params_t *ctrl, const pam_hn_config_t *cfg,
                                pam_hn_startup_t *su)
{
    pam_real flat[PAM_N_STARTUP_CONFIG];
    int i;
    for (i = 0; i < PAM_N_STARTUP_CONFIG; ++i) flat[i] = (pam_real)cfg->startup_cfg[i];
    memcpy(&su->cfg, flat, sizeof su->cfg);
    pam_startup_init(ctrl, &su->st);
    memset(&su->out, 0, sizeof su->out);
    su->done = !cfg->startup;
}

/* One start-up sample: its command in *out (the diagnostics zero), its brake in *braked; at
 * the hand-over the controller's state is set and the move planned from where it handed over,
 * starting cfg->t_move_s later. */
static void pam_hn_startup_step(const pam_params_t *ctrl, const pam_gains_t *g,
                                const pam_hn_config_t *cfg, pam_hn_startup_t *su,
                                pam_hn_planner_t *pl, const pam_meas_t *y, int k, double t,
                                pam_state_t *st, pam_output_t *out, int *braked,
                                pam_hn_result_t *res)
{
    const unsigned int status = pam_startup_step(ctrl, g, &su->cfg, &su->st, y, st, &su->out);
    res->startup_status = (int)status;
    memset(out, 0, sizeof *out);
    out->valve_V = su->out.valve_V;
    *braked = cfg->brake && su->out.brake > (pam_real)0.5;
    if ((status & PAM_STARTUP_DONE) != 0u) {
        su->done = 1;
        *braked = 0;
        res->handover_k = k;
        res->z_hold_m = (double)su->out.z_hold_m;
        pam_traj_plan(su->out.z_hold_m, (pam_real)cfg->z1_m, (pam_real)cfg->v_max,
                      (pam_real)cfg->a_max, (pam_real)cfg->j_max, pl->plan);
        pl->t_plan = t + cfg->t_move_s;
    }
}

/*
 * Run the closed loop (harness.h) against plant.  gains: PAM_N_GAINS values (NULL: the
 * generated ones).  Returns the number of samples recorded (cfg->n_steps, or fewer when the
 * plant failed: res->plant_status), -1 for a record width of no layout.
 */
static int pam_hn_run(const pam_params_t *ctrl, const pam_real *gains, pam_hn_plant_t *plant,
                      const pam_hn_config_t *cfg, const pam_hn_inputs_t *in, double *rec,
                      pam_hn_result_t *res)
{
    /* the settings in locals: the compiler cannot know that rec aliases nothing of cfg */
    const double Ts = cfg->sample_period_s, u_init = cfg->u_init_V;
    const double m0 = cfg->mass_kg, m1 = cfg->mass_after_kg, t_m1 = cfg->mass_step_t_s;
    const int n = cfg->n_steps, ncol = cfg->n_columns, control_on = cfg->control_on;
    const int tail = PAM_HN_NBASE + PAM_HN_N_OWN;
    const int delay = cfg->delay_samples < 0 ? 0
                      : (cfg->delay_samples > PAM_HN_MAX_DELAY ? PAM_HN_MAX_DELAY
                                                               : cfg->delay_samples);
    const int injecting = in->z_offset_m != NULL || in->z_freeze != NULL || in->p_gain != NULL
                          || in->p_freeze != NULL || in->p_override_Pa != NULL;
    const double *noise = in->p_noise_Pa, *poison = in->poison_state, *u_inj = in->u_inject_V;
    const double *mass_in = in->mass_kg, *ref = in->ref;
    double ubuf[PAM_HN_MAX_DELAY + 1], prev[2] = {0.0, 0.0};
    pam_hn_planner_t planner;
    pam_hn_startup_t su;
    pam_state_t st;
    pam_gains_t g;
    /* the controller's parameters; with the outer loop off the pressure supervision's model of
     * the loop does not hold (the encoder reads the set point): its residual gets an unbounded
     * allowance, so an off run shows the inner loop alone (model.supervision) */
    pam_params_t cprm = *ctrl;
    int k, i, braked = cfg->brake;

    res->n_faults = 0;
    res->plant_status = 0;
    res->handover_k = cfg->startup ? -1 : 0;
    res->startup_status = 0;
    res->z_hold_m = cfg->startup ? (double)NAN : cfg->z0_m;
    if (ncol != PAM_HN_NBASE && ncol != tail + PAM_HN_NTAIL
        && ncol != tail + PAM_HN_NTAIL + PAM_N_STATE) {
        return -1;
    }
    if (cfg->brake && (!PAM_HN_HAS_BRAKE || !cfg->startup)) {
        return -1; /* a brake needs a plant that has one, and the start-up to release it */
    }
    if (!control_on) {
        cprm.supervision_pressure_drift_Pa_per_s = (pam_real)1e9;
    }
    pam_hn_startup_init(&cprm, cfg, &su);
    pam_hn_gains(&cprm, gains, control_on, &g);
    for (i = 0; i <= PAM_HN_MAX_DELAY; ++i) ubuf[i] = u_init;
    planner.t_plan = cfg->t_move_s;
    planner.next_rt = 0;
    planner.t_next = pam_hn_next_retarget(cfg, 0);
    if (ref == NULL) {
        pam_traj_plan((pam_real)cfg->z0_m, (pam_real)cfg->z1_m, (pam_real)cfg->v_max,
                      (pam_real)cfg->a_max, (pam_real)cfg->j_max, planner.plan);
    }
    for (k = 0; k < n; ++k) {
        double *row = rec + (long)k * ncol;
        const double t = (double)k * Ts;
        double zm, pm, u, mass;
        pam_meas_t y;
        pam_ref_t r;
        pam_output_t out;
        unsigned int status;
        int rc;
        pam_hn_read(plant, noise != NULL ? noise[k] : 0.0, &zm, &pm);
        if (injecting) {
            pam_hn_inject(in, k, &zm, &pm, prev);
            prev[0] = zm;
            prev[1] = pm;
        }
        row[PAM_HN_T] = t;
        row[PAM_HN_ZMEAS] = zm;
        row[PAM_HN_PMEAS] = pm;
        status = 0u;
        if (!su.done) { /* the start-up: its reference is the position it goes to */
            y.z_m = (pam_real)zm;
            y.p_Pa = (pam_real)pm;
            pam_hn_startup_step(&cprm, &g, cfg, &su, &planner, &y, k, t, &st, &out, &braked,
                                res);
            memset(&r, 0, sizeof r);
            r.z_m = su.out.z_hold_m;
        }
        if (su.done) {
            pam_hn_reference(cfg, ref, &planner, k, t, &r);
            y.z_m = control_on ? (pam_real)zm : r.z_m; /* off: the model at the set point */
            y.p_Pa = (pam_real)pm;
            if (k == 0 && !cfg->startup) { /* unbraked: a refused start shows in the status */
                (void)pam_ctrl_init(&cprm, &g, &y, &r, 0u, &st);
            }
            if (poison != NULL && poison[k] != 0.0) {
                pam_real flat[PAM_N_STATE];
                for (i = 0; i < PAM_N_STATE; ++i) flat[i] = (pam_real)NAN;
                memcpy(&st, flat, sizeof st);
            }
            status = pam_ctrl_step(&cprm, &g, &st, &y, &r, &out);
            /* the one brake output: after the hand-over the controller's BRAKE_REQUEST
             * (a safe stop at rest, a refused start) engages a fitted brake */
            braked = cfg->brake && (status & PAM_STATUS_BRAKE_REQUEST) != 0u;
        }
        if (status & PAM_STATUS_FAULT_MASK) {
            ++res->n_faults;
        }
        u = (double)out.valve_V;
        if (delay > 0) { /* the valve's delay line: ubuf[d] is the command of d samples ago */
            if (k == 0 && isnan(u_init)) {
                for (i = 0; i <= delay; ++i) ubuf[i] = u; /* before the first: the first */
            }
            for (i = delay; i > 0; --i) ubuf[i] = ubuf[i - 1];
            ubuf[0] = u;
            u = ubuf[delay];
        }
        if (u_inj != NULL) {
            u += u_inj[k];
        }
        pam_hn_record(plant, ncol, &r, &out, &st, status, u, row);
        mass = (t_m1 >= 0.0 && t + 0.5 * Ts >= t_m1 - 1e-9) ? m1 : m0;
        pam_hn_set_brake(plant, braked);
        rc = pam_hn_advance(plant, u, mass_in != NULL ? mass_in[k] : mass, Ts);
        if (ncol > PAM_HN_NBASE) {
            row[tail + PAM_HN_NRHS] = pam_hn_rhs_count(plant);
        }
        if (rc != 0) {
            res->plant_status = rc;
            return k + 1;
        }
        if (((unsigned int)res->startup_status & PAM_STARTUP_FAULT_MASK) != 0u
            || (cfg->startup && su.done && cfg->stop_after_s > 0.0
                && (double)(k - res->handover_k) * Ts >= cfg->stop_after_s - 0.5 * Ts)) {
            return k + 1; /* the start-up stopped, or the run after its hand-over is complete */
        }
    }
    return n;
}

#endif /* PAM_HARNESS_LOOP_H */
