/*
 * exp_loop.h: the fixed-rate loop of the identification experiments, written against hal.h and
 * the sequencer of `pamgen experiments` (<prefix>_experiments.h). One call of pam_fw_exp_tick()
 * per sample period:
 *
 *     read encoder and pressure, poll the operator -> pam_exp_step -> write the valve voltage
 *     -> queue the log records -> hand the queue to the log sink (hal_log_write)
 *
 * The queue absorbs what the sink cannot take at once (a 115,200-baud UART takes 11.5 bytes per
 * millisecond); a sample whose records do not fit is dropped whole and counted, and the
 * records' sequence numbers show the gap to the reader (pamgen log2data). All state lives in a
 * caller-owned pam_fw_exp_t.
 */
#ifndef PAM_FW_EXP_LOOP_H
#define PAM_FW_EXP_LOOP_H

#include <stdint.h>

#include "pam_experiments.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Log bytes the loop queues for a slow sink [bytes]. */
#define PAM_FW_EXP_QUEUE 4096u

typedef struct {
    const pam_params_t *prm;
    pam_exp_state_t st;        /**< the sequencer's state */
    pam_exp_input_t in;        /**< sensors and operator answer of the last sample */
    pam_exp_output_t out;      /**< its output */
    uint8_t queue[PAM_FW_EXP_QUEUE]; /**< log bytes not yet taken by the sink (a ring) */
    uint32_t head;             /**< index of the oldest queued byte */
    uint32_t count;            /**< queued bytes */
    uint32_t max_count;        /**< most bytes ever queued */
    uint32_t n_dropped;        /**< bytes dropped because the queue was full */
    uint32_t n_sent;           /**< bytes the sink took */
    uint32_t asked;            /**< the operator step shown (PAM_EXP_ASK_NONE: none) */
} pam_fw_exp_t;

/** Start the program at first_step (0, or pam_exp_first_step(experiment) to resume). */
uint32_t pam_fw_exp_init(pam_fw_exp_t *fw, const pam_params_t *prm, uint32_t first_step);

/** One sample: sensors and operator, sequencer, valve, log. Returns the sequencer's result. */
uint32_t pam_fw_exp_tick(pam_fw_exp_t *fw);

/** Offer the queued log bytes to the sink once more; returns the bytes still queued. */
uint32_t pam_fw_exp_drain(pam_fw_exp_t *fw);

#ifdef __cplusplus
}
#endif

#endif /* PAM_FW_EXP_LOOP_H */
