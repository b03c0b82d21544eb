/* USART driver (see uart.h). The ring is single-producer (the interrupt)
 * single-consumer (the loop): head written only by the interrupt, tail
 * only by the loop, so neither needs a lock. */
#include "uart.h"

#include "stm32f4.h"

static volatile uint8_t rx[UART_RX_RING];
static volatile uint32_t rx_head, rx_tail, rx_lost;

void uart_init(uint32_t base, uint32_t pclk_hz, uint32_t baud, int rx_irq)
{
	USART_CR1(base) = 0;
	USART_BRR(base) = (pclk_hz + baud / 2u) / baud; /* 16x oversampling: fck/baud */
	uint32_t cr1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE;
	if (rx_irq >= 0) {
		cr1 |= USART_CR1_RXNEIE;
		NVIC_IPR((uint32_t)rx_irq) =
		    0x40; /* above SysTick's 0x80: no byte waits on a tick */
		NVIC_ISER((uint32_t)rx_irq / 32u) = 1u << ((uint32_t)rx_irq % 32u);
	}
	USART_CR1(base) = cr1;
}

void uart_write(uint32_t base, const uint8_t *p, size_t n)
{
	for (size_t k = 0; k < n; k++) {
		while (!(USART_SR(base) & USART_SR_TXE))
			;
		USART_DR(base) = p[k];
	}
}

void hs_usart1_handler(void);
void hs_usart1_handler(void)
{
	uint32_t sr = USART_SR(USART1_BASE);
	if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
		uint8_t b = (uint8_t)USART_DR(USART1_BASE); /* reading SR then DR clears ORE */
		if (sr & USART_SR_ORE)
			rx_lost++;
		uint32_t h = rx_head;
		if (h - rx_tail < UART_RX_RING) {
			rx[h % UART_RX_RING] = b;
			rx_head = h + 1u;
		} else {
			rx_lost++;
		}
	}
}

size_t uart_link_read(uint8_t *out, size_t cap)
{
	uint32_t t = rx_tail, h = rx_head;
	size_t n = 0;
	while (t != h && n < cap)
		out[n++] = rx[t++ % UART_RX_RING];
	rx_tail = t;
	return n;
}

void uart_link_wait(void)
{
	/* interrupts masked from the test to the WFI, so a byte arriving in
	 * between pends its interrupt and the WFI returns at once, rather
	 * than sleeping past it (a lockstep loop has no tick to wake it) */
	__asm__ volatile("cpsid i" ::: "memory");
	if (rx_tail == rx_head)
		__asm__ volatile("wfi");
	__asm__ volatile("cpsie i" ::: "memory");
}

uint32_t uart_link_lost(void)
{
	return rx_lost;
}
