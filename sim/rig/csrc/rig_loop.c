/*
 * rig_loop.c: the generated controller against the independent truth plant, in one C loop.
 *
 * Per control sample: measure (encoder round/floor, lagged pressure sensor with offset, the
 * caller's noise), reference (pam_traj_eval, or the caller's per-sample reference cfg->ref),
 * pam_ctrl_step, then the plant integrated over
 * the sample by pam_rig_advance with the command the valve sees (delayed by rig->delay
 * samples).  The pattern of sim/csim/sim_loop.c; hand-written harness, not generated.
 */
#include <string.h>

#include "pam_controller.h"
#include "pam_rig.h"
#include "pam_traj.h"

#define RL_MAX_RETARGET 8 /* sim/scenario.py MAX_RETARGET */

/** Scenario settings of the loop (SI). */
typedef struct {
    double sample_period_s;
    double z0_m, z1_m, t_move_s, v_max, a_max, j_max;
    int control_on; /* 0: outer loop off, pressure held at the static compensation */
    int n_retarget; /* at retarget_t_s[i] re-plan from the reference's state to retarget_z_m[i] */
    double retarget_t_s[RL_MAX_RETARGET];
    double retarget_z_m[RL_MAX_RETARGET];
    /* NULL: the planner's move above; else n_steps x PAM_N_REF values, the reference of every
     * sample as a motion generator of the caller's gives it (not planned, not checked) */
    const double *ref;
} pam_rig_loop_config_t;

/** Columns of one record row: those of pamgen.sim.simulate.COLUMNS, then the rig's own. */
enum {
    RL_T, RL_Z, RL_ZDOT, RL_P, RL_USPOOL, RL_ZMEAS, RL_PMEAS, RL_ZD, RL_ZD1, RL_ZD2, RL_ZD3,
    RL_U, RL_STATUS, RL_DIAG0,
    RL_HYS = RL_DIAG0 + PAM_N_DIAG, RL_PSENS, RL_SPOOLRATE, RL_UAPPLIED, RL_NRHS,
    RL_NCOL
};

#define RL_MAX_DELAY 8

int pam_rig_loop_ncol(void);
int pam_rig_loop_run(const pam_params_t *ctrl, const pam_gains_t *gains,
                     const pam_rig_params_t *truth, const pam_rig_loop_config_t *cfg,
                     const double x0[PAM_RIG_NX], const double *noise_Pa, int n_steps,
                     double *rec, int *status_out);

int pam_rig_loop_ncol(void) { return RL_NCOL; }

typedef char rl_layout_check[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];

/* Returns the number of samples simulated (n_steps unless the plant left its domain);
 * *status_out = PAM_RIG_OK or the pam_rig_advance error. */
