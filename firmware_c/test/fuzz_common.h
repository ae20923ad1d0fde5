/*
 * fuzz_common.h: invariants of the generated controller, gains and planner under hostile
 * inputs, shared by the sanitizer stress driver (fuzz_driver.c) and the libFuzzer target
 * (fuzz_target.c). Written against the public API only (pam_ctrl_init, pam_ctrl_step,
 * PAM_STATUS_*, PAM_STATUS_FAULT_MASK, pam_gains_compute, PAM_GAINS_*, pam_traj_*), so it builds
 * against any controller version that keeps those names. Both precisions (PAM_USE_FLOAT).
 *
 * Invariants (issue 13), checked after every call:
 *   I1 the valve command is finite and within [voltage_min_V, voltage_max_V];
 *   I2 a step with a FAULT bit commands exactly the safe voltage;
 *   I3 a non-finite measurement or reference sets a fault bit ("every fault sets a bit"): a
 *      FAULT bit, P_FAULT for the pressure (API 6: bridged by the prediction), or SAFE_STOP
 *      (the safe reaction runs, or the start was refused: the inputs are not used);
 *   I4 a finite state stays finite (no state *becomes* non-finite);
 *   I5 a non-finite state entering a step is reported (some status bit);
 *   I6 pam_gains_compute: status 0 exactly when every gain is 0 or a finite normal number of
 *      pam_real and the design parameters obey their sign rules (checked by an independent
 *      re-implementation of the rules here); a bad block sets its bit;
 *   I7 a plan marked valid (pam_traj_plan, pam_traj_replan) has only finite entries, and
 *      evaluated at a finite time gives a finite reference;
 *   I8 a step without a FAULT bit has finite outputs (valve command and every diagnostic):
 *      a finite but absurd state (e.g. a velocity estimate of 1e30 m/s, which overflows float)
 *      is beyond the physics bounds and re-initialised (STATE_RESET).
 * FZ_MUTANT=1..6 (tests only) breaks the code under test on purpose, to show each check can
 * fail: 1 valve NaN on a fault, 2 fault bit dropped, 3 state poisoned, 4 gains status lost,
 * 5 a valid plan's first entry poisoned, 6 a diagnostic poisoned without a fault.
 */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "pam_controller.h"
#include "pam_plant.h"
#include "pam_traj.h"

#ifdef PAM_USE_FLOAT
#define FZ_NEXTAFTER nextafterf
#else
#define FZ_NEXTAFTER nextafter
#endif

/* Number of reals of a struct made only of pam_real members. */
#define FZ_NREAL(type) ((int)(sizeof(type) / sizeof(pam_real)))

typedef struct {
    unsigned long long checks;
    unsigned long long violations[9]; /* I1..I8 (index 0 unused) */
    unsigned long long plans_valid;   /* plans marked valid */
    unsigned long long faults;        /* steps with a FAULT bit */
    unsigned long long gains_bad;     /* random parameter sets with a non-zero gains status */
    int printed;
} fz_stats_t;

static int fz_finite(pam_real x)
{
    return isfinite(x) != 0;
}

static int fz_all_finite(const pam_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!fz_finite(x[i])) {
            return 0;
        }
    }
    return 1;
}

static void fz_violation(fz_stats_t *s, int which, const char *what, double a, double b)
{
    s->violations[which] += 1u;
    if (s->printed < 20) {
        s->printed += 1;
        fprintf(stderr, "violation I%d: %s (%.17g, %.17g)\n", which, what, a, b);
    }
}

