/*
 * break_loop.c: the closed loop of the generated controller and the model-consistent truth
 * plant, broken at the valve command, for frequency sweeps (pamgen.sim.analysis.sweep).
 *
 * Per sample: exact readings (no quantisation, no noise), the caller's reference, the
 * controller step; the command returned at the break is the controller's output, delayed by
 * cfg->delay_samples (0 or 1) samples; the plant's input is that plus the caller's injected
 * signal.  The plant is integrated with cfg->substeps RK4 steps per sample.  Hand-written
 * harness (not generated): it only sequences generated functions.
 */
#include "pam_controller.h"
#include "pam_gains.h"
#include "pam_plant.h"

/** Settings of one run (all SI). */
typedef struct {
    double sample_period_s;
    double spool_tau_s;
    int substeps;
    int n_steps;
    int delay_samples;
} pam_bl_config_t;

void pam_bl_run(const pam_params_t *prm, const pam_bl_config_t *cfg,
                const double x0[4], const double *ref, const double *inject, double *returned,
                double *plant_in, double *status_out);

void pam_bl_run(const pam_params_t *prm, const pam_bl_config_t *cfg,
                const double x0[4], const double *ref, const double *inject, double *returned,
                double *plant_in, double *status_out)
{
    pam_real x[4], xn[4];
    pam_state_t st;
    pam_gains_t g;
    const pam_gains_t *gains = &g;
    pam_real u_prev = prm->valve_safe_voltage_V;
    int k, i, s;
    const pam_real h = (pam_real)(cfg->sample_period_s / (double)cfg->substeps);

    /* the gains of prm (and whatever constants the generated step derives from them) */
    pam_gains_compute(prm, &g);
    for (i = 0; i < 4; ++i) x[i] = (pam_real)x0[i];
    for (k = 0; k < cfg->n_steps; ++k) {
        const double *rk = ref + (long)k * PAM_N_REF;
        pam_meas_t y;
        pam_ref_t r;
        pam_output_t out;
        pam_real u_ret, u_in;
        y.z_m = x[1];
        y.p_Pa = x[0];
        r.z_m = (pam_real)rk[0];
        r.zdot_m_per_s = (pam_real)rk[1];
        r.zddot_m_per_s2 = (pam_real)rk[2];
        r.zdddot_m_per_s3 = (pam_real)rk[3];
        if (k == 0) {
            (void)pam_ctrl_init(prm, gains, &y, &r, 0u, &st);
        }
        status_out[k] = (double)pam_ctrl_step(prm, gains, &st, &y, &r, &out);
        if (k == 0) {
            u_prev = out.valve_V;
        }
        u_ret = cfg->delay_samples > 0 ? u_prev : out.valve_V;
        u_prev = out.valve_V;
        u_in = u_ret + (pam_real)inject[k];
        returned[k] = (double)u_ret;
        plant_in[k] = (double)u_in;
        for (s = 0; s < cfg->substeps; ++s) {
            pam_truth_rk4_step(prm, x, u_in, prm->load_mass_kg, (pam_real)cfg->spool_tau_s, h, xn);
            for (i = 0; i < 4; ++i) x[i] = xn[i];
        }
    }
}
