/*
 * bench.c: executed instructions per controller step on the Cortex-M4F, measured
 * deterministically (used by `make target-report`, firmware_c/tools/target_report.py).
 *
 * Run under `qemu-system-arm -M mps2-an386 -icount shift=0` (measure.h): one SysTick count =
 * 40 instructions, the same on every run. For each of the 6000 samples of the fig5
 * closed loop (the same loop and simulated rig as the PIL run, in thread mode without the
 * interrupt) the step is called REPS times from a copy of the current state, through a volatile
 * function pointer, between two reads of SysTick; the same loop around an empty function of
 * the same signature gives the loop overhead. Instructions of one call =
 * (counts(step) - counts(empty)) * 40 / REPS + instructions of the empty body; the resolution
 * is 40 / REPS instructions.
 *
 * Prints raw counts; the report script converts them:
 *   bench reps=R counts_per_instr_den=40 empty_reps=E empty_counts=C
 *   sizes state=.. meas=.. ref=.. out=.. fw=..
 *   micro NAME counts            (REPS_MICRO calls of a wrapper, and an empty wrapper "none")
 *   tick K STEP_COUNTS TRAJ_COUNTS STATUS        (one line per sample)
 *   summary ticks=.. faults=..
 *
 * `bench --ticks N` measures only the first N samples (quick check in the tests).
 * `bench --trace N` runs only the first N samples through pam_fw_tick() (one plain call of the
 * step each, no timing) for an exact count from QEMU's exec trace (-singlestep -d exec,nochain),
 * which target_report.py uses to validate the SysTick method.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fig5.h"
#include "hal.h"
#include "hal_sim.h"
#include "measure.h"

#define REPS 40u
#define REPS_EMPTY 4000u
#define REPS_MICRO 4000u
#define REPS_PLAN 20u

typedef unsigned int (*step_fn)(const pam_params_t *, const pam_gains_t *, pam_state_t *,
                                const pam_meas_t *, const pam_ref_t *, pam_output_t *);
typedef void (*traj_fn)(const pam_real *, pam_real, pam_ref_t *);
typedef void (*micro_fn)(void);

static unsigned int empty_step(const pam_params_t *prm, const pam_gains_t *gains,
                               pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                               pam_output_t *out)
{
    (void)prm;
    (void)gains;
    (void)state;
    (void)meas;
    (void)ref;
    (void)out;
    return 0u;
}

static void empty_traj(const pam_real *plan, pam_real t, pam_ref_t *ref)
{
    (void)plan;
    (void)t;
    (void)ref;
}

typedef void (*replan_fn)(const pam_ref_t *, pam_real, pam_real, pam_real, pam_real, pam_real *);

static void empty_replan(const pam_ref_t *now, pam_real z1, pam_real v, pam_real a, pam_real j,
                         pam_real *plan)
{
    (void)now;
    (void)z1;
    (void)v;
    (void)a;
    (void)j;
    (void)plan;
}

static replan_fn volatile replan_ptr;

/* one re-plan case: reference state now, target, limits (the fig5 limits unless stated) */
typedef struct {
    const char *name;
    pam_real z, v, a, z1, vmax, amax, jmax;
} plan_case_t;

