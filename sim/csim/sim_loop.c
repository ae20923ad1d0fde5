/*
 * sim_loop.c: closed-loop simulation of the rig in one C loop (pamgen simulate).
 *
 * The generated controller (pam_ctrl_step) and planner (pam_traj_eval) run at the control
 * rate; the truth plant (eq. 15 plus valve-spool lag) is integrated over each sample with the
 * command held, either adaptively (cfg->integrator == 1: the generated Dormand-Prince 5(4)
 * step pam_truth_dp54_step under the step-size control of pam_sim_advance, the same algorithm
 * as pamgen.model.truth.integrator) or with cfg->substeps fixed RK4 steps (pam_truth_rk4_step);
 * the encoder is rounded to cfg->encoder_res_m and the caller's pressure noise sequence is
 * added.  Hand-written harness (not generated): it sequences generated functions.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "pam_controller.h"
#include "pam_plant.h"
#include "pam_traj.h"

/** Most re-targets of one run (sim/scenario.py MAX_RETARGET). */
#define PAM_SIM_MAX_RETARGET 8

/** Scenario settings (all SI). */
typedef struct {
    double sample_period_s;
    double z0_m, z1_m, t_move_s, v_max, a_max, j_max;
    double spool_tau_s, encoder_res_m;
    double truth_mass_kg, mass_step_t_s, mass_after_kg; /* mass_step_t_s < 0: no step */
    int substeps;
    int control_on; /* 0: outer loop off, pressure held at the static compensation */
    int n_retarget; /* re-targets: at retarget_t_s[i] re-plan from the reference to retarget_z_m[i] */
    double retarget_t_s[PAM_SIM_MAX_RETARGET];
    double retarget_z_m[PAM_SIM_MAX_RETARGET];
    int integrator; /* 0: substeps fixed RK4 steps per sample; 1: adaptive DP5(4) with rtol */
    double rtol;
    double n_steps, n_rejected, n_rhs; /* out: integrator counters over the run */
} pam_sim_config_t;

/* state scales of the absolute tolerance rtol * scale (pamgen.model.truth.integrator) */
static const double pam_sim_scale[4] = {1.0e5, 0.1, 0.1, 1.0};
/* (0.9 / 5)^5: 0.9 err^-1/5 >= 5 for every err at or below (truth_integrator.ERR_GROW) */
#define PAM_SIM_ERR_GROW 1.8895679999999997e-04
#define PAM_SIM_MAX_STEPS 10000 /* per sample (truth_integrator.MAX_STEPS_PER_PERIOD) */

static double pam_sim_clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* integration state carried from sample to sample */
typedef struct {
    pam_real derived[PAM_N_TRUTH_DERIVED]; /* of pam_truth_dp54_step for derived_mass */
    double derived_mass;
    pam_real k[4];  /* right-hand side at the state of the last period's end */
    double k_mass;  /* mass it was evaluated with; < 0: none */
    double h;       /* proposed step, s; <= 0: none */
} pam_sim_integ_t;

/* Adaptive steps over dt seconds with no kink inside (pamgen.model.truth.integrator._span). */
static int pam_sim_span(const pam_params_t *truth, pam_sim_integ_t *it, pam_real x[4],
                        pam_real k1[4], pam_real u, pam_real mass, pam_real tau, double dt,
                        pam_sim_config_t *cfg)
{
    pam_real x5[4], k7[4], e[4];
    const double rtol = cfg->rtol;
    double t = 0.0, h = (it->h > 0.0 && it->h < dt) ? it->h : dt;
    int i, n = 0;
    while (t < dt) {
        const int last = t + 1.01 * h >= dt;
        const double hh = last ? dt - t : h;
        double acc = 0.0, err;
        pam_truth_dp54_step(truth, it->derived, x, k1, u, mass, tau, (pam_real)hh, x5, k7, e);
        cfg->n_rhs += 6.0;
        for (i = 0; i < 4; ++i) {
            const double ax = fabs((double)x[i]), ay = fabs((double)x5[i]);
            const double sc = rtol * pam_sim_scale[i] + rtol * (ax > ay ? ax : ay);
            acc += ((double)e[i] / sc) * ((double)e[i] / sc);
        }
        err = sqrt(acc / 4.0);
        if (!isfinite(err)) {
            err = 1.0e10;
        }
        if (err <= 1.0) {
            /* below PAM_SIM_ERR_GROW the factor is the upper clamp 5: no pow needed */
            const double fac = err <= PAM_SIM_ERR_GROW
                                   ? 5.0
                                   : pam_sim_clamp(0.9 * pow(err, -0.2), 0.2, 5.0);
            t = last ? dt : t + hh;
            for (i = 0; i < 4; ++i) {
                x[i] = x5[i];
                k1[i] = k7[i];
            }
            cfg->n_steps += 1.0;
            if (!last || hh >= h) {
                h = hh * fac;
            }
        } else {
            h = hh * pam_sim_clamp(0.9 * pow(err, -0.2), 0.1, 0.9);
            cfg->n_rejected += 1.0;
        }
        if (++n > PAM_SIM_MAX_STEPS) {
            return -1;
        }
    }
    it->h = h;
    return 0;
}

