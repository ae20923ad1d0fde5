/*
 * rig_loop.c: the independent truth plant (pam_rig.c) as a plant of the closed-loop harness
 * (sim/csim/harness.h), and pam_rig_loop_run, the loop against it.
 *
 * Sensors: pam_rig_measure (encoder round or floor, the lagged pressure sensor with its offset,
 * the sample's noise); advance: pam_rig_advance_braked over the sample with the command the
 * valve receives (the harness delays it by the plant's samples of delay) and the brake the
 * start-up commands (the plant's end stop and holding brake: pam_rig.h).  Its own record columns
 * are PAM_RIG_LOOP_COLUMNS (checked by pamgen.sim.rig_loop).  It instantiates the harness's
 * loop (harness_loop.h) for this plant.  Hand-written harness, not generated.
 */
#include <stddef.h>

#include "harness.h"
#include "pam_rig.h"

/* the plant's own columns: X(name, state index) */
#define PAM_RIG_LOOP_COLUMNS(X) X(hys_state, 5) X(p_sensor_state_Pa, 6) X(spool_rate_V_per_s, 4)

#define RL_NAME(name, i) #name ","
#define RL_COUNT(name, i) +1
#define RL_PUT(name, i) own[n++] = r->x[i];

/* the plant as the harness's plant (harness.h) */
typedef struct {
    pam_rig_t rig;
    pam_rig_integ_t integ;
    double x[PAM_RIG_NX];
    int braked; /* the holding brake over the next advance */
} pam_hn_plant_t;

#define PAM_HN_HAS_BRAKE 1

static void pam_hn_set_brake(pam_hn_plant_t *r, int engaged) { r->braked = engaged; }

#define PAM_HN_N_OWN (0 PAM_RIG_LOOP_COLUMNS(RL_COUNT))

static void pam_hn_read(const pam_hn_plant_t *r, double noise_Pa, double *z_m, double *p_Pa)
{
    pam_rig_measure(&r->rig, r->x, noise_Pa, z_m, p_Pa);
}

static void pam_hn_truth(const pam_hn_plant_t *r, double x4[4], double *own)
{
    int i, n = 0;
    for (i = 0; i < 4; ++i) x4[i] = r->x[i]; /* p, z, zdot, spool: the states' order */
    if (own != NULL) {
        PAM_RIG_LOOP_COLUMNS(RL_PUT)
    }
}

static int pam_hn_advance(pam_hn_plant_t *r, double u_V, double mass_kg, double dt_s)
{
    return pam_rig_advance_braked(&r->rig, r->x, u_V, mass_kg, r->braked, dt_s, &r->integ);
}

static double pam_hn_rhs_count(const pam_hn_plant_t *r) { return (double)r->integ.n_rhs; }

#include "harness_loop.h"

const char *pam_rig_loop_columns(void);
int pam_rig_loop_run(const pam_params_t *ctrl, const pam_real *gains,
                     const pam_rig_params_t *truth, const double x0[PAM_RIG_NX],
                     const pam_hn_config_t *cfg, const pam_hn_inputs_t *in, double *rec,
                     pam_hn_result_t *res);

const char *pam_rig_loop_columns(void) { return PAM_RIG_LOOP_COLUMNS(RL_NAME); }

/* The harness against the plant truth from x0; res->plant_status: PAM_RIG_OK or the
 * pam_rig_advance error that ended the run. */
int pam_rig_loop_run(const pam_params_t *ctrl, const pam_real *gains,
                     const pam_rig_params_t *truth, const double x0[PAM_RIG_NX],
                     const pam_hn_config_t *cfg, const pam_hn_inputs_t *in, double *rec,
                     pam_hn_result_t *res)
{
    pam_hn_plant_t r;
    int i;
    pam_rig_prepare(truth, &r.rig);
    pam_rig_integ_init(0.25 * cfg->sample_period_s, &r.integ);
    for (i = 0; i < PAM_RIG_NX; ++i) r.x[i] = x0[i];
    r.braked = 0;
    return pam_hn_run(ctrl, gains, &r, cfg, in, rec, res);
}
