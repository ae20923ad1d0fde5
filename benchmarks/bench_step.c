/*
 * bench_step.c: ns and instructions per controller step of several implementations of the same
 * step (ref_governor -> ctrl_update -> ctrl_output), in one process.
 *
 * usage: bench_step INPUTS_FILE N_STEPS REPS [VARIANT]
 *   INPUTS_FILE: "n" then n lines "z p zd zd1 zd2 zd3" (replayed cyclically: the state is
 *     initialised again at the start of every pass, so that every step is a step of the recorded
 *     closed loop; carried across the jump back to the start, the generated step's supervision
 *     would see it as an encoder fault and run its stop instead)
 *   without VARIANT: every variant, interleaved, REPS rounds of N_STEPS steps each; prints
 *     "ns <variant> <round> <ns_per_step> <checksum>" per variant and round
 *   with VARIANT: that variant only, once (for callgrind: instructions by difference of N_STEPS);
 *     prints "checksum <variant> <checksum>"
 * The variants are defined in their own translation units (bench_variants.h).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_variants.h"

#define MAX_IN 20000

static double inputs[MAX_IN][6];

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static double run(const bench_variant_t *v, int n, long steps, double *ns_per_step)
{
    long k;
    double t0, t1, checksum = 0.0;
    t0 = now_ns();
    for (k = 0; k < steps; ++k) {
        if (k % n == 0) {
            v->init(inputs[0]);
        }
        checksum += v->step(inputs[k % n]);
    }
    t1 = now_ns();
    *ns_per_step = (t1 - t0) / (double)steps;
    return checksum;
}

int main(int argc, char **argv)
{
    FILE *f;
    int n = 0, i, j, r, reps;
    long steps;
    double ns, cs;
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: %s INPUTS N_STEPS REPS [VARIANT]\n", argv[0]);
        return 2;
    }
    steps = atol(argv[2]);
    reps = atoi(argv[3]);
    f = fopen(argv[1], "r");
    if (f == NULL || fscanf(f, "%d", &n) != 1 || n <= 0 || n > MAX_IN) {
        fprintf(stderr, "bad inputs file\n");
        return 2;
    }
    for (i = 0; i < n; ++i) {
        for (j = 0; j < 6; ++j) {
            if (fscanf(f, "%lf", &inputs[i][j]) != 1) {
                fprintf(stderr, "bad inputs file\n");
                return 2;
            }
        }
    }
    fclose(f);
    if (argc == 5) {
        for (i = 0; bench_variants[i] != NULL; ++i) {
            if (strcmp(bench_variants[i]->name, argv[4]) == 0) {
                cs = run(bench_variants[i], n, steps, &ns);
                /* the checksum only: printing the time would make the instruction count vary
                   with its digits */
                printf("checksum %s %.17g\n", bench_variants[i]->name, cs);
                return 0;
            }
        }
        fprintf(stderr, "unknown variant %s\n", argv[4]);
        return 2;
    }
    for (r = 0; r < reps; ++r) {
        for (i = 0; bench_variants[i] != NULL; ++i) {
            cs = run(bench_variants[i], n, steps, &ns);
            printf("ns %s %d %.3f %.17g\n", bench_variants[i]->name, r, ns, cs);
        }
    }
    return 0;
}
