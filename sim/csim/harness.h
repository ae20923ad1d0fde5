/*
 * harness.h: the one closed-loop harness of pamgen's simulations (hand-written, not generated).
 *
 * pam_hn_run (harness_loop.h) runs the generated controller against a plant, sample by
 * sample: the plant's sensors -> the sample's injections -> the reference (pam_traj_eval, or
 * the caller's) -> pam_ctrl_step -> the valve's delay line and the injected command -> the
 * plant over one sample.  There are two plants, kept apart: the model-consistent truth
 * (sim_loop.c, generated pam_truth_* functions) and the independent plant
 * (sim/rig/csrc/rig_loop.c around pam_rig.c); every injection runs against either.
 *
 * A plant's file defines, before it includes harness_loop.h (which instantiates the one loop
 * for it, so that the compiler sees the plant's functions and inlines them: no cost per sample
 * over a loop written for the plant):
 *   typedef struct {...} pam_hn_plant_t;             the plant's state
 *   #define PAM_HN_N_OWN n                           the number of its own record columns
 *   static void pam_hn_read(const pam_hn_plant_t *pl, double noise_Pa, double *z_m,
 *                           double *p_Pa);           the sensors at the sample instant, with
 *                                                    the sample's pressure noise
 *   static void pam_hn_truth(const pam_hn_plant_t *pl, double x4[4], double *own);
 *                                                    the truth: p [Pa], z [m], zdot [m/s],
 *                                                    spool [V]; its own columns (own NULL:
 *                                                    not recorded)
 *   static int pam_hn_advance(pam_hn_plant_t *pl, double u_V, double mass_kg, double dt_s);
 *                                                    dt_s with the command and the moving
 *                                                    mass held: 0, or the plant's error
 *   static double pam_hn_rhs_count(const pam_hn_plant_t *pl);
 *                                                    right-hand-side evaluations so far
 *   #define PAM_HN_HAS_BRAKE 0 or 1                  whether the plant has a holding brake
 *   static void pam_hn_set_brake(pam_hn_plant_t *pl, int engaged);
 *                                                    the brake over the next advance
 *
 * Record row (row-major, cfg->n_columns doubles per sample), in blocks:
 *   PAM_HN_SIGNALS, then PAM_N_DIAG diagnostics                 (pamgen.sim.result.COLUMNS)
 *   the plant's own columns (plant->n_columns)                  (named by the plant)
 *   PAM_HN_TAIL                                                 (pamgen.sim.result.TAIL_COLUMNS)
 *   the controller state after the step, PAM_N_STATE values     (pamgen.sim.result.STATE_COLUMNS)
 * cfg->n_columns ends the row after the first, the third or the fourth block;
 * pam_hn_columns() spells the layout, and pamgen.sim.harness checks it against the Python one.
 */
#ifndef PAM_HARNESS_H
#define PAM_HARNESS_H

#include "pam_startup.h"

/** Most re-targets of one run (sim/scenario.py MAX_RETARGET). */
#define PAM_HN_MAX_RETARGET 8
/** Longest valve delay, samples. */
#define PAM_HN_MAX_DELAY 8

/* the signal columns of every record, in order: X(enumerator suffix, column name) */
#define PAM_HN_SIGNALS(X)                                                                       \
    X(T, t_s) X(Z, z_m) X(ZDOT, zdot_m_per_s) X(P, p_Pa) X(USPOOL, u_spool_V) X(ZMEAS, z_meas_m) \
    X(PMEAS, p_meas_Pa) X(ZD, z_ref_m) X(ZD1, zdot_ref_m_per_s) X(ZD2, zddot_ref_m_per_s2)     \
    X(ZD3, zdddot_ref_m_per_s3) X(U, valve_V) X(STATUS, status)
/* the harness's columns after the plant's own: the command the plant received, and the
 * plant's right-hand-side evaluations so far (after the sample's advance) */
#define PAM_HN_TAIL(X) X(APPLIED, valve_applied_V) X(NRHS, rhs_evaluations)

