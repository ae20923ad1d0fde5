/*
 * fig5_main.c: the firmware application of the fig5 closed loop, the same source on the host
 * (port/posix) and on the Cortex-M4F (port/cortex_m4, under QEMU with semihosting stdio):
 * the simulated rig (hal_sim.c) at rest at 300 mm, the loop (loop.c) run by the port's time
 * base at 1 kHz for 6 s, the 300 -> 50 mm move from t = 0.5 s.
 *
 * usage: pamfw [--ticks N] [--free-run] [--csv] [--inject-overrun K] [--startup]
 *   --ticks N            run N ticks (default 6000, the whole scenario)
 *   --free-run           ticks back to back, as fast as possible (no waiting)
 *   --csv                print the trajectory every 10 ms after the run
 *   --inject-overrun K   busy-wait 2.5 periods in tick K (checks the overrun counter)
 *   --startup            power-on instead: the rig vented on its brake at 300 mm, the start-up
 *                        sequence (pam_startup_step) until it hands over, then the move 0.5 s
 *                        after the hand-over
 *
 * Output (after the run, so printing never disturbs the timing):
 *   pamfw: fig5 port=... precision=... mode=...
 *   csv t_s,z_ref_m,z_m,z_meas_m,p_Pa,valve_V,status     (with --csv, then one line per row)
 *   summary ticks=.. overruns=.. faults=.. ...            (always)
 *   startup handover_s=.. status=..                      (with --startup)
 * Exit status 0 when every tick ran without a fault status (and, with --startup, the start-up
 * handed over without a fault).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fig5.h"
#include "hal.h"
#include "hal_sim.h"

#define LOG_ROWS (PAM_FIG5_TICKS / PAM_FIG5_LOG_EVERY + 1u)
#define LOG_COLS 6

typedef struct {
    pam_fw_t fw;
    uint32_t n_ticks;
    uint32_t inject_tick; /* UINT32_MAX: none */
    uint32_t move_end_tick;
    uint32_t move_ticks;
    pam_real max_dyn_err_m;
    pam_real static_err_m;
    pam_real final_err_m;
    pam_real sum_sq_err;
    uint32_t n_log;
    pam_real log[LOG_ROWS][LOG_COLS];
    unsigned int log_status[LOG_ROWS];
} app_t;

static app_t app;

static pam_real absr(pam_real x)
{
    return x < PAM_R(0.0) ? -x : x;
}

static int app_tick(void *ctx)
{
    app_t *a = (app_t *)ctx;
    pam_fw_t *fw = &a->fw;
    const uint64_t k = fw->tick;
    pam_real x[PAM_N_TRUTH_STATES];
    pam_real err;
    const int was_running = (fw->phase == PAM_FW_RUN) ? 1 : 0;

    hal_sim_state(x); /* the truth the sensors sample at this tick */
    if (k == a->inject_tick) {
        hal_busy_wait_us(PAM_SAMPLE_PERIOD_US * 5u / 2u);
    }
    (void)pam_fw_tick(fw);
    if ((was_running == 0) && (fw->phase == PAM_FW_RUN)) { /* the hand-over: the move planned */
        a->move_end_tick = (uint32_t)fw->start_tick + a->move_ticks + 1u;
    }

    err = fw->phase == PAM_FW_RUN ? absr(x[1] - fw->ref.z_m) : PAM_R(0.0);
    if (k >= fw->start_tick && k <= a->move_end_tick && err > a->max_dyn_err_m) {
        a->max_dyn_err_m = err;
    }
    if (k + PAM_FIG5_STATIC_TICKS >= a->n_ticks && err > a->static_err_m) {
        a->static_err_m = err;
    }
    a->final_err_m = err;
    a->sum_sq_err += err * err;
    if (k % PAM_FIG5_LOG_EVERY == 0u && a->n_log < LOG_ROWS) {
        pam_real *row = a->log[a->n_log];
        row[0] = (pam_real)k * fw->prm->controller_sample_period_s;
        row[1] = fw->ref.z_m;
        row[2] = x[1];
        row[3] = fw->meas.z_m;
        row[4] = x[0];
        row[5] = fw->out.valve_V;
        a->log_status[a->n_log] = fw->status;
        ++a->n_log;
    }
    return 0;
}

static int parse_u32(const char *s, uint32_t *out)
{
    char *end = NULL;
    unsigned long v = strtoul(s, &end, 10);
    if (end == s || *end != '\0' || v > 0xFFFFFFFFUL) {
        return 0;
    }
    *out = (uint32_t)v;
    return 1;
}

