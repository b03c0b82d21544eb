/* The wire codec: the example frames of docs/protocol.md decode to the
 * values the page gives, every frame round-trips, each malformed class is
 * rejected for its reason, and COBS matches its published examples. */
#include <stdlib.h>
#include <string.h>

#include "hilsim/ecu_params.h"
#include "hilsim/proto.h"
#include "hs_test.h"
#include <zlib.h>

#include "hilsim/cobs.h"
#include "hilsim/crc32.h"
#include "hilsim/encoder.h"

#ifndef HS_SOURCE_DIR
#error "HS_SOURCE_DIR must be defined"
#endif

/* The bytes of the ```hex block after "<!-- example: NAME -->". */
static size_t doc_example(const char *name, uint8_t *out, size_t cap)
{
	FILE *f = fopen(HS_SOURCE_DIR "/docs/protocol.md", "r");
	assert_non_null(f);
	char line[256], marker[64];
	snprintf(marker, sizeof marker, "<!-- example: %s -->", name);
	bool found = false, in_block = false;
	size_t n = 0;
	while (fgets(line, sizeof line, f)) {
		if (!found) {
			found = strstr(line, marker) != NULL;
			continue;
		}
		if (strncmp(line, "```", 3) == 0) {
			if (in_block)
				break;
			in_block = true;
			continue;
		}
		if (in_block)
			for (char *p = line; *p;) {
				char *end;
				unsigned long v = strtoul(p, &end, 16);
				if (end == p) {
					p++;
					continue;
				}
				assert_true(n < cap);
				out[n++] = (uint8_t)v;
				p = end;
			}
	}
	fclose(f);
	if (!found || n == 0)
		fail_msg("docs/protocol.md has no example '%s'", name);
	return n;
}

