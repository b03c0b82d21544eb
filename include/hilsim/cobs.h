/* Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999): a frame is
 * encoded without zero bytes, so a single 0x00 delimits frames on a serial
 * line. The overhead is at most one byte in 254, plus the delimiter.
 * Part of the freestanding wire core. Pure functions on caller buffers:
 * RT-safe, any thread, fit for firmware. */
#ifndef HILSIM_COBS_H
#define HILSIM_COBS_H

#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Worst-case encoded size of n bytes, without the trailing delimiter. */
#define HS_COBS_MAX(n) ((n) + (n) / 254 + 1)

/* Encodes n bytes of in into out (no delimiter written). Returns the
 * encoded length, or 0 if cap is too small. */
HS_API size_t hs_cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* Decodes one frame (without its delimiter). Returns the decoded length,
 * or 0 if the input is not valid COBS (a zero byte, or a code running past
 * the end) or does not fit in cap. */
HS_API size_t hs_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

#ifdef __cplusplus
}
#endif
#endif
