/*
 * paths.c: every path of pam_ctrl_step on the Cortex-M4F, each forced by injected measurements
 * (make target-report: firmware_c/tools/target_paths.py).
 *
 * Each scenario is the fig5 closed loop (loop.c, the simulated rig of hal_sim.c, 90 kg at rest
 * at 300 mm, the move to 50 mm from sample 500) with one injection:
 *
 *  - at the sensors: the image is linked with -Wl,--wrap=hal_encoder_read,--wrap=hal_pressure_read,
 *    so every read of the loop (the one in pam_fw_init included: read 0; sample k is read k+1)
 *    goes through the fault below (set, add, hold at the last good reading, scale);
 *  - at the step's inputs, for what no sensor of this board can produce (a non-finite position
 *    from an integer encoder, a reference outside the range, a corrupted state or disturbance
 *    estimate): the value is
 *    overwritten after the sensors are sampled and the reference is evaluated; a reference the
 *    rig cannot follow (a 3 Hz sine added to the planned move) is what the reference governor
 *    limits (REF_LIMITED), as one that runs into an end of the range (a ramp added to it).
 *
 * In the samples of a scenario's timing windows the step is measured as in bench.c: REPS calls
 * from a copy of the state between two SysTick reads (-icount shift=0: 40 instructions per
 * count), minus the empty loop; then one more call from a copy with the stack below it painted
 * (measure.h): the bytes it overwrote. Then the loop's own call updates the state.
 *
 * usage:
 *   paths                     every scenario: one line per timed sample
 *       paths reps=R instr_per_count=40 empty_reps=E empty_counts=C words=W
 *       scenario S NAME
 *       t S K COUNTS STATUS STACK_BYTES START_STATUS (pam_ctrl_init's result)
 *   paths --dump S K          the inputs of sample K of scenario S: "dump HEX" (state, meas, ref
 *                             as W little-endian 32-bit words, 8 hex digits each)
 *   paths --replay HEX        one call of pam_ctrl_step on those inputs (for QEMU's exec trace)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fig5.h"
#include "hal.h"
#include "hal_sim.h"
#include "measure.h"

#define REPS 40u
#define REPS_EMPTY 4000u
/** Samples timed at the start of every scenario (the first sample after init, and two more). */
#define FIRST_TIMED 3u
/** Samples timed before an injection and after its end. */
#define TIMED_BEFORE 2u
#define TIMED_AFTER 60u
/** Injections start at sample 1000: 0.5 s into the move, at its cruise speed. */
#define K_INJECT 1000u
#define READ_INIT 0u

enum {
    SENSOR_Z = 0,
    SENSOR_P = 1,
    INPUT_Z = 2,
    INPUT_REF_Z = 3,
    INPUT_STATE = 4,
    INPUT_DIST = 5,
    INPUT_REF_SINE = 6,
    INPUT_REF_RAMP = 7
};
/** Frequency of the added reference sine (INPUT_REF_SINE): beyond what the valve's flow follows
 * at the scenario's amplitude [Hz]. */
#define REF_SINE_HZ 3.0
enum { FAULT_SET = 0, FAULT_ADD = 1, FAULT_HOLD = 2, FAULT_SCALE = 3 };

typedef struct {
    const char *name;
    int target;       /* SENSOR_* (reads) or INPUT_* (samples) */
    int kind;         /* FAULT_*; inputs: always set */
    double value;     /* encoder: counts; pressure: Pa; inputs: SI */
    uint32_t start;   /* sensors: first read (0: the read in pam_fw_init); inputs: sample */
    uint32_t length;  /* reads or samples */
    double z0_m;      /* the rig's start position (0: fig5's) [m] */
    double mass_kg;   /* the rig's load (0: the parameters') [kg] */
} scenario_t;

