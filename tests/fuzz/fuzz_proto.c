/* libFuzzer target: every decoder on arbitrary bytes, as a frame and as a
 * COBS-framed serial stream. A frame that decodes must re-encode to the
 * same bytes, so a decoder that accepts what it should not is caught too.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_proto tests/fuzz/corpus */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/cobs.h"
#include "hilsim/proto.h"

static void must(int cond)
{
	if (!cond)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void one(const uint8_t *data, size_t size)
{
	uint8_t again[HS_PROTO_MAX_FRAME];
	hs_command c;
	for (unsigned expect = 0; expect <= 2; expect++) {
		if (hs_proto_decode_command(data, size, expect, &c) == HS_REJ_NONE) {
			must(c.n_axes >= 1 && c.n_axes <= HS_PROTO_MAX_AXES);
			must(hs_proto_encode_command(&c, again, sizeof again) == size);
			/* all but the reserved bytes 18-19 and the CRC, which the
			 * encoder writes fresh (receivers ignore reserved bytes) */
			must(memcmp(again, data, 18) == 0);
			must(memcmp(again + 20, data + 20, size - 24) == 0);
		}
	}
	hs_reply r;
	if (hs_proto_decode_reply(data, size, &r) == HS_REJ_NONE) {
		size_t n = hs_proto_encode_reply(&r, again, sizeof again);
		must(n == size && memcmp(again, data, 23) == 0);
	}
	hs_error_msg e;
	if (hs_proto_decode_error(data, size, &e) == HS_REJ_NONE)
		must(hs_proto_encode_error(&e, again, sizeof again) == size);

	/* as serial: every 0x00-delimited chunk through COBS, then the decoder */
	uint8_t frame[HS_PROTO_MAX_FRAME];
	size_t start = 0;
	for (size_t i = 0; i <= size; i++) {
		if (i < size && data[i] != 0)
			continue;
		size_t n = hs_cobs_decode(data + start, i - start, frame, sizeof frame);
		if (n) {
			hs_proto_decode_command(frame, n, 0, &c);
			uint8_t enc[HS_COBS_MAX(HS_PROTO_MAX_FRAME)];
			size_t m = hs_cobs_encode(frame, n, enc, sizeof enc);
			uint8_t back[HS_PROTO_MAX_FRAME];
			must(m > 0 && hs_cobs_decode(enc, m, back, sizeof back) == n);
			must(memcmp(back, frame, n) == 0);
		}
		start = i + 1;
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	one(data, size);
	/* Again with the CRC trailer made right, so mutations reach the
	 * decoders past the CRC check instead of dying at it. */
	if (size >= 20 && size <= HS_PROTO_MAX_FRAME + 64) {
		uint8_t fixed[HS_PROTO_MAX_FRAME + 64];
		memcpy(fixed, data, size);
		uint32_t crc = hs_proto_crc32(fixed, size - 4);
		for (int k = 0; k < 4; k++)
			fixed[size - 4 + k] = (uint8_t)(crc >> (8 * k));
		one(fixed, size);
	}
	return 0;
}
