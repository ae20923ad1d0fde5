/*
 * bench_casadi_mx.c: the earlier, not like-for-like baseline. The whole step as ONE MX
 * casadi.Function (the governor -> ctrl_update -> ctrl_output; the governor's restart during a
 * safe stop left out, the valve's flow computed inside each kernel) exported with
 * Function.generate (baseline.c, baseline_data.h written by benchmarks/bench_step.py). The MX
 * function calls the SX kernels and copies their arguments: slower than CasADi can be.
 */
#include "bench_variants.h"
#include "baseline_data.h"

int baseline_step(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w,
                  int mem);

static casadi_real st[BASE_N_STATE];
static casadi_int iw[BASELINE_SZ_IW + 1];
static casadi_real w[BASELINE_SZ_W + 1];

static void init(const double in[6])
{
    int i;
    (void)in;
    for (i = 0; i < BASE_N_STATE; ++i) {
        st[i] = base_state0[i];
    }
}

static double step(const double in[6])
{
    casadi_real y[2], r[4], u, status;
    const casadi_real *arg[BASELINE_SZ_ARG];
    casadi_real *res[BASELINE_SZ_RES];
    int j;
    y[0] = in[0];
    y[1] = in[1];
    for (j = 0; j < 4; ++j) {
        r[j] = in[2 + j];
    }
    arg[0] = base_prm;
    arg[1] = base_gains;
    arg[2] = st;
    arg[3] = y;
    arg[4] = r;
    res[0] = &u;
    res[1] = st;
    res[2] = &status;
    baseline_step(arg, res, iw, w, 0);
    return u;
}

const bench_variant_t bench_casadi_mx = {"bench_casadi_mx", init, step};
