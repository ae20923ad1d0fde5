/*
 * fuzz_driver.c: seeded stress of the generated controller, gains and planner under hostile
 * inputs, built with ASan + UBSan (-fno-sanitize-recover) in both precisions by
 * tests/verify/test_fuzz.py. The invariants are those of fuzz_common.h.
 *
 *   fuzz_driver SEED N_LOOP N_RANDOM N_GAINS N_PLANS
 *
 * N_LOOP   closed-loop steps: the controller drives the generated truth plant (pam_truth_rk4_step)
 *          along a random sinusoidal reference, with a random load and spool lag; one sample in
 *          a thousand is a glitch (NaN, +-Inf, a subnormal, a huge finite value, a value just
 *          outside its range), one in ten thousand corrupts a state variable; an episode restarts
 *          every 3000 steps or when the plant leaves its physical range;
 * N_RANDOM steps on random inputs from the same alphabet (no plant), the state carried along;
 * N_GAINS  random parameter sets (each field scaled by 10^U(-6,6), sign-flipped or replaced by
 *          a special value) through pam_gains_compute;
 * N_PLANS  random plans (limits and positions from the alphabet) evaluated at 8 times, half of
 *          them pam_traj_plan (rest to rest), half pam_traj_replan from a hostile current state.
 *
 * Half of the closed-loop episodes follow a sinusoid, half a planned move (pam_traj_plan between
 * random positions under random plausible limits, re-targeted at random with pam_traj_replan).
 *
 * Prints one line "key=value ..." and exits 1 when a hard invariant was violated.
 */
#include <stdlib.h>

#include "fuzz_common.h"

typedef struct {
    uint64_t s;
} rng_t;