static void test_doc_examples_decode_to_the_documented_values(void **state)
{
	(void)state;
	uint8_t b[HS_PROTO_MAX_FRAME];
	size_t n = doc_example("command", b, sizeof b);
	hs_command c;
	assert_int_equal(n, 28);
	assert_int_equal(hs_proto_decode_command(b, n, 0, &c), HS_REJ_NONE);
	assert_int_equal(c.h.seq, 1);
	assert_int_equal(c.h.time_ns, 1000000);
	assert_int_equal(c.n_axes, 1);
	assert_true(c.duty[0] == 0.5f);

	n = doc_example("reply", b, sizeof b);
	hs_reply r;
	assert_int_equal(n, 60);
	assert_int_equal(hs_proto_decode_reply(b, n, &r), HS_REJ_NONE);
	assert_int_equal(r.h.seq, 7);
	assert_int_equal(r.h.time_ns, 2000000);
	assert_int_equal(r.echo_seq, 1);
	assert_int_equal(r.n_axes, 1);
	assert_int_equal(r.status, HS_ST_TIMEOUT);
	assert_int_equal(r.reply_flags, HS_REPLY_TELEMETRY);
	assert_int_equal(r.sim_time_ns, 2000000);
	assert_int_equal(r.axis[0].count, -3);
	assert_int_equal(r.axis[0].io, HS_IO_A);
	assert_int_equal(r.axis[0].io, hs_encoder_ab(-3)); /* what the encoder model gives */
	assert_true(r.axis[0].omega_rad_s == 100.0f && r.axis[0].current_A == 1.5f &&
		    r.axis[0].voltage_V == 24.0f);

	n = doc_example("error", b, sizeof b);
	hs_error_msg e;
	assert_int_equal(n, 28);
	assert_int_equal(hs_proto_decode_error(b, n, &e), HS_REJ_NONE);
	assert_int_equal(e.h.seq, 5); /* the refused frame's seq, and time 0 */
	assert_int_equal(e.h.time_ns, 0);
	assert_int_equal(e.echo_seq, 5);
	assert_int_equal(e.code, HS_ERRCODE_VERSION);
	assert_int_equal(e.supported_version, 1);
	n = doc_example("error-not-owner", b, sizeof b);
	assert_int_equal(hs_proto_decode_error(b, n, &e), HS_REJ_NONE);
	assert_int_equal(e.echo_seq, 12);
	assert_int_equal(e.code, HS_ERRCODE_NOT_OWNER);

	/* the session frames */
	const struct {
		const char *name;
		uint8_t type;
		uint32_t seq;
	} ctl[] = {{"hello", HS_MSG_HELLO, 1},
		   {"reset", HS_MSG_RESET, 2},
		   {"bye", HS_MSG_BYE, 3},
		   {"stats-request", HS_MSG_STATS_REQ, 4}};
	for (size_t k = 0; k < sizeof ctl / sizeof ctl[0]; k++) {
		hs_msg_header h;
		n = doc_example(ctl[k].name, b, sizeof b);
		assert_int_equal(n, 20);
		assert_int_equal(hs_proto_decode_control(b, n, &h), HS_REJ_NONE);
		assert_int_equal(h.type, ctl[k].type);
		assert_int_equal(h.seq, ctl[k].seq);
		assert_int_equal(h.time_ns, (uint64_t)ctl[k].seq * 1000000u);
		uint8_t again[64];
		assert_int_equal(hs_proto_encode_control(&h, ctl[k].type, again, sizeof again), 20);
		assert_memory_equal(again, b, 20);
	}
	n = doc_example("info", b, sizeof b);
	hs_info info;
	assert_int_equal(n, 56);
	assert_int_equal(hs_proto_decode_info(b, n, &info), HS_REJ_NONE);
	assert_int_equal(info.h.time_ns, 5000000);
	assert_int_equal(info.protocol, 1);
	assert_int_equal(info.n_axes, 1);
	assert_int_equal(info.policy, HS_POLICY_EVERY_CYCLE);
	assert_int_equal(info.flags, HS_INFO_TELEMETRY);
	assert_int_equal(info.session_id, 0x12345678);
	assert_int_equal(info.build_id, 0x000100);
	assert_int_equal(info.dt_ns, 1000000);
	assert_int_equal(info.watchdog_periods, 50);
	assert_int_equal(info.axis[0].cpr, 2000);
	assert_int_equal(info.axis[0].counter_bits, 32);
	assert_int_equal(info.axis[0].duty_mode, 0);
	assert_int_equal(info.axis[0].quadrature, 1);
	assert_true(info.axis[0].gear_ratio == 1.0f);
	n = doc_example("stats", b, sizeof b);
	hs_stats_msg st;
	assert_int_equal(n, 56);
	assert_int_equal(hs_proto_decode_stats(b, n, &st), HS_REJ_NONE);
	assert_int_equal(st.n, 4);
	assert_int_equal(st.value[HS_STAT_FRAMES], 10);
	assert_int_equal(st.value[HS_STAT_COMMANDS], 8);
	assert_int_equal(st.value[HS_STAT_REPLIES], 8);
	assert_int_equal(st.value[HS_STAT_REPLIES_DROPPED], 0);

	/* the page's CRC check value */
	assert_int_equal(hs_proto_crc32((const uint8_t *)"123456789", 9), 0xCBF43926u);
}

static void test_frames_round_trip(void **state)
{
	(void)state;
	uint8_t b[HS_PROTO_MAX_FRAME];
	for (unsigned n = 1; n <= HS_PROTO_MAX_AXES; n++) {
		hs_command c = {.h = {.seq = 1000 + n, .time_ns = 0x1122334455667788ULL},
				.n_axes = (uint8_t)n};
		for (unsigned k = 0; k < n; k++)
			c.duty[k] = (float)k / 16.0f - 0.5f;
		size_t len = hs_proto_encode_command(&c, b, sizeof b);
		assert_int_equal(len, 24 + 4 * n);
		hs_command d;
		assert_int_equal(hs_proto_decode_command(b, len, n, &d), HS_REJ_NONE);
		assert_int_equal(d.h.seq, c.h.seq);
		assert_int_equal(d.h.time_ns, c.h.time_ns);
		assert_memory_equal(d.duty, c.duty, n * sizeof(float));

		for (int tel = 0; tel < 2; tel++) {
			hs_reply r = {.h = {.seq = 7},
				      .echo_seq = 99,
				      .n_axes = (uint8_t)n,
				      .status = 0x3f,
				      .reply_flags = tel ? HS_REPLY_TELEMETRY : 0,
				      .sim_time_ns = 123456789};
			for (unsigned k = 0; k < n; k++)
				r.axis[k] =
				    (hs_reply_axis){.count = (int64_t)k * -1000000007LL,
						    .io = (uint8_t)(k & 7),
						    .flags = (uint8_t)(k & 3),
						    .omega_rad_s = tel ? (float)k * 1.5f : 0.0f,
						    .current_A = tel ? -0.25f * (float)k : 0.0f,
						    .voltage_V = tel ? 48.0f : 0.0f};
			len = hs_proto_encode_reply(&r, b, sizeof b);
			assert_int_equal(len, 36 + (tel ? 24 : 12) * n);
			hs_reply q;
			assert_int_equal(hs_proto_decode_reply(b, len, &q), HS_REJ_NONE);
			assert_int_equal(q.echo_seq, 99);
			assert_int_equal(q.status, 0x3f);
			assert_int_equal(q.sim_time_ns, 123456789);
			for (unsigned k = 0; k < n; k++) {
				assert_int_equal(q.axis[k].count, r.axis[k].count);
				assert_int_equal(q.axis[k].io, r.axis[k].io);
				assert_true(q.axis[k].omega_rad_s == r.axis[k].omega_rad_s);
				assert_true(q.axis[k].voltage_V == r.axis[k].voltage_V);
			}
		}
	}
}

