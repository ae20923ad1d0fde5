/*
 * hal_sim.c: sensor/actuator half of hal.h backed by the simulated rig: the generated truth
 * plant (pam_truth_rk4_step: eq. 15 with valve dead zone and shifted zero, volume, friction,
 * force, plus the valve spool lag and the actuator saturation).
 *
 * Timing: hal_valve_write() holds the command for one sample period and integrates the rig over
 * it (PAM_HAL_SIM_SUBSTEPS RK4 steps), so the next tick's reads see the rig one period later:
 * x[k+1] = Phi(x[k], u[k]), y[k] = h(x[k]). The holding brake (hal_brake_write, written before
 * the valve) holds the trolley where it is after each RK4 step; the trolley rests on the
 * deflated end stop z = 0 (an impact is inelastic). The encoder rounds to the nearest count (1 um);
 * the pressure sensor is ideal (no noise: PIL compares host and target runs sample by sample).
 *
 * This file is the only one of the firmware with mutable static state: it stands for the
 * hardware.
 */
#include "hal.h"
#include "hal_sim.h"

static const pam_params_t *sim_prm;
static pam_real sim_x[PAM_N_TRUTH_STATES];
static pam_real sim_mass_kg;
static pam_real sim_u_cmd_V;
static int sim_brake;

void hal_sim_reset(const pam_params_t *prm, pam_real z0_m, pam_real mass_kg)
{
    const pam_real *c = prm->muscle_area_coeffs;
    const pam_real area =
        c[0] + z0_m * (c[1] + z0_m * (c[2] + z0_m * (c[3] + z0_m * (c[4] + z0_m * c[5]))));
    sim_prm = prm;
    sim_mass_kg = mass_kg;
    sim_x[0] = prm->gas_ambient_pressure_Pa + mass_kg * prm->load_gravity_m_per_s2 / area;
    sim_x[1] = z0_m;
    sim_x[2] = PAM_R(0.0);
    sim_x[3] = prm->valve_zero_shift_V;
    sim_u_cmd_V = prm->valve_safe_voltage_V;
    sim_brake = 0;
}

void hal_sim_reset_braked(const pam_params_t *prm, pam_real z0_m, pam_real mass_kg)
{
    hal_sim_reset(prm, z0_m, mass_kg);
    sim_x[0] = prm->gas_ambient_pressure_Pa;
    sim_brake = 1;
}

void hal_brake_write(int engage)
{
    sim_brake = (engage != 0) ? 1 : 0;
}

void hal_sim_state(pam_real x[PAM_N_TRUTH_STATES])
{
    int i;
    for (i = 0; i < PAM_N_TRUTH_STATES; ++i) {
        x[i] = sim_x[i];
    }
}

int32_t hal_encoder_read(void)
{
    const pam_real counts = PAM_FLOOR(sim_x[1] / PAM_HAL_ENCODER_M_PER_COUNT + PAM_R(0.5));
    return (int32_t)counts;
}

pam_real hal_pressure_read(void)
{
    return sim_x[0];
}

void hal_valve_write(pam_real volts)
{
    const pam_real h = sim_prm->controller_sample_period_s / (pam_real)PAM_HAL_SIM_SUBSTEPS;
    pam_real next[PAM_N_TRUTH_STATES];
    int k, i;
    sim_u_cmd_V = volts;
    for (k = 0; k < PAM_HAL_SIM_SUBSTEPS; ++k) {
        const pam_real z_held = sim_x[1];
        pam_truth_rk4_step(sim_prm, sim_x, sim_u_cmd_V, sim_mass_kg, PAM_HAL_SIM_SPOOL_TAU_S, h,
                           next);
        for (i = 0; i < PAM_N_TRUTH_STATES; ++i) {
            sim_x[i] = next[i];
        }
        if (sim_brake != 0) { /* the brake takes whatever force: the trolley stays */
            sim_x[1] = z_held;
            sim_x[2] = PAM_R(0.0);
        }
        if (sim_x[1] < PAM_R(0.0)) { /* on the deflated end stop */
            sim_x[1] = PAM_R(0.0);
            sim_x[2] = sim_x[2] > PAM_R(0.0) ? sim_x[2] : PAM_R(0.0);
        }
    }
}