int main(int argc, char **argv)
{
    static const pam_fw_move_t move = {PAM_FIG5_Z0_M, PAM_FIG5_Z1_M, PAM_FIG5_V_MAX,
                                       PAM_FIG5_A_MAX, PAM_FIG5_J_MAX, PAM_FIG5_START_TICK};
    hal_tick_cfg_t cfg;
    hal_tick_stats_t stats;
    int csv = 0, startup = 0, i, rc;
    uint32_t r;
    pam_real move_s;

    cfg.period_us = PAM_SAMPLE_PERIOD_US;
    cfg.n_ticks = PAM_FIG5_TICKS;
    cfg.free_run = 0;
    app.inject_tick = 0xFFFFFFFFu;
    for (i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--free-run") == 0) {
            cfg.free_run = 1;
        } else if (strcmp(argv[i], "--csv") == 0) {
            csv = 1;
        } else if (strcmp(argv[i], "--startup") == 0) {
            startup = 1;
        } else if (strcmp(argv[i], "--ticks") == 0 && i + 1 < argc &&
                   parse_u32(argv[i + 1], &cfg.n_ticks) && cfg.n_ticks > 0u &&
                   cfg.n_ticks <= PAM_FIG5_TICKS) {
            ++i;
        } else if (strcmp(argv[i], "--inject-overrun") == 0 && i + 1 < argc &&
                   parse_u32(argv[i + 1], &app.inject_tick)) {
            ++i;
        } else {
            fprintf(stderr,
                    "usage: %s [--ticks N<=%u] [--free-run] [--csv] [--inject-overrun K] "
                    "[--startup]\n",
                    argv[0], PAM_FIG5_TICKS);
            return 2;
        }
    }
    app.n_ticks = cfg.n_ticks;

    if (startup) { /* power-on: vented, on the brake; the move starts after the hand-over */
        static const pam_fw_move_t after = {PAM_FIG5_Z0_M, PAM_FIG5_Z1_M, PAM_FIG5_V_MAX,
                                            PAM_FIG5_A_MAX, PAM_FIG5_J_MAX, PAM_FIG5_START_TICK};
        pam_startup_config_t su_cfg;
        pam_startup_default_config(&pam_default_params, &su_cfg);
        su_cfg.brake_fitted = PAM_R(1.0);
        hal_sim_reset_braked(&pam_default_params, PAM_FIG5_Z0_M, pam_default_params.load_mass_kg);
        pam_fw_init_startup(&app.fw, &pam_default_params, &pam_default_gains, &after, &su_cfg);
        pam_traj_plan(PAM_FIG5_Z0_M, PAM_FIG5_Z1_M, PAM_FIG5_V_MAX, PAM_FIG5_A_MAX,
                      PAM_FIG5_J_MAX, app.fw.plan); /* its duration; replanned at the hand-over */
    } else {
        hal_sim_reset(&pam_default_params, PAM_FIG5_Z0_M, pam_default_params.load_mass_kg);
        pam_fw_init(&app.fw, &pam_default_params, &pam_default_gains, &move);
    }
    move_s = app.fw.plan[PAM_PLAN_T_TOTAL] / pam_default_params.controller_sample_period_s;
    app.move_ticks = (uint32_t)move_s;
    app.move_end_tick = startup ? 0u : PAM_FIG5_START_TICK + app.move_ticks + 1u;

    rc = hal_tick_run(&cfg, app_tick, &app, &stats);

    printf("pamfw: fig5 port=%s precision=%s mode=%s\n", hal_port_name(),
           sizeof(pam_real) == sizeof(float) ? "float" : "double",
           cfg.free_run ? "free-run" : "real-time");
    if (csv) {
        printf("csv t_s,z_ref_m,z_m,z_meas_m,p_Pa,valve_V,status\n");
        for (r = 0u; r < app.n_log; ++r) {
            const pam_real *row = app.log[r];
            printf("%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%u\n", (double)row[0], (double)row[1],
                   (double)row[2], (double)row[3], (double)row[4], (double)row[5],
                   app.log_status[r]);
        }
    }
    printf("summary ticks=%lu overruns=%lu faults=%lu saturated=%lu max_busy_us=%.3f "
           "max_late_us=%.3f max_dyn_err_m=%.9g static_err_m=%.9g final_err_m=%.9g "
           "rms_err_m=%.9g final_z_meas_m=%.9g\n",
           (unsigned long)stats.ticks, (unsigned long)stats.overruns,
           (unsigned long)app.fw.n_faults, (unsigned long)app.fw.n_saturated,
           (double)stats.max_busy_ns * 1e-3, (double)stats.max_late_ns * 1e-3,
           (double)app.max_dyn_err_m, (double)app.static_err_m, (double)app.final_err_m,
           (double)(stats.ticks > 0u ? PAM_SQRT(app.sum_sq_err / (pam_real)stats.ticks)
                                     : PAM_R(0.0)),
           (double)app.fw.meas.z_m);
    if (startup) {
        printf("startup handover_s=%.3f status=%u z_hold_m=%.9g\n",
               (double)app.fw.handover_tick * (double)pam_default_params.controller_sample_period_s,
               app.fw.su_status, (double)app.fw.su_out.z_hold_m);
    }
    return (rc == 0 && stats.ticks == cfg.n_ticks && app.fw.n_faults == 0u &&
            app.fw.phase == PAM_FW_RUN)
               ? 0
               : 1;
}