static void test_each_malformed_class_is_rejected_for_its_reason(void **state)
{
	(void)state;
	uint8_t good[64], b[128];
	hs_command c = {.h = {.seq = 5}, .n_axes = 2, .duty = {0.1f, 0.2f}};
	size_t n = hs_proto_encode_command(&c, good, sizeof good);
	hs_command d;
#define RESEAL(buf, len)                                                                           \
	do {                                                                                       \
		uint32_t crc_ = hs_proto_crc32(buf, (len)-4);                                      \
		memcpy((buf) + (len)-4, &crc_, 4);                                                 \
	} while (0)

	assert_int_equal(hs_proto_decode_command(good, 10, 2, &d), HS_REJ_SHORT);
	memcpy(b, good, n);
	b[0] = 'X';
	assert_int_equal(hs_proto_decode_command(b, n, 2, &d), HS_REJ_MAGIC);
	memcpy(b, good, n);
	b[21] ^= 0x40; /* a flipped bit in a duty */
	assert_int_equal(hs_proto_decode_command(b, n, 2, &d), HS_REJ_CRC);
	memcpy(b, good, n);
	b[2] = 2;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 2, &d), HS_REJ_VERSION);
	assert_int_equal(d.h.seq, 5); /* known, so the server can answer */
	memcpy(b, good, n);
	b[3] = HS_MSG_REPLY;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 2, &d), HS_REJ_TYPE);
	memcpy(b, good, n);
	b[16] = 17;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 0, &d), HS_REJ_AXES);
	assert_int_equal(hs_proto_decode_command(good, n, 3, &d),
			 HS_REJ_AXES); /* not the server's */
	memcpy(b, good, n);
	b[16] = 0;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 0, &d), HS_REJ_AXES);
	/* one axis more than the length holds: short; one less: long */
	memcpy(b, good, n);
	b[16] = 3;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 0, &d), HS_REJ_SHORT);
	memcpy(b, good, n);
	b[16] = 1;
	RESEAL(b, n);
	assert_int_equal(hs_proto_decode_command(b, n, 0, &d), HS_REJ_LONG);
	const float bad[] = {NAN, INFINITY, -INFINITY};
	for (int k = 0; k < 3; k++) {
		hs_command x = c;
		x.duty[1] = bad[k];
		size_t m = hs_proto_encode_command(&x, b, sizeof b);
		assert_int_equal(hs_proto_decode_command(b, m, 2, &d), HS_REJ_DUTY);
	}
	assert_int_equal(hs_proto_decode_command(good, n, 2, &d), HS_REJ_NONE);
}