/* Checks I1-I5 of one pam_ctrl_step; state_was_finite tells whether the state entering it was. */
static void fz_check_step(fz_stats_t *s, const pam_params_t *prm, const pam_meas_t *meas,
                          const pam_ref_t *ref, int state_was_finite, const pam_state_t *state,
                          const pam_output_t *out, unsigned int status)
{
    const int fault = (status & PAM_STATUS_FAULT_MASK) != 0u;
#ifdef PAM_STATUS_SUPERVISION_MASK
    const unsigned int reported = PAM_STATUS_FAULT_MASK | PAM_STATUS_P_FAULT | PAM_STATUS_SAFE_STOP;
#else
    const unsigned int reported = PAM_STATUS_FAULT_MASK;
#endif
    const int inputs_finite = fz_all_finite((const pam_real *)meas, FZ_NREAL(pam_meas_t)) &&
                              fz_all_finite((const pam_real *)ref, FZ_NREAL(pam_ref_t));
    s->checks += 1u;
    s->faults += (unsigned long long)fault;
    if (!(fz_finite(out->valve_V) && out->valve_V >= prm->valve_voltage_min_V &&
          out->valve_V <= prm->valve_voltage_max_V)) {
        fz_violation(s, 1, "valve command not finite or outside the voltage range",
                     (double)out->valve_V, (double)status);
    }
    if (fault && !(out->valve_V == prm->valve_safe_voltage_V)) {
        fz_violation(s, 2, "fault without the safe voltage", (double)out->valve_V,
                     (double)status);
    }
    if (!inputs_finite && (status & reported) == 0u) {
        fz_violation(s, 3, "non-finite input without a fault bit", (double)meas->z_m,
                     (double)meas->p_Pa);
    }
    if (state_was_finite && !fz_all_finite((const pam_real *)state, FZ_NREAL(pam_state_t))) {
        fz_violation(s, 4, "a finite state became non-finite", (double)status, 0.0);
    }
    if (!state_was_finite && status == 0u) {
        fz_violation(s, 5, "a non-finite state entered the step unreported", 0.0, 0.0);
    }
    if (!fault && !fz_all_finite((const pam_real *)out, FZ_NREAL(pam_output_t))) {
        fz_violation(s, 8, "a step without a fault has a non-finite output", (double)status,
                     0.0);
    }
}

/* One controller step with the checks; returns the status. */
static unsigned int fz_step(fz_stats_t *s, const pam_params_t *prm, const pam_gains_t *g,
                            pam_state_t *st, const pam_meas_t *y, const pam_ref_t *r,
                            pam_output_t *out)
{
    const int was_finite = fz_all_finite((const pam_real *)st, FZ_NREAL(pam_state_t));
    unsigned int status = pam_ctrl_step(prm, g, st, y, r, out);
#if defined(FZ_MUTANT) && FZ_MUTANT == 1
    if (status & PAM_STATUS_FAULT_MASK) {
        out->valve_V = (pam_real)NAN;
    }
#elif defined(FZ_MUTANT) && FZ_MUTANT == 2
    status &= ~(unsigned int)PAM_STATUS_FAULT_MASK;
#elif defined(FZ_MUTANT) && FZ_MUTANT == 3
    if (!fz_finite(y->z_m)) {
        ((pam_real *)st)[0] = (pam_real)NAN;
    }
#elif defined(FZ_MUTANT) && FZ_MUTANT == 6
    if (!(status & PAM_STATUS_FAULT_MASK)) {
        ((pam_real *)out)[FZ_NREAL(pam_output_t) - 1] = (pam_real)INFINITY;
    }
#endif
    fz_check_step(s, prm, y, r, was_finite, st, out, status);
    return status;
}

static int fz_usable(pam_real x)
{
    return x == PAM_R(0.0) || (fabs((double)x) >= (double)PAM_REAL_MIN && fz_finite(x));
}

/* The sign rules the gain formulas rest on, re-implemented independently of the kernel. */
static int fz_design_ok(const pam_params_t *p)
{
    const pam_real kp = p->controller_force_loop_gain_per_s;
    const pam_real ts = p->controller_sample_period_s;
    int ok = p->load_mass_kg > PAM_R(0.0) && p->load_viscous_friction_Ns_per_m >= PAM_R(0.0) &&
             kp > PAM_R(0.0) && ts > PAM_R(0.0) && kp * ts < PAM_R(1.0) &&
             p->controller_velocity_observer_pole_per_s < PAM_R(0.0);
    const pam_real design[10] = {
        p->load_mass_kg, p->load_viscous_friction_Ns_per_m, kp, ts,
        p->controller_tracking_poles_per_s[0], p->controller_tracking_poles_per_s[1],
        p->controller_tracking_poles_per_s[2], p->controller_observer_poles_per_s[0],
        p->controller_observer_poles_per_s[1], p->controller_velocity_observer_pole_per_s,
    };
    int i;
    for (i = 0; i < 3; ++i) {
        ok = ok && p->controller_tracking_poles_per_s[i] < PAM_R(0.0);
    }
    for (i = 0; i < 2; ++i) {
        ok = ok && p->controller_observer_poles_per_s[i] < PAM_R(0.0);
    }
    for (i = 0; i < 10; ++i) { /* finite: |x| < 1e30 (model.gains.DESIGN_FINITE_LIMIT) */
        ok = ok && fabs((double)design[i]) < 1e30;
    }
    return ok;
}

