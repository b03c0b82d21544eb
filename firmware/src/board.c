/* Clocks and pins (see board.h). */
#include "board.h"

#include "stm32f4.h"

#ifdef HS_FW_TARGET_BOARD
/* HSE -> PLL: VCO in = HSE/M = 1 MHz, VCO = 336 MHz, SYSCLK = VCO/2 = 168
 * MHz, 48 MHz for USB = VCO/7; AHB /1, APB1 /4 (42 MHz), APB2 /2 (84 MHz);
 * 5 flash wait states at 3.3 V (RM0090 table 10). */
static bool wait_set(volatile uint32_t *reg, uint32_t mask)
{
	for (uint32_t n = 0; n < 1000000u; n++)
		if (*reg & mask)
			return true;
	return false;
}

static bool clocks_init(void)
{
	RCC_CR |= 1u << 16; /* HSEON */
	if (!wait_set(&RCC_CR, 1u << 17))
		return false;
	const uint32_t m = HS_FW_HSE_HZ / 1000000u, n = 336u, p = 0u /* /2 */, q = 7u;
	RCC_PLLCFGR = m | (n << 6) | (p << 16) | (1u << 22) /* HSE */ | (q << 24);
	RCC_CR |= 1u << 24; /* PLLON */
	if (!wait_set(&RCC_CR, 1u << 25))
		return false;
	FLASH_ACR = 5u | (1u << 8) | (1u << 9) | (1u << 10); /* latency, prefetch, I/D cache */
	RCC_CFGR = (5u << 10) /* APB1 /4 */ | (4u << 13) /* APB2 /2 */ | 2u /* SW = PLL */;
	return wait_set(&RCC_CFGR, 2u << 2); /* SWS = PLL */
}
#else
static bool clocks_init(void)
{
	return true;
}
#endif

bool board_init(void)
{
	bool ok = clocks_init();
	RCC_AHB1ENR |= 1u << 0;  /* GPIOA */
	RCC_APB2ENR |= 1u << 4;  /* USART1 */
	RCC_APB1ENR |= 1u << 17; /* USART2 */
	/* PA2, PA3, PA9, PA10: alternate function 7 */
	GPIOA_MODER = (GPIOA_MODER & ~((3u << 4) | (3u << 6) | (3u << 18) | (3u << 20))) |
		      (2u << 4) | (2u << 6) | (2u << 18) | (2u << 20);
	GPIOA_AFRL = (GPIOA_AFRL & ~(0xFFu << 8)) | (0x77u << 8);
	GPIOA_AFRH = (GPIOA_AFRH & ~(0xFFu << 4)) | (0x77u << 4);
	return ok;
}