static uint64_t rng_next(rng_t *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double unif(rng_t *r)
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

static pam_real uniform(rng_t *r, pam_real lo, pam_real hi)
{
    return (pam_real)((double)lo + ((double)hi - (double)lo) * unif(r));
}

/* A hostile value for a quantity whose valid range is [lo, hi]. */
static pam_real special(rng_t *r, pam_real lo, pam_real hi)
{
    switch (rng_next(r) % 20u) {
    case 0: return (pam_real)NAN;
    case 1: return (pam_real)INFINITY;
    case 2: return -(pam_real)INFINITY;
    case 3: return PAM_REAL_MIN * PAM_R(0.25); /* subnormal */
    case 4: return -PAM_REAL_MIN * PAM_R(0.25);
    case 5: return PAM_R(0.0);
    case 6: return -PAM_R(0.0);
    case 7: return PAM_REAL_MAX;
    case 8: return -PAM_REAL_MAX;
    case 9: return PAM_R(1e30);
    case 10: return FZ_NEXTAFTER(PAM_R(1e30), PAM_REAL_MAX);
    case 11: return FZ_NEXTAFTER(PAM_R(1e30), PAM_R(0.0));
    case 12: return FZ_NEXTAFTER(lo, -PAM_REAL_MAX); /* just outside */
    case 13: return FZ_NEXTAFTER(hi, PAM_REAL_MAX);
    case 14: return lo; /* just inside */
    case 15: return hi;
    case 16: return (pam_real)((double)lo - 1e3 * unif(r));
    case 17: return (pam_real)((double)hi + 1e3 * unif(r));
    default: return uniform(r, lo, hi);
    }
}

/* Plausible (uniform in the range) with probability 3/4, else hostile. */
static pam_real pick(rng_t *r, pam_real lo, pam_real hi)
{
    return (rng_next(r) % 4u) ? uniform(r, lo, hi) : special(r, lo, hi);
}

static pam_real area(const pam_params_t *p, pam_real z)
{
    pam_real a = PAM_R(0.0);
    int i;
    for (i = 5; i >= 0; --i) {
        a = a * z + p->muscle_area_coeffs[i];
    }
    return a;
}

static void closed_loop(rng_t *r, fz_stats_t *s, const pam_params_t *prm, const pam_gains_t *g,
                        long n)
{
    const pam_real zmin = prm->controller_z_min_m;
    const pam_real zmax = prm->controller_z_max_m;
    const pam_real pvalid = prm->controller_pressure_valid_max_Pa;
    const pam_real ts = prm->controller_sample_period_s;
    pam_real x[PAM_N_TRUTH_STATES], xn[PAM_N_TRUTH_STATES], zc = PAM_R(0.0), amp = PAM_R(0.0), w = PAM_R(0.0), mass = PAM_R(0.0);
    pam_real tau = PAM_R(0.003);
    pam_real plan[PAM_N_PLAN];
    long t_plan = 0;
    int planned = 0;
    pam_state_t st;
    pam_output_t out;
    long k, t = 0;
    int restart = 1;
    for (k = 0; k < n; ++k, ++t) {
        pam_meas_t y;
        pam_ref_t ref;
        pam_real ph;
        int i;
        if (restart || t >= 3000) {
            zc = uniform(r, zmin + PAM_R(0.03), zmax - PAM_R(0.03));
            amp = uniform(r, PAM_R(0.0), PAM_R(0.025));
            w = uniform(r, PAM_R(0.2), PAM_R(12.0));
            mass = prm->load_mass_kg * uniform(r, PAM_R(0.6), PAM_R(1.4));
            tau = uniform(r, PAM_R(0.001), PAM_R(0.02));
            x[1] = zc + uniform(r, -PAM_R(0.02), PAM_R(0.02));
            x[0] = prm->gas_ambient_pressure_Pa + mass * prm->load_gravity_m_per_s2 / area(prm, x[1]);
            x[0] *= uniform(r, PAM_R(0.8), PAM_R(1.2));
            x[2] = uniform(r, -PAM_R(0.05), PAM_R(0.05));
            x[3] = prm->valve_safe_voltage_V;
            t = 0;
            restart = 0;
            planned = (rng_next(r) % 2u) == 0u;
            if (planned) {
                pam_traj_plan(x[1], uniform(r, zmin, zmax), uniform(r, PAM_R(0.02), PAM_R(0.5)),
                              uniform(r, PAM_R(0.2), PAM_R(5.0)), uniform(r, PAM_R(5.0), PAM_R(500.0)),
                              plan);
                t_plan = 0;
            }
        }
        if (planned) {
            pam_traj_eval(plan, (pam_real)(t - t_plan) * ts, &ref);
            if (rng_next(r) % 1500u == 0u) { /* re-target mid-move from the current reference */
                pam_traj_replan(&ref, uniform(r, zmin, zmax), uniform(r, PAM_R(0.02), PAM_R(0.5)),
                                uniform(r, PAM_R(0.2), PAM_R(5.0)),
                                uniform(r, PAM_R(5.0), PAM_R(500.0)), plan);
                t_plan = t;
            }
        } else {
            ph = w * (pam_real)t * ts;
            ref.z_m = zc + amp * (pam_real)sin((double)ph);
            ref.zdot_m_per_s = amp * w * (pam_real)cos((double)ph);
            ref.zddot_m_per_s2 = -amp * w * w * (pam_real)sin((double)ph);
            ref.zdddot_m_per_s3 = -amp * w * w * w * (pam_real)cos((double)ph);
        }
        y.z_m = x[1] + uniform(r, -PAM_R(1e-6), PAM_R(1e-6));
        y.p_Pa = x[0] + uniform(r, -PAM_R(200.0), PAM_R(200.0));
        if (t == 0) {
            (void)pam_ctrl_init(prm, g, &y, &ref, 0u, &st);
        }
        if (rng_next(r) % 1000u == 0u) { /* a glitch in one signal */
            switch (rng_next(r) % 6u) {
            case 0: y.z_m = special(r, zmin, zmax); break;
            case 1: y.p_Pa = special(r, PAM_R(0.0), pvalid); break;
            case 2: ref.z_m = special(r, zmin, zmax); break;
            case 3: ref.zdot_m_per_s = special(r, -PAM_R(1.0), PAM_R(1.0)); break;
            case 4: ref.zddot_m_per_s2 = special(r, -PAM_R(10.0), PAM_R(10.0)); break;
            default: ref.zdddot_m_per_s3 = special(r, -PAM_R(1e3), PAM_R(1e3)); break;
            }
        }
        if (rng_next(r) % 10000u == 0u) { /* a corrupted state variable */
            ((pam_real *)&st)[rng_next(r) % (uint64_t)FZ_NREAL(pam_state_t)] =
                special(r, -PAM_R(1e3), PAM_R(1e3));
        }
        (void)fz_step(s, prm, g, &st, &y, &ref, &out);
        pam_truth_rk4_step(prm, x, out.valve_V, mass, tau, ts, xn);
        for (i = 0; i < 4; ++i) {
            x[i] = xn[i];
        }
        if (!fz_all_finite(x, 4) || x[1] < -PAM_R(0.5) || x[1] > PAM_R(2.0) ||
            x[0] < PAM_R(0.0) || x[0] > PAM_R(1e7)) {
            restart = 1; /* the plant left its physical range (the controller held the air) */
        }
    }
}

static void random_inputs(rng_t *r, fz_stats_t *s, const pam_params_t *prm, const pam_gains_t *g,
                          long n)
{
    const pam_real zmin = prm->controller_z_min_m;
    const pam_real zmax = prm->controller_z_max_m;
    pam_state_t st;
    pam_output_t out;
    pam_meas_t y = {PAM_R(0.1), PAM_R(3e5)};
    pam_ref_t ref = {PAM_R(0.1), PAM_R(0.0), PAM_R(0.0), PAM_R(0.0)};
    long k;
    (void)pam_ctrl_init(prm, g, &y, &ref, 0u, &st);
    for (k = 0; k < n; ++k) { /* each signal hostile with probability 1/4, else plausible */
        y.z_m = pick(r, zmin, zmax);
        y.p_Pa = (rng_next(r) % 4u)
                     ? uniform(r, prm->gas_ambient_pressure_Pa, prm->gas_supply_pressure_Pa)
                     : special(r, PAM_R(0.0), prm->controller_pressure_valid_max_Pa);
        ref.z_m = pick(r, zmin, zmax);
        ref.zdot_m_per_s = pick(r, -PAM_R(0.5), PAM_R(0.5));
        ref.zddot_m_per_s2 = pick(r, -PAM_R(5.0), PAM_R(5.0));
        ref.zdddot_m_per_s3 = pick(r, -PAM_R(500.0), PAM_R(500.0));
        if (rng_next(r) % 50u == 0u) {
            ((pam_real *)&st)[rng_next(r) % (uint64_t)FZ_NREAL(pam_state_t)] =
                special(r, -PAM_R(1e4), PAM_R(1e4));
        }
        if (rng_next(r) % 500u == 0u) {
            (void)pam_ctrl_init(prm, g, &y, &ref, 0u, &st);
        }
        (void)fz_step(s, prm, g, &st, &y, &ref, &out);
    }
}

static void random_gains(rng_t *r, fz_stats_t *s, long n)
{
    long k;
    for (k = 0; k < n; ++k) {
        pam_params_t p = pam_default_params;
        pam_real *v = (pam_real *)&p;
        int i;
        for (i = 0; i < FZ_NREAL(pam_params_t); ++i) {
            const uint64_t what = rng_next(r) % 20u;
            if (what < 5u) {
                v[i] *= (pam_real)pow(10.0, -6.0 + 12.0 * unif(r));
            } else if (what == 5u) {
                v[i] = -v[i];
            } else if (what == 6u) {
                v[i] = special(r, -PAM_R(1.0), PAM_R(1.0));
            }
        }
        fz_check_gains(s, &p);
    }
}

static void random_plans(rng_t *r, fz_stats_t *s, const pam_params_t *prm, long n)
{
    const pam_real zmin = prm->controller_z_min_m;
    const pam_real zmax = prm->controller_z_max_m;
    long k;
    for (k = 0; k < n; ++k) {
        pam_real plan[PAM_N_PLAN];
        pam_real t[8];
        const int plausible = (rng_next(r) % 2u) == 0u;
        const pam_real z0 = plausible ? uniform(r, zmin, zmax) : special(r, zmin, zmax);
        const pam_real z1 = plausible ? uniform(r, zmin, zmax) : special(r, zmin, zmax);
        const pam_real v = plausible ? uniform(r, PAM_R(0.01), PAM_R(1.0)) : special(r, PAM_R(0.0), PAM_R(1.0));
        const pam_real a = plausible ? uniform(r, PAM_R(0.1), PAM_R(10.0)) : special(r, PAM_R(0.0), PAM_R(10.0));
        const pam_real j = plausible ? uniform(r, PAM_R(1.0), PAM_R(1e3)) : special(r, PAM_R(0.0), PAM_R(1e3));
        int i;
        if (k % 2 == 0) {
            pam_traj_plan(z0, z1, v, a, j, plan);
        } else {
            pam_ref_t now;
            now.z_m = z0;
            now.zdot_m_per_s = plausible ? uniform(r, -PAM_R(1.0), PAM_R(1.0)) : special(r, -PAM_R(1.0), PAM_R(1.0));
            now.zddot_m_per_s2 = plausible ? uniform(r, -PAM_R(10.0), PAM_R(10.0)) : special(r, -PAM_R(10.0), PAM_R(10.0));
            now.zdddot_m_per_s3 = special(r, -PAM_R(1e3), PAM_R(1e3));
            pam_traj_replan(&now, z1, v, a, j, plan);
        }
        for (i = 0; i < 8; ++i) {
            t[i] = (i < 5) ? uniform(r, -PAM_R(0.5), PAM_R(5.0)) : special(r, PAM_R(0.0), PAM_R(10.0));
        }
        fz_check_plan(s, plan, t, 8);
    }
}

int main(int argc, char **argv)
{
    rng_t r;
    fz_stats_t s;
    pam_gains_t g;
    long n_loop, n_random, n_gains, n_plans;
    unsigned int gst;
    if (argc != 6) {
        fprintf(stderr, "usage: %s SEED N_LOOP N_RANDOM N_GAINS N_PLANS\n", argv[0]);
        return 2;
    }
    r.s = strtoull(argv[1], NULL, 10);
    n_loop = strtol(argv[2], NULL, 10);
    n_random = strtol(argv[3], NULL, 10);
    n_gains = strtol(argv[4], NULL, 10);
    n_plans = strtol(argv[5], NULL, 10);
    memset(&s, 0, sizeof s);
    gst = pam_gains_compute(&pam_default_params, &g);
    if (gst != 0u) {
        fprintf(stderr, "the default parameters give gains status %u\n", gst);
        return 1;
    }
    closed_loop(&r, &s, &pam_default_params, &g, n_loop);
    random_inputs(&r, &s, &pam_default_params, &g, n_random);
    random_gains(&r, &s, n_gains);
    random_plans(&r, &s, &pam_default_params, n_plans);
    printf("steps=%ld faults=%llu gain_sets=%ld gains_bad=%llu plans=%ld plans_valid=%llu "
           "checks=%llu violations=%llu I1=%llu I2=%llu I3=%llu I4=%llu I5=%llu I6=%llu I7=%llu "
           "I8=%llu\n",
           n_loop + n_random, s.faults, n_gains, s.gains_bad, n_plans, s.plans_valid, s.checks,
           fz_hard_violations(&s), s.violations[1], s.violations[2], s.violations[3],
           s.violations[4], s.violations[5], s.violations[6], s.violations[7], s.violations[8]);
    return fz_hard_violations(&s) == 0u ? 0 : 1;
}
