/* The control tick (SysTick on the processor clock) and a microsecond
 * clock from it. The tick is 1 ms of control time; with a time scale s it
 * lasts s ms of wall time (PIL through a slow emulated UART: docs/pil.md).
 * tick_us is wall time. */
#ifndef HS_FW_TICK_H
#define HS_FW_TICK_H

#include <stdint.h>

/* scale 1..64 (SysTick's 24-bit reload holds 99 ms at 168 MHz). */
void tick_init(uint32_t scale);
/* Ticks since tick_init (the interrupt's counter). */
uint32_t tick_count(void);
/* Wall microseconds since tick_init; wraps after 71 minutes (take differences). */
uint32_t tick_us(void);
/* Sleeps (WFI) until the tick counter passes `after`, calling idle() at
 * every wake-up in between (each interrupt); returns the counter. */
uint32_t tick_wait(uint32_t after, void (*idle)(void));

#endif
