/*
 * pamfmu_plant.c: the generated model-consistent truth plant (eq. 15 plus the valve-spool lag)
 * as an FMU model.
 *
 * Hand-written (pamgen.sim.fmu), C99; it only sequences generated functions.  fmi2DoStep(t, h)
 * integrates over h with the inputs (valve command, moving mass) held, as pamgen simulate
 * integrates one sample:
 *   - truth.adaptive (the default): the generated Dormand-Prince 5(4) step
 *     pam_truth_dp54_step under the step-size control of sim/csim/sim_loop.c
 *     (pam_sim_advance and pam_sim_span, line by line; the algorithm of
 *     pamgen.model.truth.integrator): steps split at the spool's dead-zone crossings
 *     (pam_truth_sample_start), the tolerance truth.rtol, the proposed step and the last
 *     right-hand side (first same as last) carried from doStep to doStep;
 *   - otherwise n = ceil(h / truth.max_step_s) classical RK4 steps of h / n
 *     (pam_truth_rk4_step).
 * With the brake input set, or with the trolley on the deflated end stop z = 0, the RK4 steps
 * are used and each is constrained: the brake holds z and zdot = 0, the stop keeps z >= 0
 * (an impact on it is inelastic).
 * The outputs are the state at the end of the step and the measurements: the position rounded
 * to the encoder count and the pressure plus the p_noise_Pa input (read directly: set the
 * noise sample, then read the reading).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "pam_plant.h"
#include "pamfmu.h"

struct pamfmu_data {
    /* FMU variables (pamfmu_layout.h) */
    pam_params_t prm;
    pam_real truth[4]; /* spool_tau_s [s], encoder_resolution_m [m], max_step_s [s], rtol [1] */
    pam_real x0[4];    /* initial [p (Pa), z (m), zdot (m/s), u_spool (V)] */
    pam_real in[3];    /* valve_V [V], mass_kg [kg], p_noise_Pa [Pa] */
    pam_real x[4];     /* state [p, z, zdot, u_spool] */
    pam_real meas[2];  /* z_meas_m [m], p_meas_Pa [Pa] */
    int adaptive[1];   /* truth.adaptive: DP5(4) (1) or RK4 with max_step_s (0) */
    int brake_in[1];   /* brake: the holding brake holds the trolley */
    /* internal */
    double time; /* the communication point the FMU is at [s] */
    /* the adaptive integrator's state carried from doStep to doStep (sim_loop.c) */
    pam_real derived[PAM_N_TRUTH_DERIVED]; /* of pam_truth_dp54_step for derived_mass, _tau */
    double derived_mass, derived_tau;      /* < 0: none */
    pam_real k[4];                         /* right-hand side at the state of the last end */
    double k_mass;                         /* mass it was evaluated with; < 0: none */
    double h_next;                         /* proposed step [s]; <= 0: none */
};

/* state scales of the absolute tolerance rtol * scale (pamgen.model.truth.integrator) */
static const double pamfmu_scale[4] = {1.0e5, 0.1, 0.1, 1.0};
/* (0.9 / 5)^5: 0.9 err^-1/5 >= 5 for every err at or below (truth_integrator.ERR_GROW) */
#define PAMFMU_ERR_GROW 1.8895679999999997e-04
#define PAMFMU_MAX_STEPS 10000 /* per span (truth_integrator.MAX_STEPS_PER_PERIOD) */

