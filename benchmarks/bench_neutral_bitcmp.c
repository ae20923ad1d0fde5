/*
 * Issue 16: neutral effect parameters leave the generated controller bit-identical.
 *
 * Drives pam_ctrl_step of one generated directory with a fixed, seeded input sequence
 * (sinusoidal reference, then rest; quantised position; noisy pressure; NaN readings,
 * position jumps and references outside the range now and then) and prints every sample's
 * valve voltage, status, desired force, pressure and flow in C99 hex floats.  Built against
 * the generated/ of two commits (benchmarks/neutral_bitcmp.py), the outputs must be equal
 * byte for byte in double and in float.
 */
#include <stdio.h>
#include <math.h>
#include "pam_params.h"
#include "pam_gains.h"
#include "pam_controller.h"
/* deterministic LCG noise */
static unsigned long long s = 12345u;
static double rnd(void) { s = s * 6364136223846793005ULL + 1442695040888963407ULL; return ((double)(s >> 11) / 9007199254740992.0) - 0.5; }
int main(void) {
    pam_state_t st; pam_meas_t m; pam_ref_t r; pam_output_t o;
    int k; double t, T = 1e-3;
    r.z_m = 0.15; r.zdot_m_per_s = 0; r.zddot_m_per_s2 = 0; r.zdddot_m_per_s3 = 0;
    m.z_m = 0.15; m.p_Pa = 101325.0 + 90*9.81/0.0045;
    (void)pam_ctrl_init(&pam_default_params, &pam_default_gains, &m, &r, 0u, &st);
    for (k = 0; k < 20000; ++k) {
        t = k * T;
        double w = 2.0, a = 0.08;
        r.z_m = 0.15 + a * sin(w * t); r.zdot_m_per_s = a * w * cos(w * t);
        r.zddot_m_per_s2 = -a * w * w * sin(w * t); r.zdddot_m_per_s3 = -a * w * w * w * cos(w * t);
        if (k > 15000) { r.z_m = 0.15 + a * sin(w * 15.0); r.zdot_m_per_s = 0; r.zddot_m_per_s2 = 0; r.zdddot_m_per_s3 = 0; }
        m.z_m = floor((r.z_m + 1e-3 * sin(7.0 * t) + 2e-6 * rnd()) / 1e-6 + 0.5) * 1e-6;
        m.p_Pa = 101325.0 + 2.0e5 + 3.0e5 * sin(0.5 * t) + 400.0 * rnd();
        if (k % 3001 == 17) m.p_Pa = NAN;
        if (k % 4999 == 3) m.z_m += 0.01;
        if (k % 7001 == 5) r.z_m = 0.5;
        unsigned int stat = pam_ctrl_step(&pam_default_params, &pam_default_gains, &st, &m, &r, &o);
        printf("%a %u %a %a %a\n", (double)o.valve_V, stat, (double)o.force_des_N, (double)o.pressure_des_Pa, (double)o.mass_flow_des_kg_per_s);
    }
    return 0;
}
