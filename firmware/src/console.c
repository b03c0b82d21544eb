/* Console output (see console.h): no printf, a few digits at a time. */
#include "console.h"

#include "board.h"
#include "stm32f4.h"
#include "uart.h"

void con_init(void)
{
	uart_init(USART2_BASE, HS_FW_APB1_HZ, 115200u, -1);
}

void con_str(const char *s)
{
	while (*s) {
		uint8_t c = (uint8_t)*s++;
		uart_write(USART2_BASE, &c, 1);
	}
}

void con_u32(uint32_t v)
{
	char b[11];
	int n = 10;
	b[n] = '\0';
	do {
		b[--n] = (char)('0' + v % 10u);
		v /= 10u;
	} while (v);
	con_str(b + n);
}

void con_hex(uint32_t v)
{
	char b[9];
	for (int k = 7; k >= 0; k--, v >>= 4)
		b[k] = "0123456789abcdef"[v & 15u];
	b[8] = '\0';
	con_str(b);
}

void con_milli(int32_t v)
{
	if (v < 0) {
		con_str("-");
		v = -v;
	}
	con_u32((uint32_t)v / 1000u);
	con_str(".");
	uint32_t f = (uint32_t)v % 1000u;
	char b[4] = {(char)('0' + f / 100u), (char)('0' + f / 10u % 10u), (char)('0' + f % 10u),
		     '\0'};
	con_str(b);
}
