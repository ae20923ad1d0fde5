/*
 * startup_stubs.c: stand-ins for the start-up's symbolic kernel and for pam_ctrl_init, to test
 * the start-up runtime alone (tests/codegen/test_startup_runtime.py). The stub kernel hands over
 * when stub_handover is set (status DONE, a hold position and a recognisable controller state);
 * the stub init records the reference and brake flag it was given, writes a state of its own
 * and returns stub_init_refuse (its refusal bits); the stub governor init records the
 * reference and writes the governor's fields (200, 201, ...).
 */
#include <string.h>

#include "pam_startup.h"

int stub_handover = 0;
int stub_state_aliased = 0;
int stub_init_calls = 0;
unsigned int stub_init_refuse = 0u;
unsigned int stub_init_braked = 99u;
double stub_init_ref[PAM_N_REF];
int stub_gov_init_calls = 0;
double stub_gov_init_ref[PAM_N_REF];

void pam_kernel_startup_update(const pam_params_t *prm, const pam_gains_t *gains,
                               const pam_startup_config_t *cfg, const pam_startup_state_t *state,
                               const pam_meas_t *meas, pam_startup_state_t *state_next,
                               pam_startup_output_t *out, pam_real *status, pam_real *handover,
                               pam_state_t *ctrl_state)
{
    pam_real flat[PAM_N_STATE];
    int i;
    (void)prm;
    (void)gains;
    (void)cfg;
    (void)meas;
    stub_state_aliased = (const void *)state == (const void *)state_next;
    out->valve_V = PAM_R(0.25);
    out->z_hold_m = PAM_R(0.125);
    *status = stub_handover ? PAM_R(3.0) : PAM_R(2.0); /* DONE | BRAKE_ENGAGED, or the brake */
    *handover = stub_handover ? PAM_R(1.0) : PAM_R(0.0);
    for (i = 0; i < PAM_N_STATE; ++i) flat[i] = (pam_real)(100 + i);
    memcpy(ctrl_state, flat, sizeof flat);
}

unsigned int pam_ctrl_init(const pam_params_t *prm, const pam_gains_t *gains,
                           const pam_meas_t *meas, const pam_ref_t *ref, unsigned int braked,
                           pam_state_t *state)
{
    pam_real flat[PAM_N_STATE];
    int i;
    (void)prm;
    (void)gains;
    (void)meas;
    stub_init_calls += 1;
    stub_init_braked = braked;
    stub_init_ref[0] = (double)ref->z_m;
    stub_init_ref[1] = (double)ref->zdot_m_per_s;
    stub_init_ref[2] = (double)ref->zddot_m_per_s2;
    stub_init_ref[3] = (double)ref->zdddot_m_per_s3;
    for (i = 0; i < PAM_N_STATE; ++i) flat[i] = (pam_real)(-1);
    memcpy(state, flat, sizeof flat);
    return stub_init_refuse;
}

void pam_kernel_ref_governor_init(const pam_params_t *prm, const pam_gains_t *gains,
                                  const pam_meas_t *meas, const pam_ref_t *ref,
                                  pam_state_t *state)
{
    (void)prm;
    (void)gains;
    (void)meas;
    stub_gov_init_calls += 1;
    stub_gov_init_ref[0] = (double)ref->z_m;
    stub_gov_init_ref[1] = (double)ref->zdot_m_per_s;
    stub_gov_init_ref[2] = (double)ref->zddot_m_per_s2;
    stub_gov_init_ref[3] = (double)ref->zdddot_m_per_s3;
    state->z_gov_m = PAM_R(200.0);
    state->zdot_gov_m_per_s = PAM_R(201.0);
    state->zddot_gov_m_per_s2 = PAM_R(202.0);
    state->z_lowpass_m = PAM_R(203.0);
    state->zdot_lowpass_m_per_s = PAM_R(204.0);
    state->gov_blend = PAM_R(205.0);
    state->fit_time_s = PAM_R(206.0);
}
