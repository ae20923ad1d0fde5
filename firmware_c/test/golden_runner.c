/*
 * golden_runner.c: pure-C check of the generated controller step against golden vectors
 * written by the Python reference (tests/support/golden.py). No Python involved.
 *
 * usage: golden_runner VECTORS_FILE
 * Runs pam_ctrl_init and pam_ctrl_step with pam_default_params/pam_default_gains on every
 * recorded sample, compares valve voltage, status and state with the expected values within
 * the file's tolerances for the compiled precision, prints "golden: N passed, M failed" and
 * exits 0 only if every sample passed. The same source runs on the Cortex-M4F under QEMU
 * (semihosting file I/O).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pam_controller.h"

#define GOLDEN_NCOL (1 + PAM_N_STATE) /* valve_V, then the state fields in struct order */

/* pam_state_t holds only pam_real members, in the order of the state layout */
typedef char golden_state_layout_check[(sizeof(pam_state_t) == PAM_N_STATE * sizeof(pam_real)) ? 1 : -1];

typedef struct {
    double rel;
    double abs_col[GOLDEN_NCOL];
} golden_tol_t;

static int read_tol(FILE *f, const char *want, golden_tol_t *t)
{
    char key[32];
    int i;
    if (fscanf(f, "%31s %lf", key, &t->rel) != 2 || strcmp(key, want) != 0) {
        return 0;
    }
    for (i = 0; i < GOLDEN_NCOL; ++i) {
        if (fscanf(f, "%lf", &t->abs_col[i]) != 1) {
            return 0;
        }
    }
    return 1;
}

static int read_doubles(FILE *f, double *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (fscanf(f, "%lf", &v[i]) != 1) {
            return 0;
        }
    }
    return 1;
}

static void to_inputs(const double in[6], pam_meas_t *y, pam_ref_t *r)
{
    y->z_m = (pam_real)in[0];
    y->p_Pa = (pam_real)in[1];
    r->z_m = (pam_real)in[2];
    r->zdot_m_per_s = (pam_real)in[3];
    r->zddot_m_per_s2 = (pam_real)in[4];
    r->zdddot_m_per_s3 = (pam_real)in[5];
}

static void state_values(const pam_state_t *s, double out[PAM_N_STATE])
{
    pam_real flat[PAM_N_STATE];
    int i;
    memcpy(flat, s, sizeof flat);
    for (i = 0; i < PAM_N_STATE; ++i) {
        out[i] = (double)flat[i];
    }
}

static int within(double got, double want, const golden_tol_t *t, int col)
{
    double d = got - want;
    double lim = t->rel * (want < 0.0 ? -want : want) + t->abs_col[col];
    return (d <= lim) && (-d <= lim);
}

int main(int argc, char **argv)
{
    FILE *f;
    char key[32];
    int version = 0, n = 0, k, i, passed = 0, failed = 0;
    golden_tol_t tol_d, tol_f;
    const golden_tol_t *tol;
    double in[6], exp_state[PAM_N_STATE], got[PAM_N_STATE];
    pam_meas_t y;
    pam_ref_t r;
    pam_state_t st;
    pam_output_t out;

    if (argc != 2) {
        fprintf(stderr, "usage: %s VECTORS_FILE\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "r");
    if (f == NULL) {
        fprintf(stderr, "golden: cannot open %s\n", argv[1]);
        return 2;
    }
    if (fscanf(f, "%31s %d", key, &version) != 2 || strcmp(key, "pamgen-golden") != 0 ||
        version != 2) {
        fprintf(stderr, "golden: %s is not a pamgen-golden 2 file\n", argv[1]);
        fclose(f);
        return 2;
    }
    /* skip the columns line */
    if (fscanf(f, "%31s", key) != 1 || strcmp(key, "columns") != 0) {
        fclose(f);
        return 2;
    }
    for (i = 0; i < GOLDEN_NCOL; ++i) {
        if (fscanf(f, "%31s", key) != 1) {
            fclose(f);
            return 2;
        }
    }
    if (fscanf(f, "%31s %d", key, &n) != 2 || strcmp(key, "n_steps") != 0 || n <= 0 ||
        !read_tol(f, "tol_double", &tol_d) || !read_tol(f, "tol_float", &tol_f)) {
        fprintf(stderr, "golden: bad header in %s\n", argv[1]);
        fclose(f);
        return 2;
    }
    tol = (sizeof(pam_real) == sizeof(float)) ? &tol_f : &tol_d;

    if (fscanf(f, "%31s", key) != 1 || strcmp(key, "init") != 0 || !read_doubles(f, in, 6) ||
        !read_doubles(f, exp_state, PAM_N_STATE)) {
        fprintf(stderr, "golden: bad init record\n");
        fclose(f);
        return 2;
    }
    to_inputs(in, &y, &r);
    (void)pam_ctrl_init(&pam_default_params, &pam_default_gains, &y, &r, 0u, &st);
    state_values(&st, got);
    for (i = 0; i < PAM_N_STATE; ++i) {
        if (!within(got[i], exp_state[i], tol, i + 1)) {
            printf("golden: init state[%d] = %.9g, expected %.9g\n", i, got[i], exp_state[i]);
            ++failed;
        }
    }

    for (k = 0; k < n; ++k) {
        double exp_u, u_tol_f, exp_status;
        golden_tol_t tol_k;
        unsigned int status;
        int ok = 1;
        if (fscanf(f, "%31s", key) != 1 || strcmp(key, "step") != 0 || !read_doubles(f, in, 6) ||
            !read_doubles(f, &exp_u, 1) || !read_doubles(f, &u_tol_f, 1) ||
            !read_doubles(f, &exp_status, 1) || !read_doubles(f, exp_state, PAM_N_STATE)) {
            fprintf(stderr, "golden: bad step record %d\n", k);
            fclose(f);
            return 2;
        }
        to_inputs(in, &y, &r);
        status = pam_ctrl_step(&pam_default_params, &pam_default_gains, &st, &y, &r, &out);
        state_values(&st, got);
        tol_k = *tol;
        if (tol == &tol_f) {
            tol_k.abs_col[0] = u_tol_f; /* the valve voltage's tolerance of this step */
        }
        if (!within((double)out.valve_V, exp_u, &tol_k, 0) || (double)status != exp_status) {
            ok = 0;
        }
        for (i = 0; i < PAM_N_STATE; ++i) {
            if (!within(got[i], exp_state[i], tol, i + 1)) {
                ok = 0;
            }
        }
        if (ok) {
            ++passed;
        } else {
            if (failed < 5) {
                printf("golden: step %d: valve %.9g V (expected %.9g), status %u (expected %.0f)\n",
                       k, (double)out.valve_V, exp_u, status, exp_status);
            }
            ++failed;
        }
    }
    fclose(f);
    printf("golden precision: %s\n", sizeof(pam_real) == sizeof(float) ? "float" : "double");
    printf("golden: %d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
