/*
 * event_loop.c: closed loop of the generated controller and the model-consistent truth plant
 * with events injected sample by sample (pamgen.sim.events): sensor glitches, stuck sensors,
 * reference spikes and steps, a corrupted state, a changing load.
 *
 * The caller gives everything per sample: the reference (4 columns), the moving mass, an
 * offset added to the encoder reading, a pressure reading that replaces the sensor's (NaN: no
 * override), the pressure noise, and a flag that overwrites the controller state with NaN
 * before the step.  The plant is integrated with cfg->substeps RK4 steps per sample; the
 * encoder is rounded to cfg->encoder_res_m.  Hand-written harness (not generated): it only
 * sequences generated functions.
 */
#include <math.h>
#include <string.h>

#include "pam_controller.h"
#include "pam_plant.h"

/** Settings of one run (all SI). */
typedef struct {
    double sample_period_s;
    double spool_tau_s;
    double encoder_res_m;
    int substeps;
    int n_steps;
} pam_ev_config_t;

/** Per-sample inputs, each an array of n_steps values (ref: n_steps x PAM_N_REF). */
typedef struct {
    const double *ref;
    const double *mass_kg;
    const double *z_offset_m;
    const double *p_override_Pa;
    const double *p_noise_Pa;
    const double *poison_state;
} pam_ev_inputs_t;

/** Columns of one record row. */
enum {
    PAM_EV_T, PAM_EV_Z, PAM_EV_ZDOT, PAM_EV_P, PAM_EV_USPOOL, PAM_EV_ZMEAS, PAM_EV_PMEAS,
    PAM_EV_U, PAM_EV_STATUS, PAM_EV_DIAG0, PAM_EV_STATE0 = PAM_EV_DIAG0 + PAM_N_DIAG,
    PAM_EV_NCOL = PAM_EV_STATE0 + PAM_N_STATE
};

int pam_ev_ncol(void);
void pam_ev_run(const pam_params_t *ctrl, const pam_gains_t *gains, const pam_params_t *truth,
                const pam_ev_config_t *cfg, const double x0[4], const pam_ev_inputs_t *in,
                double *rec);

int pam_ev_ncol(void) { return PAM_EV_NCOL; }

typedef char pam_ev_out_check[(sizeof(pam_output_t) == (1 + PAM_N_DIAG) * sizeof(pam_real)) ? 1 : -1];
typedef char pam_ev_state_check[(sizeof(pam_state_t) == PAM_N_STATE * sizeof(pam_real)) ? 1 : -1];

void pam_ev_run(const pam_params_t *ctrl, const pam_gains_t *gains, const pam_params_t *truth,
                const pam_ev_config_t *cfg, const double x0[4], const pam_ev_inputs_t *in,
                double *rec)
{
    pam_real x[4], xn[4];
    pam_state_t st;
    pam_gains_t g; /* the caller's PAM_N_GAINS gains; the derived constants are computed here */
    int k, i, s;
    const double Ts = cfg->sample_period_s;
    const pam_real h = (pam_real)(Ts / (double)cfg->substeps);

    memcpy(&g, gains, PAM_N_GAINS * sizeof(pam_real));
    pam_gains_derive(ctrl, &g);
    for (i = 0; i < 4; ++i) x[i] = (pam_real)x0[i];
    for (k = 0; k < cfg->n_steps; ++k) {
        double *row = rec + (long)k * PAM_EV_NCOL;
        const double *rk = in->ref + (long)k * PAM_N_REF;
        const double q = cfg->encoder_res_m;
        pam_meas_t y;
        pam_ref_t r;
        pam_output_t out;
        unsigned int status;
        y.z_m = (pam_real)(q * floor((double)x[1] / q + 0.5) + in->z_offset_m[k]);
        y.p_Pa = isnan(in->p_override_Pa[k]) ? (pam_real)((double)x[0] + in->p_noise_Pa[k])
                                              : (pam_real)in->p_override_Pa[k];
        r.z_m = (pam_real)rk[0];
        r.zdot_m_per_s = (pam_real)rk[1];
        r.zddot_m_per_s2 = (pam_real)rk[2];
        r.zdddot_m_per_s3 = (pam_real)rk[3];
        if (k == 0) {
            (void)pam_ctrl_init(ctrl, &g, &y, &r, 0u, &st); /* a refusal shows in the status */
        }
        if (in->poison_state[k] != 0.0) {
            pam_real flat[PAM_N_STATE];
            for (i = 0; i < PAM_N_STATE; ++i) flat[i] = (pam_real)NAN;
            memcpy(&st, flat, sizeof st);
        }
        status = pam_ctrl_step(ctrl, &g, &st, &y, &r, &out);
        row[PAM_EV_T] = (double)k * Ts;
        row[PAM_EV_Z] = (double)x[1];
        row[PAM_EV_ZDOT] = (double)x[2];
        row[PAM_EV_P] = (double)x[0];
        row[PAM_EV_USPOOL] = (double)x[3];
        row[PAM_EV_ZMEAS] = (double)y.z_m;
        row[PAM_EV_PMEAS] = (double)y.p_Pa;
        row[PAM_EV_U] = (double)out.valve_V;
        row[PAM_EV_STATUS] = (double)status;
        {
            pam_real flat[1 + PAM_N_DIAG];
            pam_real sflat[PAM_N_STATE];
            memcpy(flat, &out, sizeof flat);
            memcpy(sflat, &st, sizeof sflat);
            for (i = 0; i < PAM_N_DIAG; ++i) row[PAM_EV_DIAG0 + i] = (double)flat[1 + i];
            for (i = 0; i < PAM_N_STATE; ++i) row[PAM_EV_STATE0 + i] = (double)sflat[i];
        }
        for (s = 0; s < cfg->substeps; ++s) {
            pam_truth_rk4_step(truth, x, out.valve_V, (pam_real)in->mass_kg[k],
                               (pam_real)cfg->spool_tau_s, h, xn);
            for (i = 0; i < 4; ++i) x[i] = xn[i];
        }
    }
}
