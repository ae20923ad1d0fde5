/*
 * hal_rig.c: hal.h on the independent truth plant, with the experiments' fixtures (hal_rig.h).
 */
#include "hal_rig.h"

#include <math.h>
#include <string.h>

#include "hal.h"
#include "pam_experiments.h"

#define HAL_RIG_SUBSTEPS 4 /* RK4 steps per sample of the vessel and clamped fixtures (0.25 ms: the
                            * 100 Hz spool at w h = 0.16) */
#define HAL_RIG_MAX_DELAY 8

static pam_rig_t rig;
static pam_rig_integ_t integ;
static hal_rig_config_t cfg;
static double x[PAM_RIG_NX];
static double mass_kg;
static double vessel_m3;
static double ubuf[HAL_RIG_MAX_DELAY + 1];
static int delay;
static int fixture;
static double z_meas_m, p_meas_Pa;
static uint64_t rng;
static double spare;
static int has_spare;
static FILE *sink;
static double sink_credit;
static uint32_t asked;
static double asked_value;
static long ask_tick;
static hal_rig_stats_t stats;

static uint64_t next_u64(void)
{
    uint64_t z = (rng += 0x9E3779B97F4A7C15ull); /* splitmix64 */
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double uniform(void)
{
    return ((double)(next_u64() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double gauss(void) /* Box-Muller */
{
    double r, a;
    if (has_spare) {
        has_spare = 0;
        return spare;
    }
    r = sqrt(-2.0 * log(uniform()));
    a = 6.283185307179586 * uniform();
    spare = r * sin(a);
    has_spare = 1;
    return r * cos(a);
}

static void measure(void)
{
    const double p_last = p_meas_Pa;
    pam_rig_measure(&rig, x, cfg.noise_Pa * gauss(), &z_meas_m, &p_meas_Pa);
    if (stats.p_stuck_tick < 0 && fixture == HAL_RIG_MUSCLE && x[1] > cfg.p_stuck_above_m) {
        stats.p_stuck_tick = stats.n_ticks; /* a stuck pressure sensor (supervision's case) */
    }
    if (stats.p_stuck_tick >= 0) {
        p_meas_Pa = p_last;
    }
}

void hal_rig_setup(const pam_rig_params_t *prm, const hal_rig_config_t *c, FILE *log)
{
    int i;
    pam_rig_prepare(prm, &rig);
    cfg = *c;
    pam_rig_integ_init(0.25 * cfg.period_s, &integ);
    mass_kg = cfg.mass_kg;
    pam_rig_rest_state(&rig, cfg.z_stop_m, 0.0, x); /* vented, on the stop */
    delay = (int)prm->delay;
    delay = delay < 0 ? 0 : (delay > HAL_RIG_MAX_DELAY ? HAL_RIG_MAX_DELAY : delay);
    for (i = 0; i <= HAL_RIG_MAX_DELAY; ++i) {
        ubuf[i] = prm->u_zero;
    }
    fixture = HAL_RIG_MUSCLE;
    vessel_m3 = 0.0;
    rng = cfg.seed;
    has_spare = 0;
    sink = log;
    sink_credit = 0.0;
    asked = PAM_EXP_ASK_NONE;
    asked_value = 0.0;
    ask_tick = 0;
    memset(&stats, 0, sizeof stats);
    stats.p_stuck_tick = -1;
    stats.valve_V = prm->u_zero;
    p_meas_Pa = rig.p.p0;
    measure();
}

void hal_rig_stats(hal_rig_stats_t *s)
{
    *s = stats;
    s->fixture = fixture;
}

int32_t hal_encoder_read(void)
{
    return (int32_t)floor(z_meas_m / (double)PAM_HAL_ENCODER_M_PER_COUNT + 0.5);
}

pam_real hal_pressure_read(void)
{
    return (pam_real)p_meas_Pa;
}

/* the vessel or the clamped muscle: the plant's spool and sensor, its own pressure law */
static void fixture_rhs(const double s[PAM_RIG_NX], double u, double ds[PAM_RIG_NX])
{
    pam_rig_rhs(&rig, s, u, mass_kg, ds);
    if (fixture == HAL_RIG_VESSEL) {
        ds[0] = rig.RT / vessel_m3 * pam_rig_valve_flow(&rig, s[0], s[3]);
    }
    ds[1] = 0.0;
    ds[2] = 0.0;
    ds[5] = 0.0;
}

static void fixture_advance(double u)
{
    const double h = cfg.period_s / HAL_RIG_SUBSTEPS;
    double k1[PAM_RIG_NX], k2[PAM_RIG_NX], k3[PAM_RIG_NX], k4[PAM_RIG_NX], y[PAM_RIG_NX];
    int n, i;
    for (n = 0; n < HAL_RIG_SUBSTEPS; ++n) {
        fixture_rhs(x, u, k1);
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + 0.5 * h * k1[i];
        fixture_rhs(y, u, k2);
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + 0.5 * h * k2[i];
        fixture_rhs(y, u, k3);
        for (i = 0; i < PAM_RIG_NX; ++i) y[i] = x[i] + h * k3[i];
        fixture_rhs(y, u, k4);
        for (i = 0; i < PAM_RIG_NX; ++i) {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

/* the simulated operator does what was asked when the delay has passed */
static void operator_act(void)
{
    switch (asked) {
    case PAM_EXP_ASK_CONNECT_VESSEL:
        fixture = HAL_RIG_VESSEL;
        vessel_m3 = asked_value;
        x[0] = rig.p.p0;
        x[6] = rig.p.p0;
        break;
    case PAM_EXP_ASK_CONNECT_MUSCLE:
    case PAM_EXP_ASK_UNCLAMP:
        fixture = HAL_RIG_MUSCLE;
        x[0] = rig.p.p0; /* the muscle was vented (or disconnected at ambient) */
        x[6] = rig.p.p0;
        x[1] = cfg.z_stop_m;
        x[2] = 0.0;
        pam_rig_integ_init(0.25 * cfg.period_s, &integ);
        break;
    case PAM_EXP_ASK_CLAMP:
        fixture = HAL_RIG_CLAMPED;
        x[1] = asked_value;
        x[2] = 0.0;
        break;
    case PAM_EXP_ASK_SET_LOAD:
        mass_kg = cfg.load_factor * asked_value;
        break;
    default:
        break;
    }
}

void hal_valve_write(pam_real volts)
{
    int i, rc;
    for (i = HAL_RIG_MAX_DELAY; i > 0; --i) {
        ubuf[i] = ubuf[i - 1];
    }
    ubuf[0] = (double)volts;
    stats.valve_V = (double)volts;
    if (stats.integration_error == PAM_RIG_OK) {
        if (fixture == HAL_RIG_MUSCLE) {
            rc = pam_rig_advance(&rig, x, ubuf[delay], mass_kg, cfg.period_s, &integ);
            if (rc != PAM_RIG_OK) {
                stats.integration_error = rc;
            }
            if (x[1] < cfg.z_stop_m) { /* the bottom stop: an inelastic contact */
                x[1] = cfg.z_stop_m;
                x[2] = x[2] > 0.0 ? x[2] : 0.0;
            }
        } else {
            fixture_advance(ubuf[delay]);
        }
    }
    stats.n_ticks += 1;
    if (cfg.link_bytes_per_s > 0.0) { /* a UART sends this many bytes per period, FIFO 16 */
        const double cap = cfg.link_bytes_per_s * cfg.period_s;
        sink_credit = sink_credit + cap > cap + 16.0 ? cap + 16.0 : sink_credit + cap;
    }
    measure();
}

uint32_t hal_log_write(const uint8_t *bytes, uint32_t n)
{
    uint32_t take = n;
    if (cfg.link_bytes_per_s > 0.0) { /* the UART's bytes of this period (hal_valve_write) */
        take = (double)n <= sink_credit ? n : (uint32_t)sink_credit;
        sink_credit -= (double)take;
    }
    if (take > 0u && sink != NULL) {
        stats.n_written += (long)fwrite(bytes, 1u, take, sink);
    }
    return take;
}

void hal_operator_request(uint32_t ask, pam_real value, const char *text)
{
    asked = ask;
    asked_value = (double)value;
    ask_tick = stats.n_ticks;
    stats.n_requests += 1;
    if (cfg.verbose) {
        fprintf(stderr, "operator: %s (%g)\n", text, asked_value);
    }
}

int32_t hal_operator_poll(uint32_t ask)
{
    if (ask != asked || (double)(stats.n_ticks - ask_tick) * cfg.period_s < cfg.operator_delay_s) {
        return 0;
    }
    if (cfg.operator_aborts_at > 0 && stats.n_requests == (long)cfg.operator_aborts_at) {
        return -1;
    }
    operator_act();
    asked = PAM_EXP_ASK_NONE;
    return 1;
}
