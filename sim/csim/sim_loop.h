/*
 * sim_loop.h: the closed-loop harness against the model-consistent truth plant (sim_loop.c).
 */
#ifndef PAM_SIM_LOOP_H
#define PAM_SIM_LOOP_H

#include "harness.h"

/** Settings of the truth (SI) and its integrator's counters (pamgen.sim.simulate.TruthSettings). */
typedef struct {
    double spool_tau_s;
    double encoder_res_m; /* <= 0: the exact position */
    int substeps;
    int integrator; /* 0: substeps fixed RK4 steps per sample; 1: adaptive DP5(4) with rtol */
    double rtol;
    double n_steps, n_rejected, n_rhs; /* out: integrator counters, added to over the run */
} pam_sim_config_t;

/**
 * pam_hn_run against the truth with parameters truth, from x0 = p [Pa], z [m], zdot [m/s],
 * spool [V]; tc: its settings.  Returns pam_hn_run's count; res->plant_status -1 if the
 * adaptive step size collapsed.
 */
int pam_sim_run(const pam_params_t *ctrl, const pam_real *gains, const pam_params_t *truth,
                pam_sim_config_t *tc, const double x0[4], const pam_hn_config_t *cfg,
                const pam_hn_inputs_t *in, double *rec, pam_hn_result_t *res);

#endif /* PAM_SIM_LOOP_H */
