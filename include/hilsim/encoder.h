/* Incremental quadrature encoder: pure functions on a 64-bit count.
 *
 * The plant keeps the true position as whole revolutions plus a fraction,
 * and derives counts = floor(theta * cpr / 2pi) from it. These helpers turn
 * that count into what the sensor interface shows: a wrapped counter of 16,
 * 32 or 64 bits, the A/B quadrature state and the index pulse. RT-safe.
 */
#ifndef HILSIM_ENCODER_H
#define HILSIM_ENCODER_H

#include "hilsim/status.h"
#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Count from a position of rev whole turns plus frac_rev in [0, 1).
 * floor, not truncation: counts go down through zero as -1, -2, ... */
HS_API int64_t hs_encoder_count(int64_t rev, double frac_rev, uint32_t cpr);

/* The counter register of `bits` (16, 32, 64) as hardware timers show it:
 * the count modulo 2^bits, read as a two's-complement signed value. */
HS_API int64_t hs_encoder_wrap(int64_t count, unsigned bits);

/* Largest count change per sample the counter can represent without
 * ambiguity: 2^(bits-1) - 1. A larger change sets the saturated flag. */
HS_API int64_t hs_encoder_max_delta(unsigned bits);

/* Quadrature x4 state: count mod 4 -> (A,B) = 00, 10, 11, 01. Counting up,
 * A leads B. Bit 0 of the result is A, bit 1 is B. */
HS_API unsigned hs_encoder_ab(int64_t count);

/* Index pulse: high for the one count per revolution where count mod cpr
 * is 0. */
HS_API bool hs_encoder_index(int64_t count, uint32_t cpr);

#ifdef __cplusplus
}
#endif
#endif
