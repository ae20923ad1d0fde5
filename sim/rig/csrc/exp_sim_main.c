/*
 * exp_sim_main.c: the identification experiments of `pamgen experiments` on the simulated rig
 * (hal_rig.c: the independent plant with its fixtures and a simulated operator), through the
 * firmware loop (firmware_c/app/exp_loop.c) and the port's time base in free run. The same
 * source on the host (port/posix) and on the Cortex-M4F under QEMU (port/cortex_m4,
 * semihosting file I/O).
 *
 * usage: pamexp RIG LOG [--first-experiment E] [--max-ticks N] [--seed S] [--noise PA]
 *               [--operator-delay S] [--link-bytes-per-s B] [--mass KG] [--abort-at-ask K]
 *               [--verbose]
 *   RIG   the plant's parameters: pam_rig_n_params() doubles (native byte order),
 *         in the order of pamgen.sim.rig.params.FIELDS
 *   LOG   the binary log written through the simulated UART (hal_log_write)
 *
 * Prints "pamexp: ..." then one summary line; exit status 0 when the program completed.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "exp_loop.h"
#include "hal.h"
#include "hal_rig.h"

typedef struct {
    pam_fw_exp_t fw;
    uint32_t result;
} app_t;

static app_t app;

static int app_tick(void *ctx)
{
    app_t *a = (app_t *)ctx;
    a->result = pam_fw_exp_tick(&a->fw);
    return a->result == PAM_EXP_DONE || a->result == PAM_EXP_ABORTED;
}

static int read_rig(const char *path, pam_rig_params_t *prm)
{
    FILE *f = fopen(path, "rb");
    size_t n;
    if (f == NULL) {
        return 0;
    }
    n = fread(prm, sizeof(double), (size_t)pam_rig_n_params(), f);
    fclose(f);
    return n == (size_t)pam_rig_n_params();
}

static int arg_double(int argc, char **argv, int *i, const char *name, double *out)
{
    char *end = NULL;
    if (strcmp(argv[*i], name) != 0 || *i + 1 >= argc) {
        return 0;
    }
    *out = strtod(argv[*i + 1], &end);
    if (end == argv[*i + 1] || *end != '\0') {
        return 0;
    }
    *i += 1;
    return 1;
}

int main(int argc, char **argv)
{
    pam_rig_params_t prm;
    hal_rig_config_t cfg;
    hal_rig_stats_t rs;
    hal_tick_cfg_t tcfg;
    hal_tick_stats_t ts;
    FILE *log;
    double first = 0.0, max_ticks = 0.0, seed = 1.0, abort_at = 0.0;
    uint32_t first_step = 0u;
    int i, rc;

    if (argc < 3) {
        fprintf(stderr, "usage: %s RIG LOG [options]\n", argv[0]);
        return 2;
    }
    cfg.period_s = (double)pam_default_params.controller_sample_period_s;
    cfg.noise_Pa = (double)pam_default_params.sensors_pressure_noise_Pa;
    cfg.operator_delay_s = 0.5;
    cfg.link_bytes_per_s = 11520.0;
    cfg.z_stop_m = 0.0;
    cfg.mass_kg = (double)pam_default_params.load_mass_kg;
    cfg.operator_aborts_at = 0;
    cfg.verbose = 0;
    cfg.load_factor = 1.0;
    cfg.p_stuck_above_m = HUGE_VAL;
    for (i = 3; i < argc; ++i) {
        if (arg_double(argc, argv, &i, "--first-experiment", &first) ||
            arg_double(argc, argv, &i, "--max-ticks", &max_ticks) ||
            arg_double(argc, argv, &i, "--seed", &seed) ||
            arg_double(argc, argv, &i, "--noise", &cfg.noise_Pa) ||
            arg_double(argc, argv, &i, "--operator-delay", &cfg.operator_delay_s) ||
            arg_double(argc, argv, &i, "--link-bytes-per-s", &cfg.link_bytes_per_s) ||
            arg_double(argc, argv, &i, "--mass", &cfg.mass_kg) ||
            arg_double(argc, argv, &i, "--abort-at-ask", &abort_at) ||
            arg_double(argc, argv, &i, "--load-factor", &cfg.load_factor) ||
            arg_double(argc, argv, &i, "--p-stuck-above", &cfg.p_stuck_above_m)) {
            continue;
        }
        if (strcmp(argv[i], "--verbose") == 0) {
            cfg.verbose = 1;
            continue;
        }
        fprintf(stderr, "%s: unknown or incomplete option %s\n", argv[0], argv[i]);
        return 2;
    }
    cfg.seed = (uint64_t)seed;
    cfg.operator_aborts_at = (int)abort_at;
    if (!read_rig(argv[1], &prm)) {
        fprintf(stderr, "%s: cannot read %d plant parameters from %s\n", argv[0],
                pam_rig_n_params(), argv[1]);
        return 2;
    }
    log = fopen(argv[2], "wb");
    if (log == NULL) {
        fprintf(stderr, "%s: cannot write %s\n", argv[0], argv[2]);
        return 2;
    }
    hal_rig_setup(&prm, &cfg, log);
    if (first > 0.0) {
        first_step = pam_exp_first_step((uint32_t)first);
    }
    rc = (int)pam_fw_exp_init(&app.fw, &pam_default_params, first_step);
    app.result = rc == 0 ? PAM_EXP_RUNNING : PAM_EXP_ABORTED;
    tcfg.period_us = PAM_SAMPLE_PERIOD_US;
    tcfg.n_ticks = (uint32_t)max_ticks;
    tcfg.free_run = 1;
    if (rc == 0) {
        (void)hal_tick_run(&tcfg, app_tick, &app, &ts);
    } else {
        ts.ticks = 0u;
    }
    while (pam_fw_exp_drain(&app.fw) > 0u) {
        hal_valve_write(app.fw.out.valve_V); /* the UART sends on after the program */
    }
    fclose(log);
    hal_rig_stats(&rs);
    printf("pamexp: port=%s precision=%s\n", hal_port_name(),
           sizeof(pam_real) == sizeof(float) ? "float" : "double");
    printf("summary period_us=%lu ticks=%lu result=%lu abort=%lu step=%lu sent=%lu dropped=%lu "
           "max_queued=%lu overflow=%lu requests=%ld integration_error=%d valve_V=%.9g "
           "p_stuck_tick=%ld\n",
           (unsigned long)PAM_SAMPLE_PERIOD_US, (unsigned long)ts.ticks,
           (unsigned long)app.result,
           (unsigned long)app.fw.st.abort_reason, (unsigned long)app.fw.st.step,
           (unsigned long)app.fw.n_sent, (unsigned long)app.fw.n_dropped,
           (unsigned long)app.fw.max_count, (unsigned long)app.fw.st.n_log_overflow,
           rs.n_requests, rs.integration_error, rs.valve_V, rs.p_stuck_tick);
    if (app.result == PAM_EXP_ABORTED) {
        printf("aborted: %s\n", pam_exp_abort_text(app.fw.st.abort_reason));
    }
    return app.result == PAM_EXP_DONE && rs.integration_error == 0 ? 0 : 1;
}
