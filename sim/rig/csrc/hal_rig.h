/*
 * hal_rig.h: the board half of firmware_c/hal/hal.h (sensors, valve, log sink, operator) backed
 * by the independent truth plant (pam_rig.c), so that the identification experiments of
 * `pamgen experiments` run on the host and on the emulated target without a rig.
 *
 * The rig has three fixtures, switched by the simulated operator as the sequencer asks:
 *  - the muscle lifting the trolley (pam_rig_advance), with a bottom stop at z_stop_m on which
 *    the trolley rests when the muscle cannot hold it;
 *  - a rigid isothermal vessel on the valve's working port (dp/dt = R T / V mdot(p, spool),
 *    the plant's valve law, spool and sensor), the trolley resting on its stop;
 *  - the muscle with the trolley clamped (the plant with z held: dp/dt = chi R T mdot / V(z)).
 * The operator answers a step operator_delay_s after it was asked, having done it exactly
 * (the load set, the clamp at the position asked). The log sink takes link_bytes_per_s (a
 * UART) and appends to a file. The pressure reading carries seeded Gaussian noise.
 *
 * Like hal_sim.c this file has mutable static state: it stands for the hardware.
 */
#ifndef PAM_HAL_RIG_H
#define PAM_HAL_RIG_H

#include <stdint.h>
#include <stdio.h>

#include "pam_rig.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Fixtures of the simulated rig. */
#define HAL_RIG_MUSCLE 0
#define HAL_RIG_VESSEL 1
#define HAL_RIG_CLAMPED 2

typedef struct {
    double period_s;          /**< sample period: one hal_valve_write integrates it [s] */
    double noise_Pa;          /**< standard deviation of the pressure reading's noise [Pa] */
    uint64_t seed;            /**< seed of the noise */
    double operator_delay_s;  /**< the operator answers this long after a request [s] */
    double link_bytes_per_s;  /**< the log sink's rate (0: unlimited) [bytes/s] */
    double z_stop_m;          /**< bottom stop of the trolley [m] */
    double mass_kg;           /**< load at the start [kg] */
    int operator_aborts_at;   /**< the operator answers -1 to this request (1-based; 0 none) */
    int verbose;              /**< print the operator's steps on stderr */
    double load_factor;       /**< the operator sets this many times the load asked (1: right) */
    double p_stuck_above_m;   /**< the pressure reading sticks from the first sample the trolley
                               *   is above this [m] (HUGE_VAL: never) */
} hal_rig_config_t;

typedef struct {
    long n_ticks;             /**< samples integrated */
    long n_requests;          /**< operator steps asked */
    long n_written;           /**< log bytes written to the file */
    int integration_error;    /**< first pam_rig_advance error (PAM_RIG_OK: none) */
    int fixture;              /**< HAL_RIG_* now */
    double valve_V;           /**< the last valve command [V] */
    long p_stuck_tick;        /**< the sample the pressure reading stuck at (-1: never) */
} hal_rig_stats_t;

/** Start the simulated rig: the muscle vented, the trolley on its stop, the log to `log`. */
void hal_rig_setup(const pam_rig_params_t *prm, const hal_rig_config_t *cfg, FILE *log);

/** What happened so far. */
void hal_rig_stats(hal_rig_stats_t *stats);

#ifdef __cplusplus
}
#endif

#endif /* PAM_HAL_RIG_H */