/* COBS examples from Cheshire & Baker's paper and its common test set. */
static void test_cobs_matches_the_published_examples(void **state)
{
	(void)state;
	struct {
		uint8_t in[8], out[10];
		size_t n_in, n_out;
	} ex[] = {
	    {{0x00}, {0x01, 0x01}, 1, 2},
	    {{0x00, 0x00}, {0x01, 0x01, 0x01}, 2, 3},
	    {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}, 4, 5},
	    {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}, 4, 5},
	    {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}, 4, 5},
	};
	uint8_t enc[300], dec[300];
	for (size_t k = 0; k < sizeof ex / sizeof ex[0]; k++) {
		size_t n = hs_cobs_encode(ex[k].in, ex[k].n_in, enc, sizeof enc);
		assert_int_equal(n, ex[k].n_out);
		assert_memory_equal(enc, ex[k].out, n);
		assert_int_equal(hs_cobs_decode(enc, n, dec, sizeof dec), ex[k].n_in);
		assert_memory_equal(dec, ex[k].in, ex[k].n_in);
	}
	/* 254 non-zero bytes: one full block, FF then the bytes */
	uint8_t in[255];
	for (int k = 0; k < 255; k++)
		in[k] = (uint8_t)(k + 1);
	size_t n = hs_cobs_encode(in, 254, enc, sizeof enc);
	assert_int_equal(n, 255);
	assert_int_equal(enc[0], 0xff);
	assert_int_equal(hs_cobs_decode(enc, n, dec, sizeof dec), 254);
	assert_memory_equal(dec, in, 254);
	/* 255 non-zero bytes: FF block, then 02 FF */
	n = hs_cobs_encode(in, 255, enc, sizeof enc);
	assert_int_equal(n, 257);
	assert_int_equal(enc[255], 0x02);
	assert_int_equal(enc[256], 0xff);
	assert_int_equal(hs_cobs_decode(enc, n, dec, sizeof dec), 255);
	/* invalid: a zero inside, a code past the end */
	const uint8_t z[] = {0x03, 0x11, 0x00};
	assert_int_equal(hs_cobs_decode(z, 3, dec, sizeof dec), 0);
	const uint8_t past[] = {0x05, 0x11};
	assert_int_equal(hs_cobs_decode(past, 2, dec, sizeof dec), 0);
}

/* The freestanding core's CRC against zlib's, an independent
 * implementation: the check value, random frames of every length up to
 * the largest, and a CRC continued over two pieces. */
static void test_core_crc_agrees_with_zlib_on_random_inputs(void **state)
{
	(void)state;
	assert_int_equal(hs_crc32_sw(0, (const uint8_t *)"123456789", 9), 0xCBF43926u);
	assert_int_equal(hs_crc32_sw(0, NULL, 0), 0u);
	uint64_t x = 0x9E3779B97F4A7C15u;
	uint8_t b[2 * HS_PROTO_MAX_FRAME];
	for (int trial = 0; trial < 2000; trial++) {
		size_t len = (size_t)(trial % (int)sizeof b);
		for (size_t k = 0; k < len; k++) {
			x ^= x << 13, x ^= x >> 7, x ^= x << 17; /* xorshift64 */
			b[k] = (uint8_t)x;
		}
		uint32_t z = (uint32_t)crc32(crc32(0L, Z_NULL, 0), b, (uInt)len);
		if (hs_crc32_sw(0, b, len) != z)
			fail_msg("length %zu: core %08x, zlib %08x", len, hs_crc32_sw(0, b, len),
				 z);
		size_t cut = len / 3;
		assert_int_equal(hs_crc32_sw(hs_crc32_sw(0, b, cut), b + cut, len - cut), z);
		assert_int_equal(hs_proto_crc32(b, len), z);
	}
}

/* Every reason has the name docs/protocol.md gives it (the STATS and JSON
 * keys): the list there is the oracle. */
static void test_reject_names_are_the_documented_ones(void **state)
{
	(void)state;
	static const char *const doc[HS_REJ_COUNT] = {
	    "none",     "short",    "long", "bad_magic", "bad_crc",   "version",  "unknown_type",
	    "bad_axes", "bad_duty", "peer", "framing",   "not_owner", "stale_seq"};
	for (int k = 0; k < HS_REJ_COUNT; k++) {
		assert_non_null(hs_reject_name((hs_reject)k));
		assert_string_equal(hs_reject_name((hs_reject)k), doc[k]);
	}
	assert_string_equal(hs_reject_name(HS_REJ_COUNT), "?");
}

