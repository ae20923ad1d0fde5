/*
 * bench_casadi_sx.c: a CodeGenerator baseline. casadi.CodeGenerator output for the law's SX
 * kernels (valve_flow, ref_governor, ref_governor_idle, ref_governor_rest, ref_governor_at_rest,
 * ref_governor_init, ctrl_init, ctrl_update, ctrl_output: law.c, law.h), called in the sequence
 * of pam_ctrl_step (the valve's flow at the measured pressure, the governor's test of being idle
 * (then the sample and its state pass) or its test at rest and its at-rest outputs or its step,
 * the law on the governed reference, the output on the law's effective
 * voltage; pam_ctrl_step's mode tests and status bits included) (law_data.h, written by
 * benchmarks/bench_step.py). Compiled once per variant (SX_VARIANT: bench_casadi_sx, the fair
 * one, and the labelled others; the kernels renamed by -D per copy).
 */
#include "bench_variants.h"
#include "law.h"
#include "law_data.h"

static casadi_real st[2][LAW_N_STATE]; /* double buffer: ctrl_update reads one, writes the other */
static casadi_real gst[2][LAW_N_GOV];  /* the governor's state, the same */
static int cur;
static casadi_real w_up[LAW_SZ_W + 1], w_out[LAW_SZ_W + 1];
static casadi_int iw[LAW_SZ_IW + 1];

static void init(const double in[6])
{
    casadi_real y[2], r[4], braked = 0.0, status;
    const casadi_real *arg[LAW_SZ_ARG];
    casadi_real *res[LAW_SZ_RES];
    y[0] = in[0];
    y[1] = in[1];
    r[0] = in[2];
    r[1] = r[2] = r[3] = 0.0;
    arg[0] = law_prm;
    arg[1] = law_gains;
    arg[2] = y;
    arg[3] = r;
    arg[4] = &braked;
    res[0] = st[0];
    res[1] = &status;
    cur = 0;
    ctrl_init(arg, res, iw, w_up, 0);
    arg[2] = y;
    arg[3] = r;
    res[0] = gst[0];
    ref_governor_init(arg, res, iw, w_up, 0);
}

static void governor_restart(const casadi_real y[2])
{
    /* as pam_ctrl_step during a safe stop or hold: at rest at the stop's reference */
    casadi_real rest[4];
    const casadi_real *arg[LAW_SZ_ARG];
    casadi_real *res[LAW_SZ_RES];
    rest[0] = st[cur][LAW_I_Z_REF_PREV];
    rest[1] = rest[2] = rest[3] = 0.0;
    arg[0] = law_prm;
    arg[1] = law_gains;
    arg[2] = y;
    arg[3] = rest;
    res[0] = gst[1 - cur]; /* the next sample's governor state (the step is not run) */
    ref_governor_init(arg, res, iw, w_up, 0);
}

static double step(const double in[6])
{
    casadi_real y[2], r[4], r_gov[4], e_V, diag[LAW_N_DIAG], status, gov_status, direct,
        u_direct, u, status_out, flow[2], rest, idle;
    const casadi_real *arg[LAW_SZ_ARG];
    casadi_real *res[LAW_SZ_RES];
    unsigned int bits;
    y[0] = in[0];
    y[1] = in[1];
    r[0] = in[2];
    r[1] = in[3];
    r[2] = in[4];
    r[3] = in[5];
    if (st[cur][LAW_I_SUP_MODE] == LAW_MODE_NOT_STARTED) {
        /* as pam_ctrl_step: refused start, the safe voltage, no kernel runs */
        st[cur][LAW_I_U_CMD] = LAW_SAFE_VOLTAGE;
        return LAW_SAFE_VOLTAGE;
    }
    /* as pam_ctrl_step: the valve's flow at the measured pressure, once, for both */
    arg[0] = law_prm;
    arg[1] = law_gains;
    arg[2] = y;
    res[0] = flow;
    valve_flow(arg, res, iw, w_up, 0);
    if (st[cur][LAW_I_SUP_MODE] != LAW_MODE_TRACKING) {
        /* as pam_ctrl_step: the governor rests at the stop's reference, its step not run */
        governor_restart(y);
        r_gov[0] = gst[1 - cur][0];
        r_gov[1] = gst[1 - cur][1];
        r_gov[2] = gst[1 - cur][2];
        r_gov[3] = 0.0;
        gov_status = 0.0;
    } else {
        /* as pam_ctrl_step: where the governor is idle it passes the sample and keeps its
         * state; another sample at rest where the governed sample rests takes the governor's
         * at-rest outputs */
        arg[0] = law_prm;
        arg[1] = law_gains;
        arg[2] = gst[cur];
        arg[3] = r;
        res[0] = &idle;
        ref_governor_idle(arg, res, iw, w_up, 0);
        if (idle != 0.0) {
            int i;
            for (i = 0; i < 4; ++i) {
                r_gov[i] = r[i];
            }
            for (i = 0; i < LAW_N_GOV; ++i) {
                gst[1 - cur][i] = gst[cur][i];
            }
            gov_status = 0.0;
        } else {
            res[0] = &rest;
            ref_governor_rest(arg, res, iw, w_up, 0);
            if (rest != 0.0) {
                arg[0] = law_prm;
                arg[1] = gst[cur];
                arg[2] = r;
                res[0] = r_gov;
                res[1] = gst[1 - cur];
                res[2] = &gov_status;
                ref_governor_at_rest(arg, res, iw, w_up, 0);
            } else {
                arg[0] = law_prm;
                arg[1] = law_gains;
                arg[2] = gst[cur];
                arg[3] = y;
                arg[4] = r;
                arg[5] = flow;
                res[0] = r_gov;
                res[1] = gst[1 - cur];
                res[2] = &gov_status;
                ref_governor(arg, res, iw, w_up, 0);
            }
        }
    }
    arg[0] = law_prm;
    arg[1] = law_gains;
    arg[3] = y;
    arg[2] = st[cur];
    arg[4] = r_gov;
    arg[5] = flow;
    res[0] = &e_V;
    res[1] = st[1 - cur];
    res[2] = diag;
    res[3] = &status;
    res[4] = &direct;
    res[5] = &u_direct;
    ctrl_update(arg, res, iw, w_up, 0);
    bits = (unsigned int)status | (unsigned int)gov_status;
    if ((bits & LAW_BIT_SAFE_STOP) != 0u) {
        bits &= ~LAW_BIT_REF_LIMITED;
    }
    status = (casadi_real)bits;
    arg[0] = law_prm;
    arg[1] = &e_V;
    arg[2] = &status;
    arg[3] = &direct;
    arg[4] = &u_direct;
    res[0] = &u;
    res[1] = &status_out;
    ctrl_output(arg, res, iw, w_out, 0);
    /* as pam_ctrl_step: the command is stored for the next sample's pressure prediction */
    st[1 - cur][LAW_I_U_CMD] = u;
    cur = 1 - cur;
    return u;
}

#ifndef SX_VARIANT
#define SX_VARIANT bench_casadi_sx
#endif
#define SX_STR2(x) #x
#define SX_STR(x) SX_STR2(x)

const bench_variant_t SX_VARIANT = {SX_STR(SX_VARIANT), init, step};
