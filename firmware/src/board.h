/* The board: clocks and pins. HS_FW_TARGET_QEMU (the default build)
 * leaves the clock tree alone: QEMU's netduinoplus2 has no RCC model and
 * runs its SoC at 168 MHz from reset. The board build
 * (-DHS_FW_TARGET=board) starts the HSE crystal and the PLL for the same
 * 168 MHz; docs/pil.md says how to port it. */
#ifndef HS_FW_BOARD_H
#define HS_FW_BOARD_H

#include <stdbool.h>
#include <stdint.h>

#define HS_FW_SYSCLK_HZ 168000000u
#define HS_FW_APB2_HZ   (HS_FW_SYSCLK_HZ / 2u) /* USART1 */
#define HS_FW_APB1_HZ   (HS_FW_SYSCLK_HZ / 4u) /* USART2 */
#ifndef HS_FW_HSE_HZ
#define HS_FW_HSE_HZ 8000000u /* the crystal on an STM32F4 Discovery */
#endif

/* Clocks (board build), GPIO clocks and the USART pins: PA9/PA10 for the
 * link (USART1), PA2/PA3 for the console (USART2), both AF7. False if the
 * crystal or the PLL did not start within its time. */
bool board_init(void);

#endif