#define PAM_HN_ENUM(id, name) PAM_HN_##id,
/** Columns of the first block; PAM_HN_NBASE is its width. */
enum { PAM_HN_SIGNALS(PAM_HN_ENUM) PAM_HN_DIAG0, PAM_HN_NBASE = PAM_HN_DIAG0 + PAM_N_DIAG };
/** Offsets within the third block; PAM_HN_NTAIL is its width. */
enum { PAM_HN_TAIL(PAM_HN_ENUM) PAM_HN_NTAIL };
#undef PAM_HN_ENUM

/** Settings of one run. */
typedef struct {
    double sample_period_s;
    int n_steps;
    int n_columns;  /**< record width: PAM_HN_NBASE, + own + PAM_HN_NTAIL, + PAM_N_STATE */
    int control_on; /**< 0: outer loop off, pressure held at the static compensation */
    /* the planner's move, when in->ref is NULL */
    double z0_m, z1_m, t_move_s, v_max, a_max, j_max;
    int n_retarget; /**< at retarget_t_s[i] re-plan from the reference's state to retarget_z_m[i] */
    double retarget_t_s[PAM_HN_MAX_RETARGET];
    double retarget_z_m[PAM_HN_MAX_RETARGET];
    /* the moving mass, when in->mass_kg is NULL: mass_after_kg from mass_step_t_s (< 0: never) */
    double mass_kg, mass_step_t_s, mass_after_kg;
    /* the valve: a command reaches the plant delay_samples later; before the first one
     * arrives the plant receives u_init_V (NaN: the first command) */
    int delay_samples;
    double u_init_V;
    /* the start-up sequence before the controller (docs/startup.md): 0, pam_ctrl_init at
     * k = 0; 1, pam_startup_step (settings startup_cfg) until it hands over, then the
     * controller, and the planner's move from the hand-over position t_move_s later */
    int startup;
    int brake; /**< the plant's holding brake, engaged at k = 0, driven by the start-up */
    double startup_cfg[PAM_N_STARTUP_CONFIG]; /**< pam_startup_config_t's values, in order */
    double stop_after_s; /**< end the run this long after the hand-over (<= 0: n_steps) */
} pam_hn_config_t;

/** Per-sample inputs: each NULL, or n_steps values (ref: n_steps x PAM_N_REF). */
typedef struct {
    const double *ref;           /**< the reference, instead of the planner */
    const double *mass_kg;       /**< the moving mass, instead of the schedule */
    const double *p_noise_Pa;    /**< pressure noise, added by the plant's sensor */
    const double *z_offset_m;    /**< added to the encoder reading (a spike, an offset) */
    const double *z_freeze;      /**< non-zero: the encoder repeats the previous reading */
    const double *p_gain;        /**< multiplies the pressure reading */
    const double *p_freeze;      /**< non-zero: the pressure reading repeats the previous one */
    const double *p_override_Pa; /**< replaces the pressure reading (NaN: no override) */
    const double *poison_state;  /**< non-zero: the controller state is NaN before the step */
    const double *u_inject_V;    /**< added to the command the plant receives */
} pam_hn_inputs_t;

/** Outcome of one run. */
typedef struct {
    int n_faults;     /**< samples with a FAULT status */
    int plant_status; /**< 0, or the error of the plant's advance that ended the run */
    int handover_k;   /**< the start-up's hand-over sample (-1: none; 0 without a start-up) */
    int startup_status; /**< the start-up's last status bits (PAM_STARTUP_*) */
    double z_hold_m;  /**< the position handed over (NaN: none) */
} pam_hn_result_t;

/**
 * The gains of a run into g: gains (PAM_N_GAINS values; the derived constants are computed
 * here), NULL: pam_default_gains; outer loop off: no feedback, feed-forward or observer.
 */
void pam_hn_gains(const pam_params_t *ctrl, const pam_real *gains, int control_on,
                  pam_gains_t *g);
/** The record layout, e.g. "t_s,...,status,diag[8],own,valve_applied_V,...,state[10]". */
const char *pam_hn_columns(void);
/** sizeof(pam_gains_t) / sizeof(pam_real) (for a caller's buffer of pam_gains_compute). */
int pam_hn_gains_size(void);

#endif /* PAM_HARNESS_H */