/*
 * Advance the truth dt seconds with u held (pamgen.model.truth.integrator.DP54Integrator.advance,
 * line by line): split at the spool's dead-zone crossings, FSAL across periods while the mass
 * is unchanged. Returns 0, or -1 if the step size collapsed.
 */
static int pam_sim_advance(const pam_params_t *truth, pam_sim_integ_t *it, pam_real x[4],
                           pam_real u, pam_real mass, pam_real tau, double dt,
                           pam_sim_config_t *cfg)
{
    pam_real k1[4], events[2], rate;
    double t0 = 0.0, ends[3];
    int i, j;
    if ((double)mass != it->derived_mass) {
        pam_truth_dp54_derived(truth, mass, tau, it->derived);
        it->derived_mass = (double)mass;
    }
    pam_truth_sample_start(truth, x, u, tau, (pam_real)dt, events, &rate);
    if (it->k_mass >= 0.0 && (double)mass == it->k_mass) {
        for (i = 0; i < 4; ++i) k1[i] = it->k[i];
        k1[3] = rate;
    } else {
        pam_truth_rhs(truth, x, u, mass, tau, k1);
        cfg->n_rhs += 1.0;
    }
    ends[0] = (double)events[0];
    ends[1] = (double)events[1];
    ends[2] = dt;
    for (j = 0; j < 3; ++j) {
        if (ends[j] > t0) {
            if (pam_sim_span(truth, it, x, k1, u, mass, tau, ends[j] - t0, cfg) != 0) {
                return -1;
            }
            t0 = ends[j];
        }
    }
    for (i = 0; i < 4; ++i) it->k[i] = k1[i];
    it->k_mass = (double)mass;
    return 0;
}

/** Columns of one record row. */
enum {
    PAM_SIM_T, PAM_SIM_Z, PAM_SIM_ZDOT, PAM_SIM_P, PAM_SIM_USPOOL, PAM_SIM_ZMEAS, PAM_SIM_PMEAS,
    PAM_SIM_ZD, PAM_SIM_ZD1, PAM_SIM_ZD2, PAM_SIM_ZD3, PAM_SIM_U, PAM_SIM_STATUS,
    PAM_SIM_DIAG0, PAM_SIM_NCOL = PAM_SIM_DIAG0 + PAM_N_DIAG
};

int pam_sim_ncol(void);
int pam_sim_run(const pam_params_t *ctrl, const pam_gains_t *gains, const pam_params_t *truth,
                pam_sim_config_t *cfg, const double x0[4], const double *noise_Pa,
                int n_steps, double *rec);

int pam_sim_ncol(void) { return PAM_SIM_NCOL; }

/* pam_gains_t: the PAM_N_GAINS gains, then the derived constants, all pam_real */
typedef char pam_sim_gains_check[(sizeof(pam_gains_t) == (PAM_N_GAINS + PAM_N_DERIVED) * sizeof(pam_real)) ? 1 : -1];

/* pam_output_t holds only pam_real members: valve_V then the diagnostics */
typedef char pam_sim_layout_check[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];