/* I6 for one parameter set. */
static void fz_check_gains(fz_stats_t *s, const pam_params_t *p)
{
    pam_gains_t g;
#if defined(FZ_MUTANT) && FZ_MUTANT == 4
    const unsigned int status = pam_gains_compute(p, &g) & 0u;
#else
    const unsigned int status = pam_gains_compute(p, &g);
#endif
    unsigned int expect = fz_design_ok(p) ? 0u : PAM_GAINS_BAD_DESIGN;
    int i;
#define FZ_BLOCK(field, bit)                                              \
    for (i = 0; i < (int)(sizeof(g.field) / sizeof(pam_real)); ++i) {   \
        if (!fz_usable(g.field[i])) {                                     \
            expect |= (bit);                                              \
        }                                                                 \
    }
    FZ_BLOCK(K, PAM_GAINS_BAD_K)
    FZ_BLOCK(V, PAM_GAINS_BAD_V)
    FZ_BLOCK(H, PAM_GAINS_BAD_H)
    FZ_BLOCK(obs_phi, PAM_GAINS_BAD_OBS_PHI)
    FZ_BLOCK(obs_gamma, PAM_GAINS_BAD_OBS_GAMMA)
    FZ_BLOCK(vel_gain, PAM_GAINS_BAD_VEL_GAIN)
#ifdef PAM_GAINS_BAD_PLAUS
    FZ_BLOCK(plaus, PAM_GAINS_BAD_PLAUS)
#endif
#ifdef PAM_GAINS_BAD_VEL_PRED_ERR
    FZ_BLOCK(vel_pred_err, PAM_GAINS_BAD_VEL_PRED_ERR)
#endif
#undef FZ_BLOCK
    s->checks += 1u;
    s->gains_bad += (unsigned long long)(status != 0u);
    if (status != expect) {
        fz_violation(s, 6, "gains status disagrees with the gains and the rules", (double)status,
                     (double)expect);
    }
}

/* I7 for one plan and a few evaluation times. */
static void fz_check_plan(fz_stats_t *s, const pam_real plan_in[PAM_N_PLAN],
                          const pam_real *times, int n_times)
{
    int i;
    pam_real plan[PAM_N_PLAN];
    memcpy(plan, plan_in, sizeof plan);
#ifdef PAM_PLAN_VALID
    const int valid = plan[PAM_PLAN_VALID] != PAM_R(0.0);
#else
    const int valid = 1;
#endif
#if defined(FZ_MUTANT) && FZ_MUTANT == 5
    if (valid) {
        plan[0] = (pam_real)NAN;
    }
#endif
    s->checks += 1u;
    s->plans_valid += (unsigned long long)valid;
    if (valid && !fz_all_finite(plan, PAM_N_PLAN)) {
        fz_violation(s, 7, "a valid plan with a non-finite entry", 0.0, 0.0);
    }
    for (i = 0; i < n_times; ++i) {
        pam_ref_t r;
        pam_traj_eval(plan, times[i], &r);
        if (valid && fz_finite(times[i]) &&
            !fz_all_finite((const pam_real *)&r, FZ_NREAL(pam_ref_t))) {
            fz_violation(s, 7, "a valid plan gives a non-finite reference at a finite time",
                         (double)times[i], 0.0);
        }
    }
}

static unsigned long long fz_hard_violations(const fz_stats_t *s)
{
    unsigned long long n = 0u;
    int i;
    for (i = 1; i < 9; ++i) {
        n += s->violations[i];
    }
    return n;
}

#endif /* FUZZ_COMMON_H */
