/*
 * startup_runtime.c: the hand-written runtime of the generated start-up sequence (not symbolic).
 *
 * Real C, compiled and unit-tested on its own against the generated headers
 * (tests/codegen/test_startup_runtime.py). pamgen copies everything after the "runtime begins"
 * line into <prefix>_startup.c, with pam_/PAM_ replaced by the prefix of the run. The signature
 * is the one of codegen/startup_specs.py (startup_runtime_specs): generation fails if it differs.
 */
#include "pam_startup.h"

/* pamgen: runtime begins */
unsigned int pam_startup_step(const pam_params_t *prm, const pam_gains_t *gains,
                              const pam_startup_config_t *cfg, pam_startup_state_t *state,
                              const pam_meas_t *meas, pam_state_t *ctrl,
                              pam_startup_output_t *out)
{
    pam_real status = PAM_R(0.0);
    pam_real handover = PAM_R(0.0);
    pam_state_t bumpless;
    /* the state is updated in place: the kernel stores each field after its last read */
    pam_kernel_startup_update(prm, gains, cfg, state, meas, state, out, &status, &handover,
                              &bumpless);
    if (handover > PAM_R(0.5)) {
        pam_ref_t hold;
        unsigned int refused;
        hold.z_m = out->z_hold_m;
        hold.zdot_m_per_s = PAM_R(0.0);
        hold.zddot_m_per_s2 = PAM_R(0.0);
        hold.zdddot_m_per_s3 = PAM_R(0.0);
        /* the controller's own entry first (its checks of the hand-over: the brake is
         * released from the move on, so unbraked); then, started, the prior of a load that
         * has rested under closed loop: the force the model measures beyond the weight is the
         * model's error, so the disturbance estimate starts at it (bumpless); the reference
         * governor's part of the state starts as pam_ctrl_init starts it, at rest at the hold
         * position */
        refused = pam_ctrl_init(prm, gains, meas, &hold, 0u, ctrl);
        if (refused == 0u) {
            pam_kernel_ref_governor_init(prm, gains, meas, &hold, &bumpless);
            *ctrl = bumpless;
        } else {
            /* a refusal stops the sequence (latched); *ctrl keeps the not-started state */
            state->phase = (pam_real)PAM_STARTUP_PHASE_FAULT;
            state->phase_samples = PAM_R(0.0);
            state->faults += (pam_real)PAM_STARTUP_FAULT_REFUSED;
            out->phase = state->phase;
            out->valve_V = prm->valve_safe_voltage_V;
            out->brake = (cfg->brake_fitted > PAM_R(0.5)) ? PAM_R(1.0) : PAM_R(0.0);
            out->pressure_des_Pa = PAM_R(0.0);
            out->force_des_N = PAM_R(0.0);
            status = state->faults;
            if (out->brake > PAM_R(0.5)) {
                status += (pam_real)PAM_STARTUP_BRAKE_ENGAGED;
            }
        }
    }
    return (unsigned int)status;
}
