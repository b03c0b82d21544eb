/* The step profile and the painted stack (see profile.h). */
#include "profile.h"

#include "console.h"
#include "stm32f4.h"

#define SYST_TOP    0x00FFFFFFu /* the 24-bit counter's reload */
#define STACK_PAINT 0x5AA5C3E1u

extern uint32_t _ebss, _estack;

static struct {
	uint32_t hist[PROF_BINS + 1];
	uint32_t n, max;
	uint64_t sum;
} prof;

void prof_step_begin(void)
{
	/* interrupts held over the step, so the count is the step's own
	 * instructions: a byte arriving meanwhile (hilsim's last HELLO poke)
	 * pends and is taken right after */
	__asm__ volatile("cpsid i" ::: "memory");
	SYST_CSR = 0;
	SYST_RVR = SYST_TOP;
	SYST_CVR = 0; /* any write: the count restarts from the reload */
	SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_ENABLE;
}

uint32_t prof_step_end(void)
{
	uint32_t c = SYST_TOP - (SYST_CVR & SYST_TOP);
	SYST_CSR = 0; /* off between steps: no timer deadline while waiting */
	__asm__ volatile("cpsie i" ::: "memory");
	uint32_t bin = c / PROF_BIN_CYCLES;
	prof.hist[bin < PROF_BINS ? bin : PROF_BINS]++;
	prof.n++;
	prof.sum += c;
	if (c > prof.max)
		prof.max = c;
	return c;
}

static uint32_t quantile(uint32_t permille)
{
	uint32_t want = (prof.n * permille + 999u) / 1000u, seen = 0;
	for (uint32_t b = 0; b <= PROF_BINS; b++)
		if ((seen += prof.hist[b]) >= want && want > 0)
			return b < PROF_BINS && (b + 1u) * PROF_BIN_CYCLES < prof.max
				   ? (b + 1u) * PROF_BIN_CYCLES
				   : prof.max;
	return 0;
}

void prof_report(void)
{
	uint32_t size, used = prof_stack_used(&size);
	con_str("hilsim-fw: step profile (SysTick cycles, ");
	con_u32(PROF_BIN_CYCLES);
	con_str("-cycle bins): n ");
	con_u32(prof.n);
	con_str(" mean ");
	con_u32(prof.n ? (uint32_t)(prof.sum / prof.n) : 0u);
	con_str(" p99 ");
	con_u32(quantile(990));
	con_str(" max ");
	con_u32(prof.max);
	con_str("; stack ");
	con_u32(used);
	con_str(" of ");
	con_u32(size);
	con_str(" bytes used\n");
}

void prof_paint_stack(void)
{
	uint32_t sp;
	__asm__ volatile("mov %0, sp" : "=r"(sp));
	/* below this frame, with a margin for what the call itself pushed */
	for (uint32_t *w = &_ebss; (uint32_t)(uintptr_t)w < sp - 64u; w++)
		*w = STACK_PAINT;
}

uint32_t prof_stack_used(uint32_t *size)
{
	const uint32_t *w = &_ebss;
	while (w < &_estack && *w == STACK_PAINT)
		w++;
	*size = (uint32_t)((uintptr_t)&_estack - (uintptr_t)&_ebss);
	return (uint32_t)((uintptr_t)&_estack - (uintptr_t)w);
}
