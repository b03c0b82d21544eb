/* The ECU parameter block: what a run tells firmware before it boots. The
 * PIL firmware has no file system and no command line; hilsim puts this
 * block into the target's RAM at HS_ECU_PARAMS_ADDR (QEMU's generic
 * loader, or a debugger on a board) and the firmware reads it at start.
 * Without a valid block the firmware runs its built-in defaults.
 *
 * 512 bytes, little-endian (docs/pil.md has the table):
 *   0 magic u32 = 0x31505348 ("HSP1")  4 size u16 = 512  6 version u16 = 1
 *   8 kp, ki, kd, lpf_hz, stall_ms, current_limit_A  f32 x 6
 *  32 duration_ms u32   36 time_scale u32 (1..64)   40 n_points u8
 *  41 pace u8 (0 free, 1 lockstep), 2 reserved
 *  44 t_s f32 x 32     172 rpm f32 x 32   300 ramp u8 x 32   332 zeros
 * 508 CRC-32 (ISO-HDLC) of bytes 0..507
 *
 * Part of the freestanding wire core: pure functions on caller buffers. */
#ifndef HILSIM_ECU_PARAMS_H
#define HILSIM_ECU_PARAMS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS_ECU_PARAMS_MAGIC      0x31505348u
#define HS_ECU_PARAMS_SIZE       512u
#define HS_ECU_PARAMS_VERSION    1u
#define HS_ECU_PARAMS_MAX_POINTS 32u
#define HS_ECU_PARAMS_MAX_SCALE  64u
/* Where the PIL firmware looks: the last 1 KiB of the STM32F405's 128 KiB
 * main SRAM (its linker script keeps it out of .data and .bss). */
#define HS_ECU_PARAMS_ADDR 0x2001FC00u

/* How the firmware's loop is paced. Free: its own tick (SysTick, time
 * scaled), taking the newest reply at each; what a board on a real UART
 * does. Lockstep: each step waits for the reply to its previous command,
 * its time is the step count, and SysTick only counts the step's cost
 * (deterministic under an instruction-counting emulator). */
typedef enum hs_ecu_pace { HS_ECU_PACE_FREE = 0, HS_ECU_PACE_LOCKSTEP = 1 } hs_ecu_pace;

typedef struct hs_ecu_params {
	float kp, ki, kd, lpf_hz, stall_ms, current_limit_A; /* as hilsim-ecu's flags */
	uint32_t duration_ms;                                /* then duty 0, BYE, idle */
	uint32_t time_scale; /* 1..64: each 1 ms period lasts this many ms of wall time */
	uint8_t pace;        /* hs_ecu_pace */
	uint8_t n_points;    /* setpoint profile, rpm */
	float t_s[HS_ECU_PARAMS_MAX_POINTS];
	float rpm[HS_ECU_PARAMS_MAX_POINTS];
	bool ramp[HS_ECU_PARAMS_MAX_POINTS];
} hs_ecu_params;

/* Writes the block (HS_ECU_PARAMS_SIZE bytes); 0 if cap is too small or
 * n_points is over the maximum. */
HS_API size_t hs_ecu_params_encode(const hs_ecu_params *p, uint8_t *buf, size_t cap);

/* Reads a block: NULL when it is valid, else why not (static text: "no
 * block" when the magic is missing, a bad CRC, another version, a value
 * out of range). */
HS_API const char *hs_ecu_params_decode(const uint8_t *buf, size_t len, hs_ecu_params *out);

#ifdef __cplusplus
}
#endif
#endif
