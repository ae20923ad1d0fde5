/*
 * sim_loop.c: the model-consistent truth plant as a plant of the closed-loop harness
 * (harness.h), and pam_sim_run, the loop against it (pamgen simulate, the event runs, the
 * loop-breaking sweep).
 *
 * The truth (eq. 15 plus valve-spool lag, the generated pam_truth_* functions) is integrated
 * over each sample with the command held, either adaptively (cfg->integrator == 1: the
 * generated Dormand-Prince 5(4) step pam_truth_dp54_step under the step-size control of
 * pam_sim_advance, the same algorithm as pamgen.model.truth.integrator) or with cfg->substeps
 * fixed RK4 steps (pam_truth_rk4_step); the encoder is rounded to cfg->encoder_res_m (<= 0:
 * the exact position) and the sample's pressure noise is added.  It instantiates the harness's
 * loop (harness_loop.h) for this plant.  Hand-written harness (not generated): it sequences
 * generated functions.
 */
#include <math.h>
#include <stddef.h>

#include "pam_plant.h"
#include "sim_loop.h"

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

/* the truth as the harness's plant (harness.h) */
typedef struct {
    const pam_params_t *prm;
    pam_sim_config_t *cfg;
    pam_sim_integ_t integ;
    pam_real x[4];
    double q; /* encoder count, m (cfg->encoder_res_m) */
} pam_hn_plant_t;

#define PAM_HN_N_OWN 0 /* no columns of its own */
#define PAM_HN_HAS_BRAKE 0 /* the model-consistent truth has no brake (nor end stop) */

static void pam_hn_set_brake(pam_hn_plant_t *s, int engaged)
{
    (void)s;
    (void)engaged;
}

static void pam_hn_read(const pam_hn_plant_t *s, double noise_Pa, double *z_m, double *p_Pa)
{
    const double q = s->q;
    *z_m = q > 0.0 ? (double)(pam_real)(q * floor((double)s->x[1] / q + 0.5)) : (double)s->x[1];
    *p_Pa = (double)(s->x[0] + (pam_real)noise_Pa);
}

static void pam_hn_truth(const pam_hn_plant_t *s, double x4[4], double *own)
{
    int i;
    (void)own;
    for (i = 0; i < 4; ++i) x4[i] = (double)s->x[i];
}

static int pam_hn_advance(pam_hn_plant_t *s, double u_V, double mass_kg, double dt_s)
{
    pam_sim_config_t *cfg = s->cfg;
    const pam_real u = (pam_real)u_V, mass = (pam_real)mass_kg, tau = (pam_real)cfg->spool_tau_s;
    pam_real xn[4], h;
    int i, k;
    if (cfg->integrator == 1) {
        return pam_sim_advance(s->prm, &s->integ, s->x, u, mass, tau, dt_s, cfg);
    }
    h = (pam_real)(dt_s / (double)cfg->substeps);
    for (k = 0; k < cfg->substeps; ++k) {
        pam_truth_rk4_step(s->prm, s->x, u, mass, tau, h, xn);
        for (i = 0; i < 4; ++i) s->x[i] = xn[i];
    }
    cfg->n_steps += (double)cfg->substeps;
    cfg->n_rhs += 4.0 * (double)cfg->substeps;
    return 0;
}

static double pam_hn_rhs_count(const pam_hn_plant_t *s) { return s->cfg->n_rhs; }

#include "harness_loop.h"

int pam_sim_run(const pam_params_t *ctrl, const pam_real *gains, const pam_params_t *truth,
                pam_sim_config_t *tc, const double x0[4], const pam_hn_config_t *cfg,
                const pam_hn_inputs_t *in, double *rec, pam_hn_result_t *res)
{
    pam_hn_plant_t s;
    int i;
    s.prm = truth;
    s.cfg = tc;
    s.q = tc->encoder_res_m;
    s.integ.derived_mass = -1.0;
    s.integ.k_mass = -1.0;
    s.integ.h = 0.0;
    for (i = 0; i < 4; ++i) s.x[i] = (pam_real)x0[i];
    return pam_hn_run(ctrl, gains, &s, cfg, in, rec, res);
}
