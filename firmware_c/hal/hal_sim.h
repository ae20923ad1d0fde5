/*
 * hal_sim.h: the simulated rig behind hal.h's sensor/actuator half (hal_sim.c), so the whole
 * firmware runs on the host and on the emulated target without hardware.
 */
#ifndef PAM_HAL_SIM_H
#define PAM_HAL_SIM_H

#include "pam_plant.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Plant integration steps (RK4) per sample period. */
#define PAM_HAL_SIM_SUBSTEPS 10
/** Valve spool time constant of the simulated rig [s]. */
#define PAM_HAL_SIM_SPOOL_TAU_S PAM_R(3e-3)

/**
 * Put the simulated rig at rest at z0_m [m] with mass_kg on it: pressure p0 + m g / A(z0)
 * (the equilibrium), velocity 0, spool at the valve's shifted zero (no flow), valve command =
 * the safe voltage. prm is the truth's parameter set (may differ from the controller's).
 */
void hal_sim_reset(const pam_params_t *prm, pam_real z0_m, pam_real mass_kg);

/**
 * Put the simulated rig at power-on at z0_m [m] with mass_kg on it: the muscle vented (ambient
 * pressure), the holding brake engaged (it holds the trolley where it is, any force), the spool
 * at the valve's shifted zero. The rig also rests on the deflated end stop z = 0.
 */
void hal_sim_reset_braked(const pam_params_t *prm, pam_real z0_m, pam_real mass_kg);

/** True rig state x = [p (Pa), z (m), zdot (m/s), u_spool (V)]. */
void hal_sim_state(pam_real x[PAM_N_TRUTH_STATES]);

#ifdef __cplusplus
}
#endif

#endif /* PAM_HAL_SIM_H */
