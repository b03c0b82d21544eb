/* SysTick (see tick.h). */
#include "tick.h"

#include "board.h"
#include "stm32f4.h"

#define CYCLES_PER_US (HS_FW_SYSCLK_HZ / 1000000u)

static volatile uint32_t ticks;
static uint32_t reload, us_per_tick;

void hs_systick_handler(void);
void hs_systick_handler(void)
{
	ticks++;
}

void tick_init(uint32_t scale)
{
	us_per_tick = 1000u * scale;
	reload = CYCLES_PER_US * us_per_tick - 1u;
	SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0x80u << 24); /* below the link UART */
	SYST_RVR = reload;
	SYST_CVR = 0;
	SYST_CSR = SYST_CSR_CLKSOURCE | SYST_CSR_TICKINT | SYST_CSR_ENABLE;
}

uint32_t tick_count(void)
{
	return ticks;
}

uint32_t tick_us(void)
{
	/* the counter may have wrapped with its interrupt still pending (an
	 * emulator takes interrupts between blocks of instructions): then the
	 * pending bit says one more tick, and the count is read again */
	uint32_t t = ticks, v = SYST_CVR;
	if (SCB_ICSR & SCB_ICSR_PENDSTSET) {
		t = ticks + 1u;
		v = SYST_CVR;
	}
	return t * us_per_tick + (reload - v) / CYCLES_PER_US;
}

uint32_t tick_wait(uint32_t after, void (*idle)(void))
{
	uint32_t t;
	while ((t = ticks) == after) {
		__asm__ volatile("wfi");
		if (idle)
			idle();
	}
	return t;
}
