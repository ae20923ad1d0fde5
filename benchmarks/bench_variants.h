/* bench_variants.h: one implementation of the controller step, as the benchmark calls it. */
#ifndef BENCH_VARIANTS_H
#define BENCH_VARIANTS_H

typedef struct {
    const char *name;
    /** reset the state from the first input row (z p zd zd1 zd2 zd3) */
    void (*init)(const double in[6]);
    /** one step on an input row; returns the valve voltage */
    double (*step)(const double in[6]);
} bench_variant_t;

extern const bench_variant_t bench_pam_double, bench_pam_float, bench_casadi_sx, bench_casadi_sx_cse,
    bench_casadi_sx_plain, bench_casadi_mx;
/** NULL-terminated list of every variant (bench_list.c) */
extern const bench_variant_t *const bench_variants[];

#endif
