/*
 * loop.h: the fixed-rate control loop of the firmware, written against hal.h and the generated
 * controller (pam_traj, pam_controller, pam_startup). One call of pam_fw_tick() per sample
 * period:
 *
 *     read encoder and pressure
 *     -> from power-on (pam_fw_init_startup): pam_startup_step until it hands over
 *     -> then: reference at t = (tick - move start) * Ts -> pam_ctrl_step
 *     -> write the brake (the start-up's command until the hand-over, the controller's
 *        PAM_STATUS_BRAKE_REQUEST after it) and the valve voltage
 *
 * All state lives in a caller-owned pam_fw_t (no hidden statics): a port may run the tick from
 * an interrupt (cortex_m4) or a thread (posix).
 */
#ifndef PAM_FW_LOOP_H
#define PAM_FW_LOOP_H

#include <stdint.h>

#include "pam_startup.h"
#include "pam_traj.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A point-to-point move started at a given time (the fig5 scenario: see fig5.h). */
typedef struct {
    pam_real z0_m;           /**< start position [m] */
    pam_real z1_m;           /**< end position [m] */
    pam_real v_max_m_per_s;  /**< velocity limit [m/s] */
    pam_real a_max_m_per_s2; /**< acceleration limit [m/s^2] */
    pam_real j_max_m_per_s3; /**< jerk limit [m/s^3] */
    uint32_t start_tick;     /**< sample at which the move starts */
} pam_fw_move_t;

/** What the loop runs in the present sample (pam_fw_t.phase). */
#define PAM_FW_RUN 0     /**< the controller (pam_ctrl_step) */
#define PAM_FW_STARTUP 1 /**< the start-up sequence (pam_startup_step), until it hands over */
#define PAM_FW_STOPPED 2 /**< the start-up stopped on a fault: safe voltage, brake engaged */

typedef struct {
    const pam_params_t *prm;
    const pam_gains_t *gains;
    pam_real plan[PAM_N_PLAN];
    uint64_t start_tick;
    uint64_t tick;        /**< samples completed since pam_fw_init (64 bit: never wraps) */
    pam_meas_t meas;      /**< measurements of the last sample */
    pam_ref_t ref;        /**< reference of the last sample */
    pam_state_t state;    /**< controller state (pam_ctrl_step) */
    pam_output_t out;     /**< valve command and diagnostics of the last sample */
    unsigned int status;  /**< status bits of the last sample (PAM_STATUS_*) */
    unsigned int start_status; /**< pam_ctrl_init's result (PAM_START_*; 0: started) */
    uint32_t n_faults;    /**< samples with a PAM_STATUS_FAULT_MASK bit */
    uint32_t n_saturated; /**< samples with PAM_STATUS_VALVE_SATURATED */
    /* the start-up sequence (pam_fw_init_startup) */
    int phase;                       /**< PAM_FW_RUN, PAM_FW_STARTUP or PAM_FW_STOPPED */
    int brake; /**< brake command of the last sample (1: engaged; start-up, then BRAKE_REQUEST) */
    pam_fw_move_t move;              /**< the move, planned at the hand-over */
    pam_startup_config_t su_cfg;     /**< settings of the start-up */
    pam_startup_state_t su;          /**< its state */
    pam_startup_output_t su_out;     /**< its commands of the last sample */
    unsigned int su_status;          /**< its status bits of the last sample (PAM_STARTUP_*) */
    uint64_t handover_tick;          /**< sample of the hand-over (0 before it) */
} pam_fw_t;

/**
 * Plan the move, read the sensors once and initialise the controller from them (observer at
 * rest; the load floats on the muscle: not braked). The valve is not written: it keeps its
 * power-on value (the safe voltage) until the first tick. A refused start (fw->start_status
 * non-zero) leaves the controller not started: every tick commands the safe voltage and
 * engages the brake (PAM_STATUS_BRAKE_REQUEST).
 */
void pam_fw_init(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                 const pam_fw_move_t *move);

/**
 * Start from power-on with the start-up sequence (pam_startup_step, settings cfg): the rig may
 * be deflated, braked or mid-stroke. The ticks run the start-up until it hands over to the
 * controller; the move is then planned from the hand-over position (move->z0_m is not used)
 * and starts move->start_tick samples after the hand-over. The brake is written every tick:
 * the start-up's command until the hand-over (pam_startup_step hands over unbraked, and a
 * refusal of pam_ctrl_init stops it with PAM_STARTUP_FAULT_REFUSED), then the controller's
 * PAM_STATUS_BRAKE_REQUEST.
 */
void pam_fw_init_startup(pam_fw_t *fw, const pam_params_t *prm, const pam_gains_t *gains,
                         const pam_fw_move_t *move, const pam_startup_config_t *cfg);

/** Sensors -> fw->meas (the encoder count is converted to metres). */
void pam_fw_sample(pam_fw_t *fw);

/**
 * The start-up sample (while it runs: its status bits, PAM_STARTUP_*), or the reference of the
 * current sample and one controller step (its status bits, PAM_STATUS_*); no I/O.
 */
unsigned int pam_fw_compute(pam_fw_t *fw);

/** fw->brake -> brake, then fw->out.valve_V -> valve. */
void pam_fw_actuate(pam_fw_t *fw);

/** One sample: sample, compute, actuate, count. Returns the status bits of pam_fw_compute. */
unsigned int pam_fw_tick(pam_fw_t *fw);

/** Time since the move's start of sample `tick` [s] (negative before the start). */
pam_real pam_fw_time_s(const pam_fw_t *fw, uint64_t tick);

#ifdef __cplusplus
}
#endif

#endif /* PAM_FW_LOOP_H */
