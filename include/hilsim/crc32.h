/* CRC-32 (ISO-HDLC: reflected polynomial 0xEDB88320, init and final xor
 * 0xFFFFFFFF), the trailer of every hilsim frame; the same CRC as zlib's
 * crc32(). Check value: hs_crc32_sw("123456789", 9) == 0xCBF43926.
 *
 * Part of the freestanding wire core: no OS, no allocation. Pure
 * functions: RT-safe, any thread, and fit for firmware.
 */
#ifndef HILSIM_CRC32_H
#define HILSIM_CRC32_H

#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The core's own CRC: four bits per table step (a 64-byte table, small
 * enough for a microcontroller's flash). Continue a CRC by passing the
 * previous result as crc (start with 0). */
HS_API uint32_t hs_crc32_sw(uint32_t crc, const uint8_t *p, size_t len);

#ifdef __cplusplus
}
#endif
#endif
