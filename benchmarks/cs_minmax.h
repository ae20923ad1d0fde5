/*
 * cs_minmax.h: fmin/fmax as compare-select for the fair CodeGenerator baseline (included first,
 * -include): the same as CasADi's own pre-C99 branch of casadi_fmin/casadi_fmax and as pamgen's
 * PAM_FMIN/PAM_FMAX ((a < b) ? a : b), so both sides do the same work per min/max.
 */
#ifndef CS_MINMAX_H
#define CS_MINMAX_H
#include <math.h>
#undef fmin
#undef fmax
#define fmin(x, y) (((x) < (y)) ? (x) : (y))
#define fmax(x, y) (((x) > (y)) ? (x) : (y))
#endif
