/* The STM32F405 registers the firmware touches (RM0090), and the Cortex-M4
 * core's (ARMv7-M ARM). Only what is used: a newcomer can check each
 * address against the manual. */
#ifndef HS_FW_STM32F4_H
#define HS_FW_STM32F4_H

#include <stdint.h>

#define REG32(addr) (*(volatile uint32_t *)(addr))

/* core: SysTick, SCB, NVIC */
#define SYST_CSR           REG32(0xE000E010u)
#define SYST_RVR           REG32(0xE000E014u)
#define SYST_CVR           REG32(0xE000E018u)
#define SCB_ICSR           REG32(0xE000ED04u)
#define SCB_ICSR_PENDSTSET (1u << 26) /* SysTick pending: wrapped, not yet counted */
#define SCB_VTOR           REG32(0xE000ED08u)
#define SCB_CPACR          REG32(0xE000ED88u)
#define SCB_SHPR3          REG32(0xE000ED20u) /* bits 31:24: SysTick priority */
#define NVIC_ISER(n)       REG32(0xE000E100u + 4u * (n))
#define NVIC_IPR(n)        (*(volatile uint8_t *)(0xE000E400u + (n)))
#define SYST_CSR_ENABLE    (1u << 0)
#define SYST_CSR_TICKINT   (1u << 1)
#define SYST_CSR_CLKSOURCE (1u << 2) /* the processor clock */

/* RCC (reset and clock control) */
#define RCC_BASE    0x40023800u
#define RCC_CR      REG32(RCC_BASE + 0x00u)
#define RCC_PLLCFGR REG32(RCC_BASE + 0x04u)
#define RCC_CFGR    REG32(RCC_BASE + 0x08u)
#define RCC_AHB1ENR REG32(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG32(RCC_BASE + 0x40u)
#define RCC_APB2ENR REG32(RCC_BASE + 0x44u)
#define FLASH_ACR   REG32(0x40023C00u)

/* GPIOA */
#define GPIOA_MODER REG32(0x40020000u)
#define GPIOA_AFRL  REG32(0x40020020u)
#define GPIOA_AFRH  REG32(0x40020024u)

/* USART: SR, DR, BRR, CR1 at these offsets from each base */
#define USART1_BASE      0x40011000u /* APB2, IRQ 37, PA9 TX / PA10 RX, AF7 */
#define USART2_BASE      0x40004400u /* APB1, IRQ 38, PA2 TX / PA3 RX, AF7 */
#define USART_SR(b)      REG32((b) + 0x00u)
#define USART_DR(b)      REG32((b) + 0x04u)
#define USART_BRR(b)     REG32((b) + 0x08u)
#define USART_CR1(b)     REG32((b) + 0x0Cu)
#define USART_SR_ORE     (1u << 3)
#define USART_SR_RXNE    (1u << 5)
#define USART_SR_TXE     (1u << 7)
#define USART_CR1_RE     (1u << 2)
#define USART_CR1_TE     (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_UE     (1u << 13)
#define IRQ_USART1       37u

#endif
