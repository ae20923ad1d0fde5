/*
 * controller_runtime.c: the hand-written runtime of the generated controller (not symbolic).
 *
 * Real C, compiled and unit-tested on its own against the generated headers
 * (tests/codegen/test_runtime_c.py). pamgen copies everything after the "runtime begins" line into
 * <prefix>_controller.c, with pam_/PAM_ replaced by the prefix of the run. The signatures are
 * the ones of codegen/specs.py (runtime_specs): generation fails if they differ.
 */
#include "pam_controller.h"

/* pamgen: runtime begins */
pam_real pam_equilibrium_pressure(const pam_params_t *prm, pam_real z_m, pam_real mass_kg)
{
    pam_real p_Pa;
    pam_kernel_equilibrium_pressure(prm, z_m, mass_kg, &p_Pa);
    return p_Pa;
}

pam_real pam_valve_lookup(const pam_real coords[PAM_N_COORDS])
{
    /* coords = [row, row fraction, column, column fraction]; row and column are integral and
     * clamped by pam_kernel_ctrl_update, so both neighbours are inside the table */
    const int i = (int)coords[0];
    const int j = (int)coords[2];
    const pam_real *lo = pam_valve_table_V[i];
    const pam_real *hi = pam_valve_table_V[i + 1];
    const pam_real top = lo[j] + (coords[3] * (lo[j + 1] - lo[j]));
    const pam_real bot = hi[j] + (coords[3] * (hi[j + 1] - hi[j]));
    return top + (coords[1] * (bot - top));
}

unsigned int pam_ctrl_step(const pam_params_t *prm, const pam_gains_t *gains,
                           pam_state_t *state, const pam_meas_t *meas, const pam_ref_t *ref,
                           pam_output_t *out)
{
    pam_ref_t ref_gov;
    pam_real coords[PAM_N_COORDS];
    pam_real gov_status;
    pam_real status;
    pam_real direct;
    pam_real u_direct;
    pam_real status_out;
    /* the state is updated in place: each kernel stores each of its fields after its last read;
     * the governor's fields and the law's are apart */
    pam_kernel_ref_governor(prm, gains, state, meas, ref, &ref_gov, state, &gov_status);
    pam_kernel_ctrl_update(prm, gains, state, meas, &ref_gov, coords, state, out, &status, &direct,
                           &u_direct);
    /* both may report STATE_RESET: the bits are or-ed (exact small integers in any precision) */
    status = (pam_real)((unsigned int)status | (unsigned int)gov_status);
    pam_kernel_ctrl_output(prm, pam_valve_lookup(coords), status, direct, u_direct, &out->valve_V,
                           &status_out);
    return (unsigned int)status_out;
}
