/*
 * controller_runtime.c: the hand-written runtime of the generated controller (not symbolic).
 *
 * Real C, compiled and unit-tested on its own against the generated headers
 * (tests/codegen/test_runtime_c.py). pamgen copies everything after the "runtime begins" line into
 * <prefix>_controller.c, with pam_/PAM_ replaced by the prefix of the run. The signatures are
 * the ones of codegen/specs.py (runtime_specs): generation fails if they differ.
 */
#include "pam_controller.h"

/* pamgen: runtime begins */
pam_real pam_equilibrium_pressure(const pam_params_t *prm, pam_real z_m, pam_real mass_kg)
{
    pam_real p_Pa;
    pam_kernel_equilibrium_pressure(prm, z_m, mass_kg, &p_Pa);
    return p_Pa;
}

unsigned int pam_ctrl_init(const pam_params_t *prm, const pam_gains_t *gains,
                           const pam_meas_t *meas, const pam_ref_t *ref, unsigned int braked,
                           pam_state_t *state)
{
    pam_real status;
    pam_kernel_ctrl_init(prm, gains, meas, ref, (braked != 0u) ? PAM_R(1.0) : PAM_R(0.0), state,
                         &status);
    return (unsigned int)status;
}

unsigned int pam_ctrl_ack(const pam_params_t *prm, const pam_gains_t *gains, pam_state_t *state,
                          const pam_meas_t *meas, const pam_ref_t *ref, unsigned int braked)
{
    pam_real status;
    /* the state is updated in place: the kernel stores each field after its last read */
    pam_kernel_ctrl_ack(prm, gains, state, meas, ref, (braked != 0u) ? PAM_R(1.0) : PAM_R(0.0),
                        state, &status);
    return (unsigned int)status;
}

/* the kernels inlined here where the compiler can be told to (PAM_FLATTEN, pam_types.h) */
PAM_FLATTEN
unsigned int pam_ctrl_step(const pam_params_t *prm, const pam_gains_t *gains,
                           pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                           pam_output_t *out)
{
    pam_ref_t ref_gov;
    pam_real valve_flow[PAM_N_VALVE_FLOW];
    pam_real e_V;
    pam_real status;
    pam_real direct;
    unsigned int bits;
    if (state->sup_mode == PAM_SUP_MODE_NOT_STARTED) {
        /* pam_ctrl_init refused: the safe voltage, the brake, the state kept, until an init
         * or an ack succeeds (neither kernel is called) */
        bits = PAM_STATUS_SAFE_STOP | PAM_STATUS_BRAKE_REQUEST;
        bits |= (state->p_fault != PAM_R(0.0)) ? PAM_STATUS_P_FAULT : 0u;
        bits |= (state->z_fault != PAM_R(0.0)) ? PAM_STATUS_Z_FAULT : 0u;
        out->valve_V = prm->valve_safe_voltage_V;
        state->u_cmd_V = out->valve_V;
        out->force_cmd_N = PAM_R(0.0);
        out->force_des_N = PAM_R(0.0);
        out->pressure_des_Pa = PAM_R(0.0);
        out->pressure_rate_cmd_Pa_per_s = PAM_R(0.0);
        out->mass_flow_des_kg_per_s = PAM_R(0.0);
        out->force_est_N = PAM_R(0.0);
        out->dist_est_N = PAM_R(0.0);
        out->vel_est_m_per_s = PAM_R(0.0);
    } else {
        /* the valve's flow at the measured pressure, once: the governor's envelope and the
         * law's flow limits (while it accepts the reading) */
        pam_kernel_valve_flow(prm, gains, meas, valve_flow);
        if (state->sup_mode != PAM_SUP_MODE_TRACKING) {
            /* a safe stop or hold runs and the law ignores the caller's reference: the governor
             * rests at the stop's reference (restarted there, its init checks it), and that rest
             * is the governed reference; its step is not run, its work would be discarded.
             * Tracking, once resumed, joins the caller's reference from where the stop left the
             * load, within the envelope */
            ref_gov.z_m = state->z_ref_prev_m;
            ref_gov.zdot_m_per_s = PAM_R(0.0);
            ref_gov.zddot_m_per_s2 = PAM_R(0.0);
            ref_gov.zdddot_m_per_s3 = PAM_R(0.0);
            pam_kernel_ref_governor_init(prm, gains, meas, &ref_gov, state);
            ref_gov.z_m = state->z_gov_m;
            ref_gov.zdot_m_per_s = state->zdot_gov_m_per_s;
            ref_gov.zddot_m_per_s2 = state->zddot_gov_m_per_s2;
            if (!((PAM_FABS(ref->z_m) <= PAM_R(1e30)) &&
                  (PAM_FABS(ref->zdot_m_per_s) <= PAM_R(1e30)) &&
                  (PAM_FABS(ref->zddot_m_per_s2) <= PAM_R(1e30)) &&
                  (PAM_FABS(ref->zdddot_m_per_s3) <= PAM_R(1e30)))) {
                /* a non-finite sample is passed on, as the governor passes it: the law reports
                 * FAULT_REF where it reads it (the sample its mode returns to tracking in) */
                ref_gov = *ref;
            }
            status = PAM_R(0.0);
        } else {
            /* the state is updated in place: each kernel stores each of its fields after its last
             * read; the governor's fields and the law's are apart.  Where the governor is idle
             * it passes the caller's sample and keeps its state (its step's outputs there, as
             * numbers); at another sample at rest where the governed sample rests its outputs
             * are its at-rest kernel's (the same values): neither needs its envelope, its tests
             * or its tracker */
            pam_real idle;
            pam_kernel_ref_governor_idle(prm, gains, state, ref, &idle);
            if (idle != PAM_R(0.0)) {
                ref_gov = *ref;
                status = PAM_R(0.0);
            } else {
                pam_real rest;
                pam_kernel_ref_governor_rest(prm, gains, state, ref, &rest);
                if (rest != PAM_R(0.0)) {
                    pam_kernel_ref_governor_at_rest(prm, state, ref, &ref_gov, state, &status);
                } else {
                    pam_kernel_ref_governor(prm, gains, state, meas, ref, valve_flow, &ref_gov,
                                            state, &status);
                }
            }
        }
        bits = (unsigned int)status;
        /* out->valve_V holds the law's direct voltage until pam_kernel_ctrl_output, which takes it
         * by value, writes the set-point there (one variable less in this frame) */
        pam_kernel_ctrl_update(prm, gains, state, meas, &ref_gov, valve_flow, &e_V, state, out,
                               &status, &direct, &out->valve_V);
        /* both may report STATE_RESET: the bits are or-ed (exact small integers in any precision);
         * REF_LIMITED only while the law tracks: during SAFE_STOP nothing is governed */
        bits |= (unsigned int)status;
        if ((bits & PAM_STATUS_SAFE_STOP) != 0u) {
            bits &= ~PAM_STATUS_REF_LIMITED;
        }
        pam_kernel_ctrl_output(prm, gains, e_V, (pam_real)bits, direct,
                               out->valve_V, &out->valve_V, &status);
        /* the next sample's pressure prediction takes the flow of the spool driven by this
         * command */
        state->u_cmd_V = out->valve_V;
        bits = (unsigned int)status;
    }
    return bits;
}
