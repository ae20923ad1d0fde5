/*
 * runtime_stubs.c: stand-ins for the symbolic kernels, to test the runtime C alone
 * (tests/codegen/test_runtime_c.py). They record what the runtime passes and return chosen values.
 */
#include "pam_controller.h"

int stub_calls = 0;
int stub_state_aliased = 0;
int stub_gov_state_aliased = 0;
double stub_update_ref_z = 0.0;
double stub_update_status = 6.0;
double stub_gov_init_ref_z = -1.0;
int stub_gov_init_calls = 0;
int stub_flow_calls = 0;
double stub_gov_flow = 0.0;
double stub_update_flow = 0.0;
double stub_gov_rest = 0.0;
double stub_gov_idle = 0.0;
int stub_idle_calls = 0;
int stub_rest_calls = 0;
int stub_at_rest_calls = 0;
int stub_at_rest_aliased = 0;

void pam_kernel_valve_flow(const pam_params_t *prm, const pam_gains_t *gains,
                           const pam_meas_t *meas, pam_real valve_flow[PAM_N_VALVE_FLOW])
{
    (void)prm;
    (void)gains;
    stub_flow_calls += 1;
    valve_flow[0] = meas->p_Pa + PAM_R(0.5);
    valve_flow[1] = PAM_R(-0.25);
}

void pam_kernel_ref_governor(const pam_params_t *prm, const pam_gains_t *gains,
                             const pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                             const pam_real valve_flow[PAM_N_VALVE_FLOW], pam_ref_t *ref_gov,
                             pam_state_t *state_next, pam_real *status)
{
    (void)prm;
    (void)gains;
    (void)meas;
    stub_calls += 1;
    stub_gov_flow = (double)valve_flow[0] + (double)valve_flow[1];
    stub_gov_state_aliased = (const void *)state == (const void *)state_next;
    ref_gov->z_m = ref->z_m + PAM_R(0.125);
    ref_gov->zdot_m_per_s = PAM_R(0.0);
    ref_gov->zddot_m_per_s2 = PAM_R(0.0);
    ref_gov->zdddot_m_per_s3 = PAM_R(0.0);
    *status = PAM_R(32768.0);
}

void pam_kernel_ref_governor_rest(const pam_params_t *prm, const pam_gains_t *gains,
                                  const pam_state_t *state, const pam_ref_t *ref, pam_real *rest)
{
    (void)prm;
    (void)gains;
    (void)state;
    (void)ref;
    stub_rest_calls += 1;
    *rest = (pam_real)stub_gov_rest;
}

void pam_kernel_ref_governor_idle(const pam_params_t *prm, const pam_gains_t *gains,
                                  const pam_state_t *state, const pam_ref_t *ref, pam_real *idle)
{
    (void)prm;
    (void)gains;
    (void)state;
    (void)ref;
    stub_idle_calls += 1;
    *idle = (pam_real)stub_gov_idle;
}

void pam_kernel_ref_governor_at_rest(const pam_params_t *prm, const pam_state_t *state,
                                     const pam_ref_t *ref, pam_ref_t *ref_gov,
                                     pam_state_t *state_next, pam_real *status)
{
    (void)prm;
    stub_at_rest_calls += 1;
    stub_at_rest_aliased = (const void *)state == (const void *)state_next;
    state_next->fit_time_s = state->fit_time_s + PAM_R(0.25);
    ref_gov->z_m = ref->z_m + PAM_R(0.5);
    ref_gov->zdot_m_per_s = PAM_R(0.0);
    ref_gov->zddot_m_per_s2 = PAM_R(0.0);
    ref_gov->zdddot_m_per_s3 = PAM_R(0.0);
    *status = PAM_R(0.0);
}

void pam_kernel_ref_governor_init(const pam_params_t *prm, const pam_gains_t *gains,
                                  const pam_meas_t *meas, const pam_ref_t *ref, pam_state_t *state)
{
    (void)prm;
    (void)gains;
    (void)meas;
    stub_gov_init_calls += 1;
    stub_gov_init_ref_z = (double)ref->z_m;
    state->z_gov_m = ref->z_m + ref->zdot_m_per_s + ref->zddot_m_per_s2 + ref->zdddot_m_per_s3;
}

void pam_kernel_ctrl_update(const pam_params_t *prm, const pam_gains_t *gains,
                            const pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                            const pam_real valve_flow[PAM_N_VALVE_FLOW],
                            pam_real *e_V, pam_state_t *state_next,
                            pam_output_t *out, pam_real *status, pam_real *direct,
                            pam_real *u_direct)
{
    (void)prm;
    (void)gains;
    (void)meas;
    (void)out;
    stub_calls += 1;
    stub_update_flow = (double)valve_flow[0] + (double)valve_flow[1];
    stub_update_ref_z = (double)ref->z_m;
    stub_state_aliased = (const void *)state == (const void *)state_next;
    *e_V = PAM_R(1.25);
    *status = (pam_real)stub_update_status;
    *direct = PAM_R(0.0);
    *u_direct = PAM_R(9.0);
}

void pam_kernel_ctrl_output(const pam_params_t *prm, const pam_gains_t *gains, pam_real e_V,
                            pam_real status_in, pam_real direct, pam_real u_direct,
                            pam_real *valve_V, pam_real *status_out)
{
    (void)prm;
    (void)gains;
    (void)direct;
    stub_calls += 1;
    *valve_V = e_V + u_direct;
    *status_out = status_in + PAM_R(1.0);
}

void pam_kernel_equilibrium_pressure(const pam_params_t *prm, pam_real z_m, pam_real mass_kg,
                                     pam_real *p_Pa)
{
    (void)prm;
    *p_Pa = z_m * PAM_R(1000.0) + mass_kg;
}

/* the start-up kernels: the status is the braked flag plus 2 (init) or 4 (ack), so the test
 * sees what the runtime passed and that it returns the kernel's status */
int stub_ack_aliased = 0;

void pam_kernel_ctrl_init(const pam_params_t *prm, const pam_gains_t *gains,
                          const pam_meas_t *meas, const pam_ref_t *ref, pam_real braked,
                          pam_state_t *state, pam_real *status)
{
    (void)prm;
    (void)gains;
    (void)ref;
    state->z_err_hat_m = meas->z_m;
    *status = braked + PAM_R(2.0);
}

void pam_kernel_ctrl_ack(const pam_params_t *prm, const pam_gains_t *gains,
                         const pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                         pam_real braked, pam_state_t *state_next, pam_real *status)
{
    (void)prm;
    (void)gains;
    (void)meas;
    (void)ref;
    stub_ack_aliased = (const void *)state == (const void *)state_next;
    *status = braked + PAM_R(4.0);
}
