/*
 * plans.c: executed instructions of pam_traj_replan on the Cortex-M4F over a file of cases
 * (make target-report: firmware_c/tools/target_plan.py draws them over the planner's documented
 * input domain, pamgen.model.traj_domain).
 *
 * Each case is REPS calls between two SysTick reads (measure.h: 40 instructions per count
 * under -icount shift=0), minus the same loop around an empty function of the same signature:
 * the resolution is 40 / REPS instructions (REPS = 40: exact).
 *
 * usage:
 *   plans CASES REPS [PLANS]   CASES: little-endian float32 records of 7 values
 *                              (z0, v0, a0, z1, v_max, a_max, j_max; the reference's jerk is 0);
 *                              PLANS: each case's plan (PAM_N_PLAN float32) is written there
 *       plans reps=R instr_per_count=40 empty_reps=E empty_counts=C n_plan=48
 *       c I COUNTS                                      (one line per case)
 *       summary cases=N
 *   plans --trace CASES N      the first N cases, one plain call each (QEMU's exec trace)
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "measure.h"
#include "pam_traj.h"

#define REPS_EMPTY 4000u
#define N_IN 7

typedef void (*replan_fn)(const pam_ref_t *, pam_real, pam_real, pam_real, pam_real, pam_real *);

static replan_fn volatile replan_ptr;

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

__attribute__((noinline)) static uint32_t time_replan(replan_fn fn, const float *c,
                                                      pam_real *plan, uint32_t reps)
{
    pam_ref_t now;
    uint32_t r, t0, t1;
    now.z_m = c[0];
    now.zdot_m_per_s = c[1];
    now.zddot_m_per_s2 = c[2];
    now.zdddot_m_per_s3 = PAM_R(0.0);
    replan_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < reps; ++r) {
        replan_ptr(&now, c[3], c[4], c[5], c[6], plan);
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

int main(int argc, char **argv)
{
    static const float zero[N_IN] = {0.0f, 0.0f, 0.0f, 0.0f, 1.0f, 1.0f, 1.0f};
    pam_real plan[PAM_N_PLAN];
    float c[N_IN];
    FILE *in, *out = NULL;
    unsigned long n = 0u, limit = 0xFFFFFFFFUL;
    uint32_t reps = 0u;
    int trace = 0;

    pam_systick_free_run();
    if (argc == 4 && strcmp(argv[1], "--trace") == 0) {
        trace = 1;
        limit = strtoul(argv[3], NULL, 10);
        in = fopen(argv[2], "rb");
    } else if (argc == 3 || argc == 4) {
        reps = (uint32_t)strtoul(argv[2], NULL, 10);
        in = fopen(argv[1], "rb");
        if (argc == 4) {
            out = fopen(argv[3], "wb");
            if (out == NULL) {
                fprintf(stderr, "plans: cannot write %s\n", argv[3]);
                return 2;
            }
        }
    } else {
        fprintf(stderr, "usage: plans CASES REPS [PLANS] | plans --trace CASES N\n");
        return 2;
    }
    if (in == NULL || (!trace && reps == 0u)) {
        fprintf(stderr, "plans: cannot read the cases\n");
        return 2;
    }
    if (!trace) {
        printf("plans reps=%lu instr_per_count=%u empty_reps=%u empty_counts=%lu n_plan=%u\n",
               (unsigned long)reps, 1000000000u / PAM_CM4_CPU_HZ, REPS_EMPTY,
               (unsigned long)time_replan(empty_replan, zero, plan, REPS_EMPTY),
               (unsigned)PAM_N_PLAN);
    }
    while (n < limit && fread(c, sizeof c, 1u, in) == 1u) {
        if (trace != 0) {
            pam_ref_t now = {c[0], c[1], c[2], PAM_R(0.0)};
            replan_ptr = pam_traj_replan;
            replan_ptr(&now, c[3], c[4], c[5], c[6], plan);
        } else {
            const uint32_t counts = time_replan(pam_traj_replan, c, plan, reps);
            printf("c %lu %lu\n", n, (unsigned long)counts);
            if (out != NULL && fwrite(plan, sizeof plan, 1u, out) != 1u) {
                fprintf(stderr, "plans: write failed\n");
                return 2;
            }
        }
        ++n;
    }
    fclose(in);
    if (out != NULL) {
        fclose(out);
    }
    printf("summary cases=%lu\n", n);
    return 0;
}
