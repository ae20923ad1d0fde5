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

/* one sample of the start-up sequence; at the hand-over, the move is planned from where the
 * start-up handed over and the controller runs from this sample on */
static unsigned int pam_fw_startup(pam_fw_t *fw)
{
    const pam_fw_move_t *mv = &fw->move;
    fw->su_status = pam_startup_step(fw->prm, fw->gains, &fw->su_cfg, &fw->su, &fw->meas,
                                     &fw->state, &fw->su_out);
    fw->out.valve_V = fw->su_out.valve_V;
    fw->brake = (fw->su_out.brake > PAM_R(0.5)) ? 1 : 0;
    if ((fw->su_status & PAM_STARTUP_FAULT_MASK) != 0u) {
        fw->phase = PAM_FW_STOPPED; /* also a hand-over pam_ctrl_init refused: FAULT_REFUSED */
    } else if ((fw->su_status & PAM_STARTUP_DONE) != 0u) {
        pam_traj_plan(fw->su_out.z_hold_m, mv->z1_m, mv->v_max_m_per_s, mv->a_max_m_per_s2,
                      mv->j_max_m_per_s3, fw->plan);
        fw->start_tick = fw->tick + mv->start_tick;
        fw->handover_tick = fw->tick;
        fw->brake = 0;
        fw->phase = PAM_FW_RUN;
    } else {
        /* the start-up goes on */
    }
    return fw->su_status;
}

unsigned int pam_fw_compute(pam_fw_t *fw)
{
    unsigned int status;
    if (fw->phase == PAM_FW_STARTUP) {
        (void)pam_fw_startup(fw); /* at the hand-over the controller runs in this sample */
    }
    if (fw->phase == PAM_FW_RUN) {
        pam_traj_eval(fw->plan, pam_fw_time_s(fw, fw->tick), &fw->ref);
        fw->status = pam_ctrl_step(fw->prm, fw->gains, &fw->state, &fw->meas, &fw->ref,
                                   &fw->out);
        status = fw->status;
        /* the one brake output: the controller's request from the hand-over on (a safe stop at
         * rest, a refused start); released otherwise */
        fw->brake = ((status & PAM_STATUS_BRAKE_REQUEST) != 0u) ? 1 : 0;
    } else {
        if (fw->phase == PAM_FW_STOPPED) {
            fw->out.valve_V = fw->prm->valve_safe_voltage_V;
            fw->brake = 1;
        }
        status = fw->su_status;
    }
    return status;
}

void pam_fw_actuate(pam_fw_t *fw)
{
    hal_brake_write(fw->brake);
    hal_valve_write(fw->out.valve_V);
}

unsigned int pam_fw_tick(pam_fw_t *fw)
{
    unsigned int status;
    int controlled;
    pam_fw_sample(fw);
    status = pam_fw_compute(fw);
    pam_fw_actuate(fw);
    controlled = (fw->phase == PAM_FW_RUN) ? 1 : 0; /* the status bits are the controller's */
    if ((controlled != 0) && ((status & PAM_STATUS_FAULT_MASK) != 0u)) {
        ++fw->n_faults;
    }
    if ((controlled != 0) && ((status & PAM_STATUS_VALVE_SATURATED) != 0u)) {
        ++fw->n_saturated;
    }
    ++fw->tick;
    return status;
}

static void pam_fw_common(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                          const pam_fw_move_t *move)
{
    fw->prm = prm;
    fw->gains = gains;
    fw->move = *move;
    fw->start_tick = move->start_tick;
    fw->tick = 0u;
    fw->status = 0u;
    fw->n_faults = 0u;
    fw->n_saturated = 0u;
    fw->phase = PAM_FW_RUN;
    fw->brake = 0;
    fw->su_status = 0u;
    fw->handover_tick = 0u;
    fw->start_status = 0u;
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

void pam_fw_init(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                 const pam_fw_move_t *move)
{
    pam_fw_common(fw, prm, gains, move);
    pam_traj_plan(move->z0_m, move->z1_m, move->v_max_m_per_s, move->a_max_m_per_s2,
                  move->j_max_m_per_s3, fw->plan);
    pam_fw_sample(fw);
    pam_traj_eval(fw->plan, pam_fw_time_s(fw, 0u), &fw->ref);
    /* unbraked: the load floats on the muscle, so its pressure must hold it */
    fw->start_status = pam_ctrl_init(prm, gains, &fw->meas, &fw->ref, 0u, &fw->state);
}

void pam_fw_init_startup(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                         const pam_fw_move_t *move, const pam_startup_config_t *cfg)
{
    pam_fw_common(fw, prm, gains, move);
    fw->su_cfg = *cfg;
    pam_startup_init(prm, &fw->su);
    fw->phase = PAM_FW_STARTUP;
    fw->brake = (cfg->brake_fitted > PAM_R(0.5)) ? 1 : 0; /* held until the first tick */
    /* a plan that holds the position until the hand-over replans it */
    pam_traj_plan(move->z0_m, move->z0_m, move->v_max_m_per_s, move->a_max_m_per_s2,
                  move->j_max_m_per_s3, fw->plan);
}
