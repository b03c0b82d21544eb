/* The console: text on USART2 for people (start-up, the session, faults,
 * the summary), never on the real-time path except the summary at the
 * end. QEMU puts it in a file; on a board, a second USB-serial adapter. */
#ifndef HS_FW_CONSOLE_H
#define HS_FW_CONSOLE_H

#include <stdint.h>

void con_init(void);
void con_str(const char *s);
void con_u32(uint32_t v);
void con_hex(uint32_t v);
/* v / 1000 with three decimals ("12.345"): for values kept in milli-units. */
void con_milli(int32_t v);

#endif