/* The scenarios; the paths they force are named by the status bits they produce. */
static const scenario_t scenarios[] = {
    {"none", SENSOR_P, FAULT_ADD, 0.0, 0u, 0u, 0.0, 0.0},
    {"p_nan_at_init", SENSOR_P, FAULT_SET, NAN, READ_INIT, 1u, 0.0, 0.0},
    {"p_nan", SENSOR_P, FAULT_SET, NAN, K_INJECT + 1u, 3u, 0.0, 0.0},
    {"p_spike", SENSOR_P, FAULT_ADD, 5.0e4, K_INJECT + 1u, 1u, 0.0, 0.0},
    {"p_zero", SENSOR_P, FAULT_SET, 0.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"p_above_valid", SENSOR_P, FAULT_SET, 2.0e6, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"p_offset", SENSOR_P, FAULT_ADD, -1.5e5, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"p_stuck", SENSOR_P, FAULT_HOLD, 0.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"p_gain", SENSOR_P, FAULT_SCALE, 1.1, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"z_spike", SENSOR_Z, FAULT_ADD, 300.0, K_INJECT + 1u, 1u, 0.0, 0.0},
    {"z_jump", SENSOR_Z, FAULT_ADD, 5000.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"z_frozen", SENSOR_Z, FAULT_HOLD, 0.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"z_above_range", SENSOR_Z, FAULT_SET, 315000.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"z_below_range", SENSOR_Z, FAULT_SET, 10000.0, K_INJECT + 1u, 300u, 0.0, 0.0},
    {"z_impossible", SENSOR_Z, FAULT_SET, 1.0e8, K_INJECT + 1u, 3u, 0.0, 0.0},
    {"z_nan_input", INPUT_Z, FAULT_SET, NAN, K_INJECT, 3u, 0.0, 0.0},
    {"ref_outside", INPUT_REF_Z, FAULT_SET, 1.0, K_INJECT, 3u, 0.0, 0.0},
    /* a non-finite reference: FAULT_REF (a finite one outside the range is governed) */
    {"ref_nan", INPUT_REF_Z, FAULT_SET, NAN, K_INJECT, 3u, 0.0, 0.0},
    {"state_nan", INPUT_STATE, FAULT_SET, NAN, K_INJECT, 1u, 0.0, 0.0},
    /* the rig placed outside the range before the start: the return into it */
    {"start_above_range", SENSOR_P, FAULT_ADD, 0.0, 0u, 0u, 0.31, 0.0},
    /* a load the pressure at rest does not hold: pam_ctrl_init refuses (not started) */
    {"start_heavy", SENSOR_P, FAULT_ADD, 0.0, 0u, 0u, 0.0, 150.0},
    /* a reference far from the position */
    {"ref_far", INPUT_REF_Z, FAULT_SET, 0.021, K_INJECT, 300u, 0.0, 0.0},
    /* a disturbance estimate far off (a corrupted state within the plausible bounds): the
       desired pressure beyond its limits */
    {"dist_estimate_low", INPUT_DIST, FAULT_SET, -3000.0, K_INJECT, 1u, 0.0, 0.0},
    {"dist_estimate_high", INPUT_DIST, FAULT_SET, 3000.0, K_INJECT, 1u, 0.0, 0.0},
    /* a reference the rig cannot follow: +-50 mm at 3 Hz added to the move (the governor) */
    {"ref_sine_fast", INPUT_REF_SINE, FAULT_ADD, 0.05, K_INJECT, 300u, 0.0, 0.0},
    /* a reference that runs into the range's lower end: -20 mm/s added to the move (the
       governor passes it until it could no longer stop before the end: a sample
       that fits and continues the governed one and fails only the stop there) */
    {"ref_into_end", INPUT_REF_RAMP, FAULT_ADD, -0.02, K_INJECT, 1600u, 0.0, 0.0},
};
#define N_SCENARIOS (sizeof scenarios / sizeof scenarios[0])

typedef unsigned int (*step_fn)(const pam_params_t *, const pam_gains_t *, pam_state_t *,
                                const pam_meas_t *, const pam_ref_t *, pam_output_t *);

static step_fn volatile step_ptr;

/* ---- the sensor faults (the wrapped HAL reads) ---- */

int32_t __real_hal_encoder_read(void);
pam_real __real_hal_pressure_read(void);
int32_t __wrap_hal_encoder_read(void);
pam_real __wrap_hal_pressure_read(void);

static const scenario_t *active;
static uint32_t reads_z, reads_p;
static int32_t last_z;
static pam_real last_p;

static int in_window(uint32_t i, const scenario_t *s)
{
    return s->length > 0u && i >= s->start && i - s->start < s->length;
}

static double fault(double x, double last, const scenario_t *s)
{
    switch (s->kind) {
    case FAULT_SET:
        return s->value;
    case FAULT_ADD:
        return x + s->value;
    case FAULT_HOLD:
        return last;
    default:
        return x * s->value;
    }
}

int32_t __wrap_hal_encoder_read(void)
{
    int32_t z = __real_hal_encoder_read();
    if (active != NULL && active->target == SENSOR_Z && in_window(reads_z, active)) {
        z = (int32_t)fault((double)z, (double)last_z, active);
    } else {
        last_z = z;
    }
    ++reads_z;
    return z;
}

pam_real __wrap_hal_pressure_read(void)
{
    pam_real p = __real_hal_pressure_read();
    if (active != NULL && active->target == SENSOR_P && in_window(reads_p, active)) {
        p = (pam_real)fault((double)p, (double)last_p, active);
    } else {
        last_p = p;
    }
    ++reads_p;
    return p;
}

