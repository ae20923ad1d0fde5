/*
 * measure.h: the measurement primitives of the target-cost images (bench.c, paths.c,
 * plans.c), run under `qemu-system-arm -M mps2-an386 -icount shift=0`.
 *
 * With -icount shift=0 every guest instruction advances virtual time by exactly 1 ns, and
 * SysTick counts the 25 MHz processor clock: one count = 40 instructions, the same on every
 * run. A function called REPS times between two reads of SysTick, minus the same loop around an
 * empty function of the same signature, gives its instructions to 40 / REPS.
 *
 * The stack is measured by painting: pam_paint_below_sp() fills the words below the caller's
 * stack pointer with a pattern, the measured call runs, pam_painted_depth() finds the lowest
 * word that changed (the high-water mark of everything the call and its callees pushed).
 * Thread mode with the SysTick interrupt off: nothing else uses that stack meanwhile.
 */
#ifndef PAM_MEASURE_H
#define PAM_MEASURE_H

#include <stdint.h>

#include "cm4.h"

/** Words painted below the stack pointer (8 KiB: far beyond any step's stack). */
#define PAM_PAINT_WORDS 2048u
/** The paint pattern (not a float or address the step would store). */
#define PAM_PAINT_WORD 0xC5A5A5C5u

/** Let SysTick count down from its maximum on the processor clock, without its interrupt. */
static inline void pam_systick_free_run(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MAX;
    SYST_CVR = 0u;
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_CLKSOURCE;
    while (SYST_CVR == 0u) { /* wait for the first reload */
    }
}

/** SysTick counts from t0 to t1 (it counts down, 24 bit). */
static inline uint32_t pam_systick_elapsed(uint32_t t0, uint32_t t1)
{
    return (t0 - t1) & SYST_MAX;
}

/** The current stack pointer. */
static inline uint32_t *pam_sp(void)
{
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/**
 * Paint the PAM_PAINT_WORDS words below sp (the stack pointer of the caller, which makes the
 * measured call right after with no stack traffic of its own in between).
 */
static inline void pam_paint_below(uint32_t *sp)
{
    volatile uint32_t *p = sp - PAM_PAINT_WORDS;
    uint32_t i;
    for (i = 0u; i < PAM_PAINT_WORDS; ++i) {
        p[i] = PAM_PAINT_WORD;
    }
}

/** Bytes below sp that no longer hold the paint: the stack the call used. */
static inline uint32_t pam_painted_depth(uint32_t *sp)
{
    volatile uint32_t *p = sp - PAM_PAINT_WORDS;
    uint32_t i = 0u;
    while (i < PAM_PAINT_WORDS && p[i] == PAM_PAINT_WORD) {
        ++i;
    }
    return (PAM_PAINT_WORDS - i) * 4u;
}

#endif /* PAM_MEASURE_H */
