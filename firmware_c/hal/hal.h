/*
 * hal.h: the hardware abstraction the firmware loop (app/loop.c) is written against.
 *
 * Two halves, implemented by different files:
 *
 *  - sensors and actuator, implemented by a board file: hal_sim.c here (the simulated rig,
 *    driven by the generated truth plant), or the driver of a real board (encoder timer in
 *    quadrature mode, pressure ADC, valve DAC);
 *  - the periodic time base, implemented by the port: port/posix/timebase.c (absolute-deadline
 *    clock_nanosleep loop) or port/cortex_m4/systick.c (1 kHz SysTick interrupt).
 *
 * Contract (what the loop relies on):
 *  - all sensor reads of one tick happen before the brake and valve writes of that tick; the
 *    values written are held until the next write (zero-order hold);
 *  - hal_encoder_read() returns the absolute position in encoder counts of
 *    PAM_HAL_ENCODER_M_PER_COUNT metres (position z = counts * resolution, 0 at the fully
 *    deflated muscle); hal_pressure_read() returns the absolute muscle pressure in Pa;
 *  - hal_valve_write() accepts any value: the generated step already limits the command to the
 *    valve's range and commands the safe voltage on a fault; a board clamps again to its DAC;
 *  - none of these functions blocks, allocates, or takes longer than a few microseconds on a
 *    real board (the simulated rig integrates the plant in hal_valve_write, see hal_sim.c);
 *  - the time base calls the tick function exactly once per period, never re-entrantly, and
 *    counts overruns (a tick whose work ran past the start of the next period).
 */
#ifndef PAM_HAL_H
#define PAM_HAL_H

#include <stdint.h>

#include "pam_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Encoder resolution [m per count] (1 um, the reference rig's linear encoder). */
#define PAM_HAL_ENCODER_M_PER_COUNT PAM_R(1e-6)

/* ---- sensors and actuator (board) ---- */

/** Absolute encoder position [counts]. */
int32_t hal_encoder_read(void);
/** Absolute muscle pressure [Pa]. */
pam_real hal_pressure_read(void);
/** Valve set-point voltage [V], held until the next write. */
void hal_valve_write(pam_real volts);

/* ---- holding brake (board; pam_startup_step, then PAM_STATUS_BRAKE_REQUEST) ---- */

/**
 * Engage (non-zero) or release (0) the trolley's holding brake, held until the next write.
 * Written every tick before hal_valve_write(): the start-up's command (out.brake) until it hands
 * over, then the controller's PAM_STATUS_BRAKE_REQUEST (a safe stop at rest, a refused start).
 * A fail-safe brake engages without power, so at power-on it holds; a board without a brake
 * does nothing (and the start-up is configured with brake_fitted = 0).
 */
void hal_brake_write(int engage);

/* ---- periodic time base (port) ---- */

/** Work done once per period; return non-zero to stop the time base after this tick. */
typedef int (*hal_tick_fn)(void *ctx);

typedef struct {
    uint32_t period_us; /**< tick period [us] (PAM_SAMPLE_PERIOD_US) */
    uint32_t n_ticks;   /**< stop after this many ticks (0: run until the tick function stops) */
    int free_run;       /**< 1: call the ticks back to back, as fast as possible (tests) */
} hal_tick_cfg_t;

typedef struct {
    uint32_t ticks;        /**< ticks run */
    uint32_t overruns;     /**< ticks whose work ran past the start of the next period
                                (always 0 in free-run: there is no schedule to miss) */
    uint32_t max_busy_ns;  /**< longest response: from a tick's release to the end of its
                                work [ns] (free-run: the work alone) */
    uint32_t max_late_ns;  /**< longest delay of a tick's start after its release [ns]
                                (posix real time: wake-up latency; 0 otherwise) */
} hal_tick_stats_t;

/**
 * Run the periodic time base: the first tick is released one period after the call (free-run:
 * at once), then one every period on an absolute schedule (no drift). Returns when n_ticks
 * ticks have run or the tick function asked to stop. Returns 0, or -1 if the port cannot run
 * the configuration (stats are still filled).
 */
int hal_tick_run(const hal_tick_cfg_t *cfg, hal_tick_fn fn, void *ctx, hal_tick_stats_t *stats);

/** Name of the port that implements the time base ("posix", "cortex-m4"). */
const char *hal_port_name(void);

/** Busy-wait about `us` microseconds of the time base's clock (fault injection in tests). */
void hal_busy_wait_us(uint32_t us);

#ifdef __cplusplus
}
#endif

#endif /* PAM_HAL_H */