/* returns the number of samples with a FAULT status, or -1 if the truth integration failed */
int pam_sim_run(const pam_params_t *ctrl_in, const pam_gains_t *gains, const pam_params_t *truth,
                pam_sim_config_t *cfg, const double x0[4], const double *noise_Pa,
                int n_steps, double *rec)
{
    /* the controller's parameters; with the outer loop off (below) the pressure supervision's
     * model of the loop does not hold (the encoder reads the set point): its residual gets an
     * unbounded allowance, so the off run shows the inner loop alone */
    pam_params_t ctrl_prm = *ctrl_in;
    const pam_params_t *ctrl = &ctrl_prm;
    pam_real plan[PAM_N_PLAN];
    pam_real x[4], xn[4];
    pam_state_t st;
    pam_gains_t g = pam_default_gains; /* gains NULL: the generated ones */
    int k, i, s, faults = 0, next_rt = 0;
    double t_plan = cfg->t_move_s; /* start time of the current plan */
    const double Ts = cfg->sample_period_s;
    const pam_real h = (pam_real)(Ts / (double)cfg->substeps);
    pam_sim_integ_t integ;

    if (gains != NULL) { /* the caller's PAM_N_GAINS gains; the derived constants follow */
        memcpy(&g, gains, PAM_N_GAINS * sizeof(pam_real));
        pam_gains_derive(ctrl, &g);
    }
    if (!cfg->control_on) {
        /* outer loop off: no feedback, feed-forward or observer; only the inner loop with the
         * static compensation remains (gains of the velocity estimator are irrelevant) */
        ctrl_prm.supervision_pressure_drift_Pa_per_s = (pam_real)1e9;
        for (i = 0; i < 3; ++i) g.K[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) g.V[i] = (pam_real)0;
        for (i = 0; i < 2; ++i) g.H[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) { g.obs_phi[i] = (pam_real)0; g.obs_gamma[i] = (pam_real)0; }
        pam_gains_derive(ctrl, &g); /* the step's derived constants follow the changed gains */
    }
    integ.derived_mass = -1.0;
    integ.k_mass = -1.0;
    integ.h = 0.0;
    pam_traj_plan((pam_real)cfg->z0_m, (pam_real)cfg->z1_m, (pam_real)cfg->v_max,
                  (pam_real)cfg->a_max, (pam_real)cfg->j_max, plan);
    for (i = 0; i < 4; ++i) x[i] = (pam_real)x0[i];
    for (k = 0; k < n_steps; ++k) {
        double *row = rec + (long)k * PAM_SIM_NCOL;
        const double t = (double)k * Ts;
        const double q = cfg->encoder_res_m;
        pam_meas_t y;
        pam_ref_t r;
        pam_output_t out;
        unsigned int status;
        double mass;
        y.z_m = (pam_real)(q * floor((double)x[1] / q + 0.5));
        y.p_Pa = x[0] + (pam_real)noise_Pa[k];
        if (next_rt < cfg->n_retarget && next_rt < PAM_SIM_MAX_RETARGET
            && t >= cfg->retarget_t_s[next_rt] - 1e-9) {
            /* re-plan from the reference's state now to the new target */
            pam_traj_eval(plan, (pam_real)(t - t_plan), &r);
            pam_traj_replan(&r, (pam_real)cfg->retarget_z_m[next_rt], (pam_real)cfg->v_max,
                            (pam_real)cfg->a_max, (pam_real)cfg->j_max, plan);
            t_plan = t;
            ++next_rt;
        }
        pam_traj_eval(plan, (pam_real)(t - t_plan), &r);
        row[PAM_SIM_ZMEAS] = (double)y.z_m;
        row[PAM_SIM_PMEAS] = (double)y.p_Pa;
        if (!cfg->control_on) {
            y.z_m = r.z_m; /* the inner loop evaluates the model at the set point */
        }
        if (k == 0) {
            (void)pam_ctrl_init(ctrl, &g, &y, &r, 0u, &st); /* a refusal shows in the status */
        }
        status = pam_ctrl_step(ctrl, &g, &st, &y, &r, &out);
        if (status & PAM_STATUS_FAULT_MASK) {
            ++faults;
        }
        row[PAM_SIM_T] = t;
        row[PAM_SIM_Z] = (double)x[1];
        row[PAM_SIM_ZDOT] = (double)x[2];
        row[PAM_SIM_P] = (double)x[0];
        row[PAM_SIM_USPOOL] = (double)x[3];
        row[PAM_SIM_ZD] = (double)r.z_m;
        row[PAM_SIM_ZD1] = (double)r.zdot_m_per_s;
        row[PAM_SIM_ZD2] = (double)r.zddot_m_per_s2;
        row[PAM_SIM_ZD3] = (double)r.zdddot_m_per_s3;
        row[PAM_SIM_U] = (double)out.valve_V;
        row[PAM_SIM_STATUS] = (double)status;
        {
            pam_real flat[1 + PAM_N_DIAG];
            memcpy(flat, &out, sizeof flat);
            for (i = 0; i < PAM_N_DIAG; ++i) {
                row[PAM_SIM_DIAG0 + i] = (double)flat[1 + i];
            }
        }
        mass = (cfg->mass_step_t_s >= 0.0 && t + 0.5 * Ts >= cfg->mass_step_t_s - 1e-9)
                   ? cfg->mass_after_kg : cfg->truth_mass_kg;
        if (cfg->integrator == 1) {
            if (pam_sim_advance(truth, &integ, x, out.valve_V, (pam_real)mass,
                                (pam_real)cfg->spool_tau_s, Ts, cfg) != 0) {
                return -1;
            }
            continue;
        }
        for (s = 0; s < cfg->substeps; ++s) {
            pam_truth_rk4_step(truth, x, out.valve_V, (pam_real)mass, (pam_real)cfg->spool_tau_s,
                               h, xn);
            for (i = 0; i < 4; ++i) x[i] = xn[i];
        }
    }
    return faults;
}
