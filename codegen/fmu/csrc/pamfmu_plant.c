/*
 * pamfmu_plant.c: the generated model-consistent truth plant (pam_truth_rk4_step: eq. 15 plus
 * the valve-spool lag) as an FMU model.
 *
 * Hand-written (pamgen.fmu), C99; it only sequences generated functions.  fmi2DoStep(t, h)
 * integrates with n = ceil(h / truth.max_step_s) classical RK4 steps of h / n, the inputs
 * (valve command, moving mass) held over the step.  The outputs are the state at the end of
 * the step and the measurements: the position rounded to the encoder count and the pressure
 * plus the p_noise_Pa input (read directly: set the noise sample, then read the reading).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pam_plant.h"
#include "pamfmu.h"

struct pamfmu_data {
    /* FMU variables (pamfmu_layout.h) */
    pam_params_t prm;
    pam_real truth[3]; /* spool_tau_s [s], encoder_resolution_m [m], max_step_s [s] */
    pam_real x0[4];    /* initial [p (Pa), z (m), zdot (m/s), u_spool (V)] */
    pam_real in[3];    /* valve_V [V], mass_kg [kg], p_noise_Pa [Pa] */
    pam_real x[4];     /* state [p, z, zdot, u_spool] */
    pam_real meas[2];  /* z_meas_m [m], p_meas_Pa [Pa] */
    /* internal */
    double time; /* the communication point the FMU is at [s] */
};

PAMFMU_DEFINE_TABLES

/* a communication point this close to the FMU's time counts as equal to it [s] */
#define PAMFMU_TIME_TOL 1e-9

void pamfmu_model_defaults(pamfmu_data_t *d)
{
    memcpy(d->x, d->x0, sizeof d->x);
    d->time = 0.0;
}

void pamfmu_model_changed(pamfmu_data_t *d, int kind) { (void)d; (void)kind; }

void pamfmu_model_outputs(pamfmu_data_t *d)
{
    const double q = (double)d->truth[1];
    const double z = (double)d->x[1];
    d->meas[0] = q > 0.0 ? (pam_real)(q * floor(z / q + 0.5)) : d->x[1];
    d->meas[1] = d->x[0] + d->in[2];
}

int pamfmu_model_start(pamfmu_data_t *d, double t0, char msg[PAMFMU_MSG_LEN])
{
    int i;
    for (i = 0; i < 4; ++i) {
        if (!isfinite(d->x0[i])) {
            snprintf(msg, PAMFMU_MSG_LEN, "the initial state x0 must be finite");
            return 1;
        }
    }
    if (!(d->truth[0] > PAM_R(0.0) && d->truth[2] > PAM_R(0.0))) {
        snprintf(msg, PAMFMU_MSG_LEN, "truth.spool_tau_s and truth.max_step_s must be > 0");
        return 1;
    }
    memcpy(d->x, d->x0, sizeof d->x);
    d->time = t0;
    return 0;
}

int pamfmu_model_step(pamfmu_data_t *d, double t, double h, char msg[PAMFMU_MSG_LEN])
{
    double n_real;
    long n, s;
    pam_real hh, xn[4];
    int i;
    if (!(isfinite(t) && isfinite(h) && h >= 0.0)) {
        snprintf(msg, PAMFMU_MSG_LEN, "fmi2DoStep: t and h must be finite, h >= 0");
        return 1;
    }
    if (fabs(t - d->time) > PAMFMU_TIME_TOL * (1.0 + fabs(t))) {
        snprintf(msg, PAMFMU_MSG_LEN,
                 "fmi2DoStep at t = %.17g s, but the FMU is at %.17g s (steps must follow "
                 "each other)", t, d->time);
        return 1;
    }
    if (!(d->truth[0] > PAM_R(0.0) && d->truth[2] > PAM_R(0.0) && d->in[1] > PAM_R(0.0))) {
        snprintf(msg, PAMFMU_MSG_LEN,
                 "truth.spool_tau_s, truth.max_step_s and the input mass_kg must be > 0");
        return 1;
    }
    n_real = ceil(h / (double)d->truth[2] - 1e-9);
    n = n_real < 1.0 ? 1 : (long)n_real;
    hh = (pam_real)(h / (double)n);
    for (s = 0; s < n && h > 0.0; ++s) {
        pam_truth_rk4_step(d->x, d->in[0], &d->prm, d->in[1], d->truth[0], hh, xn);
        memcpy(d->x, xn, sizeof xn);
    }
    for (i = 0; i < 4; ++i) {
        if (!isfinite(d->x[i])) {
            snprintf(msg, PAMFMU_MSG_LEN,
                     "the plant state became non-finite at t = %.17g s (pressure or position "
                     "outside the model's domain)", t + h);
            return 1;
        }
    }
    d->time = t + h;
    return 0;
}