/* The ECU parameter block: a round trip, the CRC guarding every byte, and
 * the documented offsets (docs/pil.md) read back by hand. */
static void test_ecu_params_round_trip_and_layout(void **state)
{
	(void)state;
	hs_ecu_params p = {.kp = 4.9e-4f,
			   .ki = 0.168f,
			   .lpf_hz = 150.0f,
			   .stall_ms = 20.0f,
			   .duration_ms = 2500,
			   .time_scale = 8,
			   .n_points = 3,
			   .t_s = {0.0f, 0.1f, 0.9f},
			   .rpm = {0.0f, 3000.0f, 6000.0f},
			   .ramp = {false, false, true}};
	uint8_t b[HS_ECU_PARAMS_SIZE], c[HS_ECU_PARAMS_SIZE];
	assert_int_equal(hs_ecu_params_encode(&p, b, sizeof b - 1), 0);
	assert_int_equal(hs_ecu_params_encode(&p, b, sizeof b), HS_ECU_PARAMS_SIZE);
	hs_ecu_params q;
	assert_null(hs_ecu_params_decode(b, sizeof b, &q));
	assert_memory_equal(&p.t_s, &q.t_s, sizeof p.t_s);
	assert_int_equal(q.duration_ms, 2500);
	assert_int_equal(q.time_scale, 8);
	assert_int_equal(b[36], 8);
	assert_true(q.ramp[2] && !q.ramp[1]);
	/* magic "HSP1", size 512, version 1, duration at 32, n at 40, rpm[1] at 176 */
	assert_memory_equal(b, "HSP1\x00\x02\x01\x00", 8);
	assert_int_equal(b[32] | b[33] << 8, 2500);
	assert_int_equal(b[40], 3);
	float rpm1;
	memcpy(&rpm1, b + 176, 4);
	assert_true(rpm1 == 3000.0f);
	assert_int_equal((uint32_t)crc32(0, b, 508),
			 (uint32_t)(b[508] | b[509] << 8 | b[510] << 16 | (uint32_t)b[511] << 24));
	for (size_t k = 0; k < sizeof b; k += 37) {
		memcpy(c, b, sizeof b);
		c[k] ^= 0x10;
		assert_non_null(hs_ecu_params_decode(c, sizeof c, &q));
	}
	memset(c, 0, sizeof c);
	assert_string_equal(hs_ecu_params_decode(c, sizeof c, &q), "no block");
	/* pace at byte 41: 0 free (the default above), 1 lockstep, 2 refused */
	assert_int_equal(b[41], HS_ECU_PACE_FREE);
	assert_int_equal(q.pace, HS_ECU_PACE_FREE);
	p.pace = HS_ECU_PACE_LOCKSTEP;
	assert_int_equal(hs_ecu_params_encode(&p, b, sizeof b), HS_ECU_PARAMS_SIZE);
	assert_int_equal(b[41], 1);
	assert_null(hs_ecu_params_decode(b, sizeof b, &q));
	assert_int_equal(q.pace, HS_ECU_PACE_LOCKSTEP);
	b[41] = 2;
	uint32_t crc = (uint32_t)crc32(0, b, 508);
	memcpy(b + 508, &crc, 4); /* a valid block, with a pace there is not */
	assert_non_null(strstr(hs_ecu_params_decode(b, sizeof b, &q), "pace"));
	p.pace = 2;
	assert_int_equal(hs_ecu_params_encode(&p, b, sizeof b), 0);
	p.pace = HS_ECU_PACE_FREE;
	p.t_s[2] = 0.05f; /* not increasing */
	hs_ecu_params_encode(&p, b, sizeof b);
	assert_non_null(strstr(hs_ecu_params_decode(b, sizeof b, &q), "increasing"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_doc_examples_decode_to_the_documented_values),
	    cmocka_unit_test(test_frames_round_trip),
	    cmocka_unit_test(test_each_malformed_class_is_rejected_for_its_reason),
	    cmocka_unit_test(test_cobs_matches_the_published_examples),
	    cmocka_unit_test(test_core_crc_agrees_with_zlib_on_random_inputs),
	    cmocka_unit_test(test_reject_names_are_the_documented_ones),
	    cmocka_unit_test(test_ecu_params_round_trip_and_layout),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