__attribute__((noinline)) static uint32_t time_replan(replan_fn fn, const plan_case_t *c,
                                                      uint32_t reps)
{
    pam_real plan[PAM_N_PLAN];
    pam_ref_t now;
    uint32_t r, t0, t1;
    now.z_m = c->z;
    now.zdot_m_per_s = c->v;
    now.zddot_m_per_s2 = c->a;
    now.zdddot_m_per_s3 = PAM_R(0.0);
    replan_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < reps; ++r) {
        replan_ptr(&now, c->z1, c->vmax, c->amax, c->jmax, plan);
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

static step_fn volatile step_ptr;
static traj_fn volatile traj_ptr;

__attribute__((noinline)) static uint32_t time_step(step_fn fn, const pam_fw_t *fw, uint32_t reps)
{
    pam_state_t st;
    pam_output_t out;
    uint32_t r, t0, t1;
    step_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < reps; ++r) {
        st = fw->state;
        (void)step_ptr(fw->prm, fw->gains, &st, &fw->meas, &fw->ref, &out);
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

__attribute__((noinline)) static uint32_t time_traj(traj_fn fn, const pam_fw_t *fw, pam_real t, uint32_t reps)
{
    pam_ref_t ref;
    uint32_t r, t0, t1;
    traj_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < reps; ++r) {
        traj_ptr(fw->plan, t, &ref);
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

/* micro-benchmarks of the library calls the step makes (argument from a volatile) */
static volatile float mb_in = 0.37f;
static volatile float mb_out;
static void mb_none(void) { mb_out = mb_in; }
static void mb_tanhf(void) { mb_out = tanhf(mb_in); }
static void mb_fminf(void) { mb_out = fminf(mb_in, 0.5f); }
static void mb_fmaxf(void) { mb_out = fmaxf(mb_in, 0.5f); }
static void mb_floorf(void) { mb_out = floorf(mb_in * 40.0f); }
static void mb_sqrtf(void) { mb_out = sqrtf(mb_in); }

static micro_fn volatile micro_ptr;

__attribute__((noinline)) static uint32_t time_micro(micro_fn fn)
{
    uint32_t r, t0, t1;
    micro_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < REPS_MICRO; ++r) {
        micro_ptr();
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

int main(int argc, char **argv)
{
    static const pam_fw_move_t move = {PAM_FIG5_Z0_M, PAM_FIG5_Z1_M, PAM_FIG5_V_MAX,
                                       PAM_FIG5_A_MAX, PAM_FIG5_J_MAX, PAM_FIG5_START_TICK};
    static const struct {
        const char *name;
        micro_fn fn;
    } micro[] = {{"none", mb_none},     {"tanhf", mb_tanhf}, {"fminf", mb_fminf},
                 {"fmaxf", mb_fmaxf},   {"floorf", mb_floorf}, {"sqrtf", mb_sqrtf}};
    static pam_fw_t fw;
    uint32_t k, i, n_ticks = PAM_FIG5_TICKS;

    pam_systick_free_run();
    hal_sim_reset(&pam_default_params, PAM_FIG5_Z0_M, pam_default_params.load_mass_kg);
    pam_fw_init(&fw, &pam_default_params, &pam_default_gains, &move);

    if (argc == 3 && strcmp(argv[1], "--ticks") == 0) {
        n_ticks = (uint32_t)strtoul(argv[2], NULL, 10);
    }
    if (argc == 3 && strcmp(argv[1], "--trace") == 0) {
        const uint32_t n = (uint32_t)strtoul(argv[2], NULL, 10);
        for (k = 0u; k < n; ++k) {
            (void)pam_fw_tick(&fw);
        }
        printf("summary ticks=%lu faults=%lu\n", (unsigned long)fw.tick,
               (unsigned long)fw.n_faults);
        return 0;
    }

    printf("bench reps=%u instr_per_count=%u empty_reps=%u empty_counts=%lu "
           "empty_traj_counts=%lu\n",
           REPS, 1000000000u / PAM_CM4_CPU_HZ, REPS_EMPTY,
           (unsigned long)time_step(empty_step, &fw, REPS_EMPTY),
           (unsigned long)time_traj(empty_traj, &fw, PAM_R(0.0), REPS_EMPTY));
    printf("sizes state=%u meas=%u ref=%u out=%u params=%u gains=%u fw=%u\n",
           (unsigned)sizeof(pam_state_t), (unsigned)sizeof(pam_meas_t),
           (unsigned)sizeof(pam_ref_t), (unsigned)sizeof(pam_output_t),
           (unsigned)sizeof(pam_params_t), (unsigned)sizeof(pam_gains_t),
           (unsigned)sizeof(pam_fw_t));
    {
        /* re-plan cases: rest to rest (fig5, short), from a moving reference, and from states
         * outside the limits (brake first) */
        static const plan_case_t cases[] = {
            {"fig5", PAM_R(0.3), PAM_R(0.0), PAM_R(0.0), PAM_R(0.05), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"short", PAM_R(0.2), PAM_R(0.0), PAM_R(0.0), PAM_R(0.2001), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"retarget", PAM_R(0.22), PAM_R(-0.15), PAM_R(0.0), PAM_R(0.2), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"overshoot", PAM_R(0.1), PAM_R(0.12), PAM_R(0.4), PAM_R(0.11), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"brake_v", PAM_R(0.1), PAM_R(0.3), PAM_R(0.2), PAM_R(0.3), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"brake_a", PAM_R(0.1), PAM_R(0.05), PAM_R(0.9), PAM_R(0.0), PAM_R(0.15), PAM_R(0.5), PAM_R(5.0)},
            {"invalid", PAM_R(0.1), PAM_R(0.0), PAM_R(0.0), PAM_R(0.2), PAM_R(0.15), PAM_R(0.5), PAM_R(0.0)},
        };
        const plan_case_t *c0 = &cases[0];
        printf("plan_empty reps=%u counts=%lu\n", REPS_PLAN,
               (unsigned long)time_replan(empty_replan, c0, REPS_PLAN));
        for (i = 0u; i < sizeof cases / sizeof cases[0]; ++i) {
            printf("plan %s reps=%u counts=%lu\n", cases[i].name, REPS_PLAN,
                   (unsigned long)time_replan(pam_traj_replan, &cases[i], REPS_PLAN));
        }
    }
    for (i = 0u; i < sizeof micro / sizeof micro[0]; ++i) {
        printf("micro %s reps=%u counts=%lu\n", micro[i].name, REPS_MICRO,
               (unsigned long)time_micro(micro[i].fn));
    }

    for (k = 0u; k < n_ticks && k < PAM_FIG5_TICKS; ++k) {
        const pam_real t = pam_fw_time_s(&fw, fw.tick);
        uint32_t c_step, c_traj;
        pam_fw_sample(&fw);
        pam_traj_eval(fw.plan, t, &fw.ref);
        c_step = time_step(pam_ctrl_step, &fw, REPS);
        c_traj = time_traj(pam_traj_eval, &fw, t, REPS);
        (void)pam_fw_compute(&fw);
        pam_fw_actuate(&fw);
        if ((fw.status & PAM_STATUS_FAULT_MASK) != 0u) {
            ++fw.n_faults;
        }
        ++fw.tick;
        printf("tick %lu %lu %lu %u\n", (unsigned long)k, (unsigned long)c_step,
               (unsigned long)c_traj, fw.status);
    }
    printf("summary ticks=%lu faults=%lu final_z_meas_m=%.9g\n", (unsigned long)fw.tick,
           (unsigned long)fw.n_faults, (double)fw.meas.z_m);
    return fw.n_faults == 0u ? 0 : 1;
}
