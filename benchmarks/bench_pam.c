/*
 * bench_pam.c: the generated pam_ctrl_step as a benchmark variant. Compiled once per generated
 * copy: -DBP=<prefix> -DBP_VARIANT=<variant name> (pam: double; pamf: a copy generated with
 * --prefix pamf and compiled with PAMF_USE_FLOAT), -DBP_HEADER=<its controller header>.
 */
#include "bench_variants.h"

#define BP_CAT_(a, b) a##_##b
#define BP_CAT(a, b) BP_CAT_(a, b)
#define BP_STR_(a) #a
#define BP_STR(a) BP_STR_(a)
#include BP_HEADER /* -DBP_HEADER='"<prefix>_controller.h"' */

#define REAL BP_CAT(BP, real)

static BP_CAT(BP, state_t) st;

static void set_inputs(const double in[6], BP_CAT(BP, meas_t) *y, BP_CAT(BP, ref_t) *r)
{
    y->z_m = (REAL)in[0];
    y->p_Pa = (REAL)in[1];
    r->z_m = (REAL)in[2];
    r->zdot_m_per_s = (REAL)in[3];
    r->zddot_m_per_s2 = (REAL)in[4];
    r->zdddot_m_per_s3 = (REAL)in[5];
}

static void init(const double in[6])
{
    BP_CAT(BP, meas_t) y;
    BP_CAT(BP, ref_t) r;
    set_inputs(in, &y, &r);
    r.zdot_m_per_s = r.zddot_m_per_s2 = r.zdddot_m_per_s3 = (REAL)0;
    /* unbraked; a refused start would leave the step at the safe voltage (the checksum shows it) */
    (void)BP_CAT(BP, ctrl_init)(&BP_CAT(BP, default_params), &BP_CAT(BP, default_gains), &y, &r,
                                0u, &st);
}

static double step(const double in[6])
{
    BP_CAT(BP, meas_t) y;
    BP_CAT(BP, ref_t) r;
    BP_CAT(BP, output_t) out;
    set_inputs(in, &y, &r);
    (void)BP_CAT(BP, ctrl_step)(&BP_CAT(BP, default_params), &BP_CAT(BP, default_gains), &st, &y,
                                &r, &out);
    return (double)out.valve_V;
}

const bench_variant_t BP_VARIANT = {BP_STR(BP_VARIANT), init, step};
