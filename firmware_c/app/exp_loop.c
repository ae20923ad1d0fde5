/*
 * exp_loop.c: the fixed-rate loop of the identification experiments (see exp_loop.h).
 */
#include "exp_loop.h"

#include "hal.h"

uint32_t pam_fw_exp_init(pam_fw_exp_t *fw, const pam_params_t *prm, uint32_t first_step)
{
    fw->prm = prm;
    fw->head = 0u;
    fw->count = 0u;
    fw->max_count = 0u;
    fw->n_dropped = 0u;
    fw->n_sent = 0u;
    fw->asked = PAM_EXP_ASK_NONE;
    fw->in.operator_answer = 0;
    return pam_exp_init(prm, first_step, &fw->st);
}

static void pam_fw_exp_queue(pam_fw_exp_t *fw, const uint8_t *bytes, uint32_t n)
{
    uint32_t i;
    if ((fw->count + n) > PAM_FW_EXP_QUEUE) { /* whole records or none: the reader resyncs */
        fw->n_dropped += n;
    } else {
        for (i = 0u; i < n; ++i) {
            fw->queue[(fw->head + fw->count + i) % PAM_FW_EXP_QUEUE] = bytes[i];
        }
        fw->count += n;
        if (fw->count > fw->max_count) {
            fw->max_count = fw->count;
        }
    }
}

uint32_t pam_fw_exp_drain(pam_fw_exp_t *fw)
{
    while (fw->count > 0u) {
        const uint32_t run = ((fw->head + fw->count) > PAM_FW_EXP_QUEUE)
                                 ? (PAM_FW_EXP_QUEUE - fw->head)
                                 : fw->count;
        const uint32_t took = hal_log_write(&fw->queue[fw->head], run);
        fw->head = (fw->head + took) % PAM_FW_EXP_QUEUE;
        fw->count -= took;
        fw->n_sent += took;
        if (took < run) {
            break; /* the sink is full for this period */
        }
    }
    return fw->count;
}

uint32_t pam_fw_exp_tick(pam_fw_exp_t *fw)
{
    const int32_t counts = hal_encoder_read();
    fw->in.z_m = (pam_real)counts * PAM_HAL_ENCODER_M_PER_COUNT;
    fw->in.p_Pa = hal_pressure_read();
    fw->in.operator_answer = (fw->asked != PAM_EXP_ASK_NONE) ? hal_operator_poll(fw->asked) : 0;
    (void)pam_exp_step(fw->prm, &fw->st, &fw->in, &fw->out);
    hal_valve_write(fw->out.valve_V);
    if (fw->out.ask != fw->asked) {
        fw->asked = fw->out.ask;
        if (fw->asked != PAM_EXP_ASK_NONE) {
            hal_operator_request(fw->asked, fw->out.ask_value, pam_exp_ask_text(fw->asked));
        }
    }
    pam_fw_exp_queue(fw, fw->out.log, fw->out.n_log);
    (void)pam_fw_exp_drain(fw);
    return fw->out.result;
}
