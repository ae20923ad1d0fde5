/*
 * loop.c: the fixed-rate control loop (see loop.h).
 */
#include "loop.h"

#include "hal.h"

/* elapsed samples are saturated at +-2^20 (17 min at 1 kHz): the planner is at rest outside its
 * move, and a float keeps whole samples exact below 2^24, so the time stays exact and never
 * wraps however long the loop runs */
#define PAM_FW_TIME_SATURATION 1048576u

pam_real pam_fw_time_s(const pam_fw_t *fw, uint64_t tick)
{
    uint64_t d;
    pam_real sign = PAM_R(1.0);
    if (tick >= fw->start_tick) {
        d = tick - fw->start_tick;
    } else {
        d = fw->start_tick - tick;
        sign = PAM_R(-1.0);
    }
    if (d > PAM_FW_TIME_SATURATION) {
        d = PAM_FW_TIME_SATURATION;
    }
    return sign * (pam_real)(uint32_t)d * fw->prm->controller_sample_period_s;
}

void pam_fw_sample(pam_fw_t *fw)
{
    const int32_t counts = hal_encoder_read();
    fw->meas.z_m = (pam_real)counts * PAM_HAL_ENCODER_M_PER_COUNT;
    fw->meas.p_Pa = hal_pressure_read();
}

unsigned int pam_fw_compute(pam_fw_t *fw)
{
    pam_traj_eval(fw->plan, pam_fw_time_s(fw, fw->tick), &fw->ref);
    fw->status = pam_ctrl_step(fw->prm, fw->gains, &fw->state, &fw->meas, &fw->ref, &fw->out);
    return fw->status;
}

void pam_fw_actuate(pam_fw_t *fw)
{
    hal_valve_write(fw->out.valve_V);
}

unsigned int pam_fw_tick(pam_fw_t *fw)
{
    unsigned int status;
    pam_fw_sample(fw);
    status = pam_fw_compute(fw);
    pam_fw_actuate(fw);
    if ((status & PAM_STATUS_FAULT_MASK) != 0u) {
        ++fw->n_faults;
    }
    if ((status & PAM_STATUS_VALVE_SATURATED) != 0u) {
        ++fw->n_saturated;
    }
    ++fw->tick;
    return status;
}

void pam_fw_init(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                 const pam_fw_move_t *move)
{
    fw->prm = prm;
    fw->gains = gains;
    fw->start_tick = move->start_tick;
    fw->tick = 0u;
    fw->status = 0u;
    fw->n_faults = 0u;
    fw->n_saturated = 0u;
    pam_traj_plan(move->z0_m, move->z1_m, move->v_max_m_per_s, move->a_max_m_per_s2,
                  move->j_max_m_per_s3, fw->plan);
    pam_fw_sample(fw);
    pam_traj_eval(fw->plan, pam_fw_time_s(fw, 0u), &fw->ref);
    fw->start_status = pam_ctrl_init(prm, gains, &fw->meas, &fw->ref, 0u, &fw->state);
    fw->out.valve_V = prm->valve_safe_voltage_V;
    fw->out.force_cmd_N = PAM_R(0.0);
    fw->out.force_des_N = PAM_R(0.0);
    fw->out.pressure_des_Pa = PAM_R(0.0);
    fw->out.pressure_rate_cmd_Pa_per_s = PAM_R(0.0);
    fw->out.mass_flow_des_kg_per_s = PAM_R(0.0);
    fw->out.force_est_N = PAM_R(0.0);
    fw->out.dist_est_N = PAM_R(0.0);
    fw->out.vel_est_m_per_s = PAM_R(0.0);
}
