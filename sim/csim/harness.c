/*
 * harness.c: what the closed-loop harness does once per run, for every plant (harness.h):
 * the record layout it spells for the Python check, and the run's gains.  The loop itself is
 * harness_loop.h.  Hand-written harness (not generated).
 */
#include <string.h>

#include "harness.h"

#define PAM_HN_STR(x) #x
#define PAM_HN_XSTR(x) PAM_HN_STR(x)
#define PAM_HN_NAME(id, name) #name ","

const char *pam_hn_columns(void)
{
    return PAM_HN_SIGNALS(PAM_HN_NAME) "diag[" PAM_HN_XSTR(PAM_N_DIAG) "],own," PAM_HN_TAIL(
        PAM_HN_NAME) "state[" PAM_HN_XSTR(PAM_N_STATE) "]";
}

int pam_hn_gains_size(void) { return (int)(sizeof(pam_gains_t) / sizeof(pam_real)); }

/* pam_gains_t: the PAM_N_GAINS gains, then the derived constants, all pam_real */
typedef char pam_hn_gains_check[(sizeof(pam_gains_t) == (PAM_N_GAINS + PAM_N_DERIVED) * sizeof(pam_real)) ? 1 : -1];

/* outer loop off: only the inner loop with the static compensation remains (the velocity
 * estimator's gains are irrelevant then) */
void pam_hn_gains(const pam_params_t *ctrl, const pam_real *gains, int control_on,
                  pam_gains_t *g)
{
    int i;
    *g = pam_default_gains;
    if (gains != NULL) {
        memcpy(g, gains, PAM_N_GAINS * sizeof(pam_real));
        pam_gains_derive(ctrl, g);
    }
    if (!control_on) {
        for (i = 0; i < 3; ++i) g->K[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) g->V[i] = (pam_real)0;
        for (i = 0; i < 2; ++i) g->H[i] = (pam_real)0;
        for (i = 0; i < 4; ++i) { g->obs_phi[i] = (pam_real)0; g->obs_gamma[i] = (pam_real)0; }
        pam_gains_derive(ctrl, g); /* the step's derived constants follow the changed gains */
    }
}
