/* What a lockstep PIL run measures of the firmware itself: each control
 * step's cost, and the stack's high-water mark.
 *
 * The step's cost is SysTick's count over the step: SysTick runs on the
 * processor clock only between prof_step_begin and prof_step_end, its
 * interrupt off, so an emulator that counts instructions (QEMU -icount
 * shift=N) gives the same count for the same instructions on every run.
 * Interrupts are held over the step: the count is the step's own
 * instructions. It is instruction-counted, not cycle-accurate: no pipeline, wait states
 * or bus contention (docs/pil.md).
 *
 * The stack is painted at reset (prof_paint_stack, below the caller's
 * frame); the high-water mark is the deepest word no longer painted. */
#ifndef HS_FW_PROFILE_H
#define HS_FW_PROFILE_H

#include <stdint.h>

#define PROF_BIN_CYCLES 16u   /* the histogram's resolution */
#define PROF_BINS       1024u /* 0..16383 cycles, then one bin for the rest */

/* SysTick free-running from its top, interrupt off (not with tick_init). */
void prof_step_begin(void);
/* The cycles since prof_step_begin, counted into the profile; SysTick off. */
uint32_t prof_step_end(void);
/* The profile and the stack on one console line ("hilsim-fw: step
 * profile ..."; hilsim reads it). */
void prof_report(void);

/* Called once, first thing at reset, after .bss is cleared. */
void prof_paint_stack(void);
/* Bytes of stack ever used, and the stack's size. */
uint32_t prof_stack_used(uint32_t *size);

#endif