int pam_rig_loop_run(const pam_params_t *ctrl, const pam_gains_t *gains,
                     const pam_rig_params_t *truth, const pam_rig_loop_config_t *cfg,
                     const double x0[PAM_RIG_NX], const double *noise_Pa, int n_steps,
                     double *rec, int *status_out)
{
    pam_rig_t rig;
    pam_rig_integ_t integ;
    pam_real plan[PAM_N_PLAN];
    double x[PAM_RIG_NX], ubuf[RL_MAX_DELAY + 1];
    pam_state_t st;
    pam_gains_t g;
    const double Ts = cfg->sample_period_s;
    int k, i, delay, next_rt = 0;
    double t_plan = cfg->t_move_s; /* start time of the current plan */

    pam_rig_prepare(truth, &rig);
    pam_rig_integ_init(0.25 * Ts, &integ);
    delay = (int)truth->delay;
    delay = delay < 0 ? 0 : (delay > RL_MAX_DELAY ? RL_MAX_DELAY : delay);
    for (i = 0; i <= RL_MAX_DELAY; ++i) ubuf[i] = truth->u_zero;
    /* gains: the PAM_N_GAINS gains of the caller; the derived constants are computed here */
    memcpy(&g, gains, PAM_N_GAINS * sizeof(pam_real));
    if (!cfg->control_on) {
        for (i = 0; i < 3; ++i) g.K[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) g.V[i] = (pam_real)0;
        for (i = 0; i < 2; ++i) g.H[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) { g.obs_phi[i] = (pam_real)0; g.obs_gamma[i] = (pam_real)0; }
    }
    pam_gains_derive(ctrl, &g);
    pam_traj_plan((pam_real)cfg->z0_m, (pam_real)cfg->z1_m, (pam_real)cfg->v_max,
                  (pam_real)cfg->a_max, (pam_real)cfg->j_max, plan);
    for (i = 0; i < PAM_RIG_NX; ++i) x[i] = x0[i];
    *status_out = PAM_RIG_OK;
    for (k = 0; k < n_steps; ++k) {
        double *row = rec + (long)k * RL_NCOL;
        const double t = (double)k * Ts;
        double zm, pmeas, mass, u_applied;
        pam_meas_t y;
        pam_ref_t r;
        pam_output_t out;
        unsigned int status;
        int rc;
        pam_rig_measure(&rig, x, noise_Pa[k], &zm, &pmeas);
        y.z_m = (pam_real)zm;
        y.p_Pa = (pam_real)pmeas;
        if (next_rt < cfg->n_retarget && next_rt < RL_MAX_RETARGET &&
            t >= cfg->retarget_t_s[next_rt] - 1e-9) {
            pam_traj_eval(plan, (pam_real)(t - t_plan), &r);
            pam_traj_replan(&r, (pam_real)cfg->retarget_z_m[next_rt], (pam_real)cfg->v_max,
                            (pam_real)cfg->a_max, (pam_real)cfg->j_max, plan);
            t_plan = t;
            ++next_rt;
        }
        if (cfg->ref != NULL) {
            const double *rk = cfg->ref + (long)k * PAM_N_REF;
            r.z_m = (pam_real)rk[0];
            r.zdot_m_per_s = (pam_real)rk[1];
            r.zddot_m_per_s2 = (pam_real)rk[2];
            r.zdddot_m_per_s3 = (pam_real)rk[3];
        } else {
            pam_traj_eval(plan, (pam_real)(t - t_plan), &r);
        }
        row[RL_ZMEAS] = zm;
        row[RL_PMEAS] = pmeas;
        if (!cfg->control_on) {
            y.z_m = r.z_m;
        }
        if (k == 0) {
            pam_ctrl_init(ctrl, &g, &y, &r, &st);
        }
        status = pam_ctrl_step(ctrl, &g, &st, &y, &r, &out);
        for (i = RL_MAX_DELAY; i > 0; --i) ubuf[i] = ubuf[i - 1];
        ubuf[0] = (double)out.valve_V;
        u_applied = ubuf[delay];
        row[RL_T] = t;
        row[RL_Z] = x[1];
        row[RL_ZDOT] = x[2];
        row[RL_P] = x[0];
        row[RL_USPOOL] = x[3];
        row[RL_ZD] = (double)r.z_m;
        row[RL_ZD1] = (double)r.zdot_m_per_s;
        row[RL_ZD2] = (double)r.zddot_m_per_s2;
        row[RL_ZD3] = (double)r.zdddot_m_per_s3;
        row[RL_U] = (double)out.valve_V;
        row[RL_STATUS] = (double)status;
        {
            pam_real flat[1 + PAM_N_DIAG];
            memcpy(flat, &out, sizeof flat);
            for (i = 0; i < PAM_N_DIAG; ++i) row[RL_DIAG0 + i] = (double)flat[1 + i];
        }
        row[RL_HYS] = x[5];
        row[RL_PSENS] = x[6];
        row[RL_SPOOLRATE] = x[4];
        row[RL_UAPPLIED] = u_applied;
        mass = (truth->mass_step_t >= 0.0 && t + 0.5 * Ts >= truth->mass_step_t - 1e-9)
                   ? truth->mass_after : truth->mass;
        rc = pam_rig_advance(&rig, x, u_applied, mass, Ts, &integ);
        row[RL_NRHS] = (double)integ.n_rhs;
        if (rc != PAM_RIG_OK) {
            *status_out = rc;
            return k + 1;
        }
    }
    return n_steps;
}
