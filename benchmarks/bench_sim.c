/*
 * bench_sim.c: the closed loop of pamgen simulate (the harness sim/csim/harness.c against the
 * consistent truth, sim/csim/sim_loop.c) outside Python, for callgrind: reads the inputs that
 * sim/simulate.py would pass (written by benchmarks/bench_sim.py) and runs pam_sim_run REPS
 * times.
 * usage: bench_sim INPUT_FILE REPS    prints: faults <n> steps <n> rhs <n>
 * INPUT_FILE (binary): int n_prm, n_steps; double ctrl[n_prm], truth[n_prm], x0[4],
 * noise[n_steps]; then the bytes of pam_sim_config_t and of pam_hn_config_t.
 */
#include <stdio.h>
#include <stdlib.h>

#include "sim_loop.h"

static void must(size_t got, size_t want)
{
    if (got != want) {
        fprintf(stderr, "bad input file\n");
        exit(2);
    }
}

int main(int argc, char **argv)
{
    FILE *f;
    int n_prm, n, r, reps, got = 0;
    double *ctrl, *truth, x0[4], *noise, *rec;
    pam_sim_config_t tc, tc0; /* the truth's settings: as read, and the run's copy */
    pam_hn_config_t cfg;
    pam_hn_inputs_t in = {NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    pam_hn_result_t res = {0, 0, 0, 0, 0.0};
    if (argc != 3) {
        fprintf(stderr, "usage: %s INPUT REPS\n", argv[0]);
        return 2;
    }
    reps = atoi(argv[2]);
    f = fopen(argv[1], "rb");
    if (f == NULL) {
        return 2;
    }
    must(fread(&n_prm, sizeof n_prm, 1, f), 1);
    must(fread(&n, sizeof n, 1, f), 1);
    if ((size_t)n_prm * sizeof(double) != sizeof(pam_params_t)) {
        fprintf(stderr, "parameter layout mismatch\n");
        return 2;
    }
    ctrl = malloc((size_t)n_prm * sizeof(double));
    truth = malloc((size_t)n_prm * sizeof(double));
    noise = malloc((size_t)n * sizeof(double));
    must(fread(ctrl, sizeof(double), (size_t)n_prm, f), (size_t)n_prm);
    must(fread(truth, sizeof(double), (size_t)n_prm, f), (size_t)n_prm);
    must(fread(x0, sizeof(double), 4, f), 4);
    must(fread(noise, sizeof(double), (size_t)n, f), (size_t)n);
    must(fread(&tc0, sizeof tc0, 1, f), 1);
    must(fread(&cfg, sizeof cfg, 1, f), 1);
    fclose(f);
    rec = malloc((size_t)n * (size_t)cfg.n_columns * sizeof(double));
    in.p_noise_Pa = noise;
    tc = tc0;
    for (r = 0; r < reps; ++r) {
        tc = tc0;
        got = pam_sim_run((const pam_params_t *)ctrl, NULL, (const pam_params_t *)truth, &tc, x0,
                          &cfg, &in, rec, &res);
    }
    printf("samples %d faults %d steps %.0f rhs %.0f\n", got, res.n_faults, tc.n_steps, tc.n_rhs);
    free(ctrl);
    free(truth);
    free(noise);
    free(rec);
    return 0;
}