/* ---- the step's inputs ---- */

static void inject_inputs(pam_fw_t *fw, const scenario_t *s, uint32_t k)
{
    const pam_real v = (pam_real)s->value;
    if (s->target < INPUT_Z || !in_window(k, s)) {
        return;
    }
    if (s->target == INPUT_Z) {
        fw->meas.z_m = v;
    } else if (s->target == INPUT_REF_Z) {
        fw->ref.z_m = v;
    } else if (s->target == INPUT_DIST) {
        fw->state.rho_dis_N = v;
    } else if (s->target == INPUT_REF_RAMP) {
        /* a constant velocity added to the planned reference from the injection on */
        const uint32_t n = k - s->start;
        const double t = (double)n * (double)fw->prm->controller_sample_period_s;
        const double dz = s->value * t;
        fw->ref.z_m += (pam_real)dz;
        fw->ref.zdot_m_per_s += (pam_real)s->value;
    } else if (s->target == INPUT_REF_SINE) {
        /* the sine and its derivatives, added to the planned reference */
        const double w = 2.0 * 3.14159265358979323846 * REF_SINE_HZ;
        const uint32_t n = k - s->start;
        const double t = (double)n * (double)fw->prm->controller_sample_period_s;
        const double a = s->value;
        fw->ref.z_m += (pam_real)(a * sin(w * t));
        fw->ref.zdot_m_per_s += (pam_real)(a * w * cos(w * t));
        fw->ref.zddot_m_per_s2 += (pam_real)(-a * w * w * sin(w * t));
        fw->ref.zdddot_m_per_s3 += (pam_real)(-a * w * w * w * cos(w * t));
    } else {
        fw->state.z_err_hat_m = v;
    }
}

/* ---- measurement ---- */

static unsigned int empty_step(const pam_params_t *prm, const pam_gains_t *gains,
                               pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                               pam_output_t *out)
{
    (void)prm;
    (void)gains;
    (void)state;
    (void)meas;
    (void)ref;
    (void)out;
    return 0u;
}

__attribute__((noinline)) static uint32_t time_step(step_fn fn, const pam_fw_t *fw, uint32_t reps)
{
    pam_state_t st;
    pam_output_t out;
    uint32_t r, t0, t1;
    step_ptr = fn;
    t0 = SYST_CVR;
    for (r = 0u; r < reps; ++r) {
        st = fw->state;
        (void)step_ptr(fw->prm, fw->gains, &st, &fw->meas, &fw->ref, &out);
    }
    t1 = SYST_CVR;
    return pam_systick_elapsed(t0, t1);
}

__attribute__((noinline)) static uint32_t stack_of_step(const pam_fw_t *fw)
{
    pam_state_t st = fw->state;
    pam_output_t out;
    uint32_t *sp;
    step_ptr = pam_ctrl_step;
    sp = pam_sp();
    pam_paint_below(sp);
    (void)step_ptr(fw->prm, fw->gains, &st, &fw->meas, &fw->ref, &out);
    return pam_painted_depth(sp);
}

static int timed(uint32_t k, const scenario_t *s)
{
    const uint32_t end = s->start + s->length + TIMED_AFTER;
    return k < FIRST_TIMED || (s->length > 0u && k + TIMED_BEFORE >= s->start && k < end) ||
           (s->length == 0u && k + TIMED_BEFORE >= K_INJECT && k < K_INJECT + TIMED_AFTER);
}

/** Last sample a scenario runs to (a sensor's read r is sample r - 1: one more is harmless). */
static uint32_t last_sample(const scenario_t *s)
{
    return (s->length > 0u ? s->start + s->length : K_INJECT) + TIMED_AFTER;
}

static void begin(pam_fw_t *fw, const scenario_t *s)
{
    static const pam_fw_move_t move = {PAM_FIG5_Z0_M, PAM_FIG5_Z1_M, PAM_FIG5_V_MAX,
                                       PAM_FIG5_A_MAX, PAM_FIG5_J_MAX, PAM_FIG5_START_TICK};
    active = s;
    reads_z = 0u;
    reads_p = 0u;
    hal_sim_reset(&pam_default_params, s->z0_m > 0.0 ? (pam_real)s->z0_m : PAM_FIG5_Z0_M,
                  s->mass_kg > 0.0 ? (pam_real)s->mass_kg : pam_default_params.load_mass_kg);
    pam_fw_init(fw, &pam_default_params, &pam_default_gains, &move);
}

