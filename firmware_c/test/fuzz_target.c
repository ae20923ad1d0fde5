/*
 * fuzz_target.c: libFuzzer target of the generated controller and gains (issue 13).
 *
 * Input bytes: the first selects the mode; the rest is consumed in records.
 *   mode 0:    controller. Each record is one sample: a flags byte and six reals (meas z, p,
 *              ref z, zdot, zddot, zdddot). A flag bit per real chooses raw bits (any value,
 *              NaN and Inf included) or the value mapped into its plausible range; flag bit 6
 *              corrupts a state variable with the next real; flag bit 7 re-initialises.
 *   mode 1:    gains. The reals overwrite fields of the default parameter set (raw or as a
 *              factor 10^[-8, 8] of the default), the set goes through pam_gains_compute.
 *   mode 2:    planner. Records of a flags byte and five reals (z0, z1, v_max, a_max, j_max;
 *              raw or mapped into a plausible range) and four evaluation times; flag bit 6
 *              replans from a current state (three more reals: velocity, acceleration, jerk).
 * The invariants of fuzz_common.h are checked after every call; a violation aborts (a crash
 * for libFuzzer). Build: clang -fsanitize=fuzzer,address,undefined (tests/verify/test_fuzz.py).
 */
#include <stdlib.h>

#include "fuzz_common.h"

typedef struct {
    const uint8_t *p;
    size_t n;
} fz_in_t;

static int take(fz_in_t *in, void *dst, size_t k)
{
    if (in->n < k) {
        return 0;
    }
    memcpy(dst, in->p, k);
    in->p += k;
    in->n -= k;
    return 1;
}

/* A real from the input: raw bits, or mapped into [lo, hi] (unsigned fraction of the bits). */
static pam_real real_from(fz_in_t *in, int raw, pam_real lo, pam_real hi)
{
    pam_real x = PAM_R(0.0);
    uint32_t u = 0u;
    if (raw) {
        (void)take(in, &x, sizeof x);
        return x;
    }
    (void)take(in, &u, sizeof u);
    return lo + (hi - lo) * (pam_real)((double)u / 4294967295.0);
}

static fz_stats_t stats;

static void fail_if_violated(void)
{
    if (fz_hard_violations(&stats) != 0u) {
        abort();
    }
}

static void fuzz_controller(fz_in_t *in)
{
    const pam_params_t *prm = &pam_default_params;
    const pam_gains_t *g = &pam_default_gains;
    const pam_real zmin = prm->controller_z_min_m, zmax = prm->controller_z_max_m;
    pam_meas_t y = {PAM_R(0.15), PAM_R(3e5)};
    pam_ref_t r = {PAM_R(0.15), PAM_R(0.0), PAM_R(0.0), PAM_R(0.0)};
    pam_state_t st;
    pam_output_t out;
    uint8_t flags;
    (void)pam_ctrl_init(prm, g, &y, &r, 0u, &st);
    while (take(in, &flags, 1u)) {
        y.z_m = real_from(in, flags & 1u, zmin, zmax);
        y.p_Pa = real_from(in, flags & 2u, prm->gas_ambient_pressure_Pa, prm->gas_supply_pressure_Pa);
        r.z_m = real_from(in, flags & 4u, zmin, zmax);
        r.zdot_m_per_s = real_from(in, flags & 8u, -PAM_R(0.5), PAM_R(0.5));
        r.zddot_m_per_s2 = real_from(in, flags & 16u, -PAM_R(5.0), PAM_R(5.0));
        r.zdddot_m_per_s3 = real_from(in, flags & 32u, -PAM_R(500.0), PAM_R(500.0));
        if (flags & 64u) {
            uint8_t which = 0u;
            (void)take(in, &which, 1u);
            ((pam_real *)&st)[which % (unsigned)FZ_NREAL(pam_state_t)] = real_from(in, 1, PAM_R(0.0), PAM_R(0.0));
        }
        if (flags & 128u) {
            (void)pam_ctrl_init(prm, g, &y, &r, 0u, &st);
        }
        (void)fz_step(&stats, prm, g, &st, &y, &r, &out);
        fail_if_violated();
    }
}

static void fuzz_gains(fz_in_t *in)
{
    pam_params_t p = pam_default_params;
    pam_real *v = (pam_real *)&p;
    uint8_t sel[2];
    while (take(in, sel, 2u)) {
        const int i = sel[0] % FZ_NREAL(pam_params_t);
        if (sel[1] & 1u) {
            v[i] = real_from(in, 1, PAM_R(0.0), PAM_R(0.0));
        } else {
            v[i] *= (pam_real)pow(10.0, (double)real_from(in, 0, -PAM_R(8.0), PAM_R(8.0)));
        }
    }
    fz_check_gains(&stats, &p);
    fail_if_violated();
}

static void fuzz_planner(fz_in_t *in)
{
    const pam_real zmin = pam_default_params.controller_z_min_m;
    const pam_real zmax = pam_default_params.controller_z_max_m;
    uint8_t flags;
    while (take(in, &flags, 1u)) {
        pam_real plan[PAM_N_PLAN];
        pam_real t[4];
        const pam_real z0 = real_from(in, flags & 1u, zmin, zmax);
        const pam_real z1 = real_from(in, flags & 2u, zmin, zmax);
        const pam_real v = real_from(in, flags & 4u, PAM_R(0.0), PAM_R(1.0));
        const pam_real a = real_from(in, flags & 8u, PAM_R(0.0), PAM_R(10.0));
        const pam_real j = real_from(in, flags & 16u, PAM_R(0.0), PAM_R(1e3));
        int i;
        for (i = 0; i < 4; ++i) {
            t[i] = real_from(in, flags & 32u, -PAM_R(1.0), PAM_R(10.0));
        }
        if (flags & 64u) {
            pam_ref_t now;
            now.z_m = z0;
            now.zdot_m_per_s = real_from(in, flags & 128u, -PAM_R(1.0), PAM_R(1.0));
            now.zddot_m_per_s2 = real_from(in, flags & 128u, -PAM_R(10.0), PAM_R(10.0));
            now.zdddot_m_per_s3 = real_from(in, flags & 128u, -PAM_R(1e3), PAM_R(1e3));
            pam_traj_replan(&now, z1, v, a, j, plan);
        } else {
            pam_traj_plan(z0, z1, v, a, j, plan);
        }
        fz_check_plan(&stats, plan, t, 4);
        fail_if_violated();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in_t in;
    if (size < 1u) {
        return 0;
    }
    in.p = data + 1;
    in.n = size - 1u;
    switch (data[0] % 3u) {
    case 1: fuzz_gains(&in); break;
    case 2: fuzz_planner(&in); break;
    default: fuzz_controller(&in); break;
    }
    return 0;
}
