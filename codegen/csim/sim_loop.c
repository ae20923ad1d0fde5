/*
 * sim_loop.c: closed-loop simulation of the rig in one C loop (pamgen simulate).
 *
 * The generated controller (pam_ctrl_step), planner (pam_traj_eval) and truth-plant step
 * (pam_truth_rk4_step: eq. 15 plus valve-spool lag) run at the control rate; the plant is
 * integrated with cfg->substeps RK4 steps per sample, the encoder is rounded to
 * cfg->encoder_res_m and the caller's pressure noise sequence is added.  Hand-written
 * harness (not generated): it only sequences generated functions.
 */
#include <math.h>
#include <string.h>

#include "pam_controller.h"
#include "pam_plant.h"
#include "pam_traj.h"

/** Most re-targets of one run (codegen/scenario.py MAX_RETARGET). */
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
} pam_sim_config_t;

/** Columns of one record row. */
enum {
    PAM_SIM_T, PAM_SIM_Z, PAM_SIM_ZDOT, PAM_SIM_P, PAM_SIM_USPOOL, PAM_SIM_ZMEAS, PAM_SIM_PMEAS,
    PAM_SIM_ZD, PAM_SIM_ZD1, PAM_SIM_ZD2, PAM_SIM_ZD3, PAM_SIM_U, PAM_SIM_STATUS,
    PAM_SIM_DIAG0, PAM_SIM_NCOL = PAM_SIM_DIAG0 + PAM_N_DIAG
};

int pam_sim_ncol(void);
int pam_sim_run(const pam_params_t *ctrl, const pam_gains_t *gains, const pam_params_t *truth,
                const pam_sim_config_t *cfg, const double x0[4], const double *noise_Pa,
                int n_steps, double *rec);

int pam_sim_ncol(void) { return PAM_SIM_NCOL; }

/* pam_output_t holds only pam_real members: valve_V then the diagnostics */
typedef char pam_sim_layout_check[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];

int pam_sim_run(const pam_params_t *ctrl, const pam_gains_t *gains, const pam_params_t *truth,
                const pam_sim_config_t *cfg, const double x0[4], const double *noise_Pa,
                int n_steps, double *rec)
{
    pam_real plan[PAM_N_PLAN];
    pam_real x[4], xn[4];
    pam_state_t st;
    pam_gains_t g = *gains;
    int k, i, s, faults = 0, next_rt = 0;
    double t_plan = cfg->t_move_s; /* start time of the current plan */
    const double Ts = cfg->sample_period_s;
    const pam_real h = (pam_real)(Ts / (double)cfg->substeps);

    if (!cfg->control_on) {
        /* outer loop off: no feedback, feed-forward or observer; only the inner loop with the
         * static compensation remains (gains of the velocity estimator are irrelevant) */
        for (i = 0; i < 3; ++i) g.K[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) g.V[i] = (pam_real)0;
        for (i = 0; i < 2; ++i) g.H[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) { g.obs_phi[i] = (pam_real)0; g.obs_gamma[i] = (pam_real)0; }
    }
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
            pam_ctrl_init(ctrl, &g, &y, &r, &st);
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
        for (s = 0; s < cfg->substeps; ++s) {
            pam_truth_rk4_step(x, out.valve_V, truth, (pam_real)mass, (pam_real)cfg->spool_tau_s,
                               h, xn);
            for (i = 0; i < 4; ++i) x[i] = xn[i];
        }
    }
    return faults;
}
