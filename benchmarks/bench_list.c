/* bench_list.c: the variants of bench_step, in the order they run within a round. */
#include <stddef.h>

#include "bench_variants.h"

const bench_variant_t *const bench_variants[] = {
    &bench_pam_double, &bench_casadi_sx,       &bench_pam_float,
    &bench_casadi_sx_cse, &bench_casadi_sx_plain, &bench_casadi_mx, NULL,
};