static double pamfmu_clamp(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* adaptive steps over dt seconds with no kink inside (sim_loop.c pam_sim_span) */
static int pamfmu_span(pamfmu_data_t *d, pam_real k1[4], pam_real u, pam_real mass, pam_real tau,
                       double dt)
{
    pam_real x5[4], k7[4], e[4];
    const double rtol = (double)d->truth[3];
    double t = 0.0, h = (d->h_next > 0.0 && d->h_next < dt) ? d->h_next : dt;
    int i, n = 0;
    while (t < dt) {
        const int last = t + 1.01 * h >= dt;
        const double hh = last ? dt - t : h;
        double acc = 0.0, err;
        pam_truth_dp54_step(&d->prm, d->derived, d->x, k1, u, mass, tau, (pam_real)hh, x5, k7, e);
        for (i = 0; i < 4; ++i) {
            const double ax = fabs((double)d->x[i]), ay = fabs((double)x5[i]);
            const double sc = rtol * pamfmu_scale[i] + rtol * (ax > ay ? ax : ay);
            acc += ((double)e[i] / sc) * ((double)e[i] / sc);
        }
        err = sqrt(acc / 4.0);
        if (!isfinite(err)) {
            err = 1.0e10;
        }
        if (err <= 1.0) {
            const double fac = err <= PAMFMU_ERR_GROW
                                   ? 5.0
                                   : pamfmu_clamp(0.9 * pow(err, -0.2), 0.2, 5.0);
            t = last ? dt : t + hh;
            for (i = 0; i < 4; ++i) {
                d->x[i] = x5[i];
                k1[i] = k7[i];
            }
            if (!last || hh >= h) {
                h = hh * fac;
            }
        } else {
            h = hh * pamfmu_clamp(0.9 * pow(err, -0.2), 0.1, 0.9);
        }
        if (++n > PAMFMU_MAX_STEPS) {
            return -1;
        }
    }
    d->h_next = h;
    return 0;
}

/* advance dt seconds with the inputs held (sim_loop.c pam_sim_advance) */
static int pamfmu_advance(pamfmu_data_t *d, double dt)
{
    const pam_real u = d->in[0], mass = d->in[1], tau = d->truth[0];
    pam_real k1[4], events[2], rate;
    double t0 = 0.0, ends[3];
    int i, j;
    if ((double)mass != d->derived_mass || (double)tau != d->derived_tau) {
        pam_truth_dp54_derived(&d->prm, mass, tau, d->derived);
        d->derived_mass = (double)mass;
        d->derived_tau = (double)tau;
    }
    pam_truth_sample_start(&d->prm, d->x, u, tau, (pam_real)dt, events, &rate);
    if (d->k_mass >= 0.0 && (double)mass == d->k_mass) {
        for (i = 0; i < 4; ++i) k1[i] = d->k[i];
        k1[3] = rate;
    } else {
        pam_truth_rhs(&d->prm, d->x, u, mass, tau, k1);
    }
    ends[0] = (double)events[0];
    ends[1] = (double)events[1];
    ends[2] = dt;
    for (j = 0; j < 3; ++j) {
        if (ends[j] > t0) {
            if (pamfmu_span(d, k1, u, mass, tau, ends[j] - t0) != 0) {
                return -1;
            }
            t0 = ends[j];
        }
    }
    for (i = 0; i < 4; ++i) d->k[i] = k1[i];
    d->k_mass = (double)mass;
    return 0;
}

/* forget what the adaptive integrator carries (a parameter or the state changed) */
static void pamfmu_forget(pamfmu_data_t *d)
{
    d->derived_mass = -1.0;
    d->derived_tau = -1.0;
    d->k_mass = -1.0;
    d->h_next = 0.0;
}

/* the constraints after a step: the engaged brake holds the trolley at z_held; the trolley
 * rests on the deflated end stop z = 0 (an impact there is inelastic) */
static void pamfmu_constrain(pamfmu_data_t *d, pam_real z_held)
{
    if (d->brake_in[0]) {
        d->x[1] = z_held;
        d->x[2] = PAM_R(0.0);
    }
    if (d->x[1] < PAM_R(0.0)) {
        d->x[1] = PAM_R(0.0);
        d->x[2] = d->x[2] > PAM_R(0.0) ? d->x[2] : PAM_R(0.0);
    }
}

PAMFMU_DEFINE_TABLES

/* a communication point this close to the FMU's time counts as equal to it [s] */
#define PAMFMU_TIME_TOL 1e-9

void pamfmu_model_defaults(pamfmu_data_t *d)
{
    memcpy(d->x, d->x0, sizeof d->x);
    d->time = 0.0;
    pamfmu_forget(d);
}

void pamfmu_model_changed(pamfmu_data_t *d, int kind)
{
    /* the carried right-hand side and derived constants hold for the parameters they were
     * computed with (the inputs are checked at each step) */
    if (kind == PAMFMU_TUNABLE || kind == PAMFMU_FIXED) {
        pamfmu_forget(d);
    }
}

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
    if (d->adaptive[0] && !(d->truth[3] >= PAM_R(1e-14) && d->truth[3] <= PAM_R(1e-3))) {
        snprintf(msg, PAMFMU_MSG_LEN, "truth.rtol must be in [1e-14, 1e-3]");
        return 1;
    }
    memcpy(d->x, d->x0, sizeof d->x);
    d->time = t0;
    pamfmu_forget(d);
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
    if (d->brake_in[0] || d->x[1] <= PAM_R(0.0)) {
        /* braked or on the end stop: RK4 steps of at most max_step_s, each constrained */
        const pam_real z_held = d->x[1];
        n_real = ceil(h / (double)d->truth[2] - 1e-9);
        n = n_real < 1.0 ? 1 : (long)n_real;
        hh = (pam_real)(h / (double)n);
        pamfmu_constrain(d, z_held);
        for (s = 0; s < n && h > 0.0; ++s) {
            pam_truth_rk4_step(&d->prm, d->x, d->in[0], d->in[1], d->truth[0], hh, xn);
            memcpy(d->x, xn, sizeof xn);
            pamfmu_constrain(d, z_held);
        }
        pamfmu_forget(d); /* the adaptive integrator's carried step does not hold here */
    } else if (d->adaptive[0]) {
        if (!(d->truth[3] >= PAM_R(1e-14) && d->truth[3] <= PAM_R(1e-3))) {
            snprintf(msg, PAMFMU_MSG_LEN, "truth.rtol must be in [1e-14, 1e-3]");
            return 1;
        }
        if (h > 0.0 && pamfmu_advance(d, h) != 0) {
            snprintf(msg, PAMFMU_MSG_LEN,
                     "the adaptive integration's step size collapsed at t = %.17g s (more than "
                     "%d steps in one span)", t, PAMFMU_MAX_STEPS);
            return 1;
        }
    } else {
        n_real = ceil(h / (double)d->truth[2] - 1e-9);
        n = n_real < 1.0 ? 1 : (long)n_real;
        hh = (pam_real)(h / (double)n);
        for (s = 0; s < n && h > 0.0; ++s) {
            pam_truth_rk4_step(&d->prm, d->x, d->in[0], d->in[1], d->truth[0], hh, xn);
            memcpy(d->x, xn, sizeof xn);
        }
    }
    if (d->x[1] < PAM_R(0.0)) { /* fell onto the end stop within the step */
        pamfmu_constrain(d, PAM_R(0.0));
        pamfmu_forget(d);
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
