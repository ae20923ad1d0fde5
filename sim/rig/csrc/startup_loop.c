/*
 * startup_loop.c: the generated start-up sequence, then the generated controller holding the
 * hand-over position, against the independent truth plant with its end stop and brake.
 *
 * Per control sample: measure (pam_rig_measure with the caller's noise), pam_startup_step until
 * it reports PAM_STARTUP_DONE (its brake output drives the plant's brake when cfg->plant_brake),
 * then pam_ctrl_step with a reference at rest at the hand-over position; the plant integrated
 * over the sample (pam_rig_advance_braked) with the command the valve sees (delayed by
 * rig->delay samples).  Hand-written harness, not generated; the pattern of rig_loop.c.
 */
#include <string.h>

#include "pam_rig.h"
#include "pam_startup.h"

/** Settings of one run (SI). */
typedef struct {
    double sample_period_s;
    double plant_brake; /* 1: the plant has the brake, engaged at the start */
    double after_s;      /* run the controller this long after the hand-over, then stop */
} pam_su_config_t;

/** Columns of one record row. */
enum {
    SU_T, SU_Z, SU_ZDOT, SU_P, SU_ZMEAS, SU_PMEAS, SU_U, SU_BRAKE, SU_PHASE, SU_STARTUP_STATUS,
    SU_CTRL_STATUS, SU_Z_HOLD, SU_NCOL
};

#define SU_MAX_DELAY 8

int pam_su_ncol(void);
int pam_su_run(const pam_params_t *ctrl, const pam_gains_t *gains,
               const pam_startup_config_t *scfg, const pam_rig_params_t *truth,
               const pam_su_config_t *cfg, const double x0[PAM_RIG_NX], const double *noise_Pa,
               int n_steps, double *rec, int *handover_k, int *plant_status);

int pam_su_ncol(void) { return SU_NCOL; }

/* Returns the number of samples simulated: n_steps, or fewer when the run ended (after_s past
 * the hand-over, a latched start-up fault) or the plant left its domain (*plant_status). */
int pam_su_run(const pam_params_t *ctrl, const pam_gains_t *gains,
               const pam_startup_config_t *scfg, const pam_rig_params_t *truth,
               const pam_su_config_t *cfg, const double x0[PAM_RIG_NX], const double *noise_Pa,
               int n_steps, double *rec, int *handover_k, int *plant_status)
{
    pam_rig_t rig;
    pam_rig_integ_t integ;
    pam_startup_state_t su;
    pam_startup_output_t so;
    pam_state_t st;
    pam_gains_t g;
    pam_ref_t hold;
    double x[PAM_RIG_NX], ubuf[SU_MAX_DELAY + 1];
    const double Ts = cfg->sample_period_s;
    const int fitted = cfg->plant_brake > 0.5;
    int braked = fitted;
    int k, i, delay, done = 0;

    pam_rig_prepare(truth, &rig);
    pam_rig_integ_init(0.25 * Ts, &integ);
    delay = (int)truth->delay;
    delay = delay < 0 ? 0 : (delay > SU_MAX_DELAY ? SU_MAX_DELAY : delay);
    for (i = 0; i <= SU_MAX_DELAY; ++i) ubuf[i] = truth->u_zero;
    memcpy(&g, gains, PAM_N_GAINS * sizeof(pam_real));
    pam_gains_derive(ctrl, &g);
    pam_startup_init(ctrl, &su);
    memset(&st, 0, sizeof st);
    memset(&hold, 0, sizeof hold);
    for (i = 0; i < PAM_RIG_NX; ++i) x[i] = x0[i];
    *handover_k = -1;
    *plant_status = PAM_RIG_OK;
    for (k = 0; k < n_steps; ++k) {
        double *row = rec + (long)k * SU_NCOL;
        double zm, pmeas, u;
        unsigned int su_status = 0u, ctrl_status = 0u;
        pam_meas_t y;
        int rc;
        pam_rig_measure(&rig, x, noise_Pa[k], &zm, &pmeas);
        y.z_m = (pam_real)zm;
        y.p_Pa = (pam_real)pmeas;
        if (!done) {
            su_status = pam_startup_step(ctrl, &g, scfg, &su, &y, &st, &so);
            u = (double)so.valve_V;
            braked = fitted && so.brake > (pam_real)0.5;
            if ((su_status & PAM_STARTUP_DONE) != 0u) {
                done = 1;
                *handover_k = k;
                hold.z_m = so.z_hold_m;
            }
        }
        if (done) { /* the controller from the sample of the hand-over on */
            pam_output_t out;
            ctrl_status = pam_ctrl_step(ctrl, &g, &st, &y, &hold, &out);
            u = (double)out.valve_V;
            braked = 0;
        }
        for (i = SU_MAX_DELAY; i > 0; --i) ubuf[i] = ubuf[i - 1];
        ubuf[0] = u;
        row[SU_T] = (double)k * Ts;
        row[SU_Z] = x[1];
        row[SU_ZDOT] = x[2];
        row[SU_P] = x[0];
        row[SU_ZMEAS] = zm;
        row[SU_PMEAS] = pmeas;
        row[SU_U] = u;
        row[SU_BRAKE] = (double)braked;
        row[SU_PHASE] = (double)su.phase;
        row[SU_STARTUP_STATUS] = (double)su_status;
        row[SU_CTRL_STATUS] = (double)ctrl_status;
        row[SU_Z_HOLD] = (double)so.z_hold_m;
        rc = pam_rig_advance_braked(&rig, x, ubuf[delay], truth->mass, braked, Ts, &integ);
        if (rc != PAM_RIG_OK) {
            *plant_status = rc;
            return k + 1;
        }
        if ((su_status & PAM_STARTUP_FAULT_MASK) != 0u ||
            (done && (double)(k - *handover_k) * Ts >= cfg->after_s - 0.5 * Ts)) {
            return k + 1;
        }
    }
    return n_steps;
}
