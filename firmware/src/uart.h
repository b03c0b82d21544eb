/* The link UART (USART1): receive by interrupt into a ring, transmit by
 * polling. A 1 kHz loop at 921600 baud moves about 85 bytes a period
 * (a 30-byte command out, a 54-byte reply in); the ring holds ten
 * periods of replies, so the loop can miss a tick without losing a byte.
 * On a board, transmit by DMA is the next step (docs/pil.md). */
#ifndef HS_FW_UART_H
#define HS_FW_UART_H

#include <stddef.h>
#include <stdint.h>

#define UART_RX_RING 1024u /* a power of two */

void uart_init(uint32_t base, uint32_t pclk_hz, uint32_t baud, int rx_irq);
/* Blocks until every byte is in the transmit register. */
void uart_write(uint32_t base, const uint8_t *p, size_t n);
/* The link's received bytes, oldest first; returns how many were copied. */
size_t uart_link_read(uint8_t *out, size_t cap);
/* Sleeps until the link has a byte that uart_link_read has not taken
 * (or any interrupt); at once if it has one already. */
void uart_link_wait(void);
/* Bytes lost: the ring was full, or the USART overran (ORE). */
uint32_t uart_link_lost(void);

#endif
