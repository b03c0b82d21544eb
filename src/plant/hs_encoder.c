/* Encoder quantisation, counter wrap and quadrature state. */
#include <math.h>

#include "hilsim/encoder.h"

int64_t hs_encoder_count(int64_t rev, double frac_rev, uint32_t cpr)
{
	/* frac_rev is in [0, 1), so floor() of the fraction is never negative;
	 * the sign lives in rev, which makes counts go -1, -2, ... below zero. */
	return rev * (int64_t)cpr + (int64_t)floor(frac_rev * (double)cpr);
}

int64_t hs_encoder_wrap(int64_t count, unsigned bits)
{
	switch (bits) {
	case 16: return (int16_t)(uint16_t)(uint64_t)count;
	case 32: return (int32_t)(uint32_t)(uint64_t)count;
	default: return count;
	}
}

int64_t hs_encoder_max_delta(unsigned bits)
{
	return bits >= 64 ? INT64_MAX : ((int64_t)1 << (bits - 1)) - 1;
}

unsigned hs_encoder_ab(int64_t count)
{
	/* Two's complement & 3 is count mod 4 rounded towards -inf. */
	static const unsigned gray[4] = {0u, 1u, 3u, 2u}; /* A=bit0, B=bit1 */
	return gray[(uint64_t)count & 3u];
}

bool hs_encoder_index(int64_t count, uint32_t cpr)
{
	int64_t m = count % (int64_t)cpr;
	return m == 0;
}
