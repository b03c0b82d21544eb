/* Start-up: the vector table, the reset handler (copy .data, clear .bss,
 * turn the FPU on, run main) and a fault handler that says so on the
 * console. No assembly: a Cortex-M loads the stack pointer from entry 0. */
#include <stdint.h>

#include "board.h"
#include "console.h"
#include "profile.h"
#include "stm32f4.h"

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
int main(void);
void hs_reset_handler(void);
void hs_systick_handler(void);
void hs_usart1_handler(void);

static void fault_handler(void)
{
	/* the host sees this on the console UART, then silence: the
	 * watchdog fires and hilsim prints the console's last lines */
	con_str("hilsim-fw: FAULT: hard fault or unexpected interrupt; halted\n");
	for (;;)
		;
}

#define N_VECTORS (16 + 82) /* the core's 16, then the STM32F405's 82 IRQs */
__attribute__((section(".isr_vector"), used)) static void (*const vectors[N_VECTORS])(void) = {
    [0] = (void (*)(void))(uintptr_t)&_estack,
    [1] = hs_reset_handler,
    [2 ... 14] = fault_handler, /* NMI, HardFault, ..., PendSV */
    [15] = hs_systick_handler,
    [16 ... N_VECTORS - 1] = fault_handler,
    [16 + IRQ_USART1] = hs_usart1_handler,
};

void hs_reset_handler(void)
{
	const uint32_t *src = &_sidata;
	for (uint32_t *dst = &_sdata; dst < &_edata;)
		*dst++ = *src++;
	for (uint32_t *dst = &_sbss; dst < &_ebss;)
		*dst++ = 0;
	prof_paint_stack();
	SCB_VTOR = (uint32_t)(uintptr_t)vectors;
	SCB_CPACR |= 0xFu << 20; /* CP10, CP11: full access to the FPU */
	__asm__ volatile("dsb\n\tisb");
	main();
	for (;;)
		__asm__ volatile("wfi");
}