/** Sensors, injected inputs and reference of the current sample (no step). */
static void prepare(pam_fw_t *fw, const scenario_t *s)
{
    const uint32_t k = (uint32_t)fw->tick;
    pam_fw_sample(fw);
    pam_traj_eval(fw->plan, pam_fw_time_s(fw, fw->tick), &fw->ref);
    inject_inputs(fw, s, k);
}

static void finish(pam_fw_t *fw)
{
    fw->status = pam_ctrl_step(fw->prm, fw->gains, &fw->state, &fw->meas, &fw->ref, &fw->out);
    pam_fw_actuate(fw);
    ++fw->tick;
}

#define N_WORDS ((sizeof(pam_state_t) + sizeof(pam_meas_t) + sizeof(pam_ref_t)) / 4u)

static void dump(const pam_fw_t *fw)
{
    uint32_t w[N_WORDS];
    uint32_t i;
    memcpy(w, &fw->state, sizeof(pam_state_t));
    memcpy((char *)w + sizeof(pam_state_t), &fw->meas, sizeof(pam_meas_t));
    memcpy((char *)w + sizeof(pam_state_t) + sizeof(pam_meas_t), &fw->ref, sizeof(pam_ref_t));
    printf("dump ");
    for (i = 0u; i < N_WORDS; ++i) {
        printf("%08lx", (unsigned long)w[i]);
    }
    printf("\n");
}

static int replay(const char *hex)
{
    static pam_fw_t fw;
    uint32_t w[N_WORDS];
    uint32_t i;
    char digits[9];
    if (strlen(hex) != 8u * N_WORDS) {
        fprintf(stderr, "replay: %u hex words expected\n", (unsigned)N_WORDS);
        return 2;
    }
    for (i = 0u; i < N_WORDS; ++i) {
        memcpy(digits, hex + 8u * i, 8u);
        digits[8] = '\0';
        w[i] = (uint32_t)strtoul(digits, NULL, 16);
    }
    memcpy(&fw.state, w, sizeof(pam_state_t));
    memcpy(&fw.meas, (char *)w + sizeof(pam_state_t), sizeof(pam_meas_t));
    memcpy(&fw.ref, (char *)w + sizeof(pam_state_t) + sizeof(pam_meas_t), sizeof(pam_ref_t));
    step_ptr = pam_ctrl_step;
    fw.status = step_ptr(&pam_default_params, &pam_default_gains, &fw.state, &fw.meas, &fw.ref,
                         &fw.out);
    printf("replay status=%u valve_V=%.9g\n", fw.status, (double)fw.out.valve_V);
    return 0;
}

int main(int argc, char **argv)
{
    static pam_fw_t fw;
    uint32_t i, k;

    pam_systick_free_run();
    if (argc == 3 && strcmp(argv[1], "--replay") == 0) {
        return replay(argv[2]);
    }
    if (argc == 4 && strcmp(argv[1], "--dump") == 0) {
        const uint32_t si = (uint32_t)strtoul(argv[2], NULL, 10);
        const uint32_t kk = (uint32_t)strtoul(argv[3], NULL, 10);
        if (si >= N_SCENARIOS) {
            return 2;
        }
        begin(&fw, &scenarios[si]);
        for (k = 0u; k <= kk; ++k) {
            prepare(&fw, &scenarios[si]);
            if (k == kk) {
                dump(&fw);
            }
            finish(&fw);
        }
        return 0;
    }
    printf("paths reps=%u instr_per_count=%u empty_reps=%u empty_counts=%lu words=%u\n", REPS,
           1000000000u / PAM_CM4_CPU_HZ, REPS_EMPTY,
           (unsigned long)time_step(empty_step, &fw, REPS_EMPTY), (unsigned)N_WORDS);
    for (i = 0u; i < N_SCENARIOS; ++i) {
        const scenario_t *s = &scenarios[i];
        const uint32_t end = last_sample(s);
        printf("scenario %lu %s\n", (unsigned long)i, s->name);
        begin(&fw, s);
        for (k = 0u; k <= end; ++k) {
            prepare(&fw, s);
            if (timed(k, s) != 0) {
                const uint32_t c = time_step(pam_ctrl_step, &fw, REPS);
                const uint32_t stack = stack_of_step(&fw);
                finish(&fw);
                printf("t %lu %lu %lu %u %lu %u\n", (unsigned long)i, (unsigned long)k,
                       (unsigned long)c, fw.status, (unsigned long)stack, fw.start_status);
            } else {
                finish(&fw);
            }
        }
    }
    printf("summary scenarios=%u\n", (unsigned)N_SCENARIOS);
    return 0;
}
