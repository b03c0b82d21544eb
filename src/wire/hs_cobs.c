#include "hilsim/cobs.h"

size_t hs_cobs_encode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
	if (cap < HS_COBS_MAX(n))
		return 0;
	size_t code_at = 0, o = 1;
	uint8_t code = 1;
	for (size_t i = 0; i < n; i++) {
		if (in[i] == 0) {
			out[code_at] = code;
			code_at = o++;
			code = 1;
			continue;
		}
		out[o++] = in[i];
		if (++code == 0xff) { /* a full block of 254 non-zero bytes */
			out[code_at] = code;
			code = 1;
			if (i + 1 == n)
				return o; /* no block follows: no code byte for it */
			code_at = o++;
		}
	}
	out[code_at] = code;
	return o;
}

size_t hs_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
	size_t i = 0, o = 0;
	while (i < n) {
		uint8_t code = in[i++];
		if (code == 0 || i + code - 1 > n)
			return 0;
		for (uint8_t k = 1; k < code; k++) {
			if (in[i] == 0 || o >= cap)
				return 0;
			out[o++] = in[i++];
		}
		/* a code below 0xff stands for a zero, except at the very end */
		if (code != 0xff && i < n) {
			if (o >= cap)
				return 0;
			out[o++] = 0;
		}
	}
	return o;
}
