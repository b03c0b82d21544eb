/* The feed's WebSocket framing (src/web/hs_ws.c) against RFC 6455's own
 * examples: the handshake's accept key (1.3), the masked frames of 5.7,
 * the server frame headers of 5.7; and each protocol error of 5.1-5.5 and
 * 7.4 refused with its code, whole or a byte at a time. */
#include <string.h>

#include "hs_test.h"
#include "web/hs_ws.h"

/* Every event of buf, fed in pieces of `step` bytes (0: whole). */
static int events(const uint8_t *buf, size_t n, size_t step, uint64_t max, hs_ws_frame *out,
		  int cap)
{
	hs_ws_rx rx;
	hs_ws_rx_init(&rx, max);
	int k = 0;
	size_t at = 0;
	while (at < n && k < cap) {
		size_t piece = step && n - at > step ? step : n - at;
		size_t used = 0;
		while (used < piece && k < cap) {
			hs_ws_frame f;
			size_t u = hs_ws_rx_take(&rx, buf + at + used, piece - used, &f);
			used += u;
			if (f.event != HS_WS_MORE)
				out[k++] = f;
			if (f.event == HS_WS_ERROR)
				return k;
		}
		at += piece;
	}
	return k;
}

static void test_the_rfc_accept_key(void **state)
{
	(void)state;
	char out[HS_WS_ACCEPT_LEN + 1];
	hs_err err;
	assert_int_equal(hs_ws_accept("dGhlIHNhbXBsZSBub25jZQ==", out, &err), HS_OK);
	assert_string_equal(out, "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
	assert_int_not_equal(hs_ws_accept("dGhlIHNhbXBsZSBub25jZQ", out, &err), HS_OK);
	assert_int_not_equal(hs_ws_accept("dGhlIHNhbXBsZSBub25jZQ=!", out, &err), HS_OK);
	assert_int_not_equal(hs_ws_accept("dGhlIHNhbXBsZSBub25j", out, &err), HS_OK);
	assert_non_null(strstr(err.msg, "Sec-WebSocket-Key"));
	assert_int_not_equal(hs_ws_accept(NULL, out, &err), HS_OK);
}

static void test_the_rfc_masked_frames(void **state)
{
	(void)state;
	/* 5.7: a single-frame masked text message ("Hello"), and a masked
	 * Pong ("Hello") */
	const uint8_t text[] = {0x81, 0x85, 0x37, 0xfa, 0x21, 0x3d, 0x7f, 0x9f, 0x4d, 0x51, 0x58};
	const uint8_t pong[] = {0x8a, 0x85, 0x37, 0xfa, 0x21, 0x3d, 0x7f, 0x9f, 0x4d, 0x51, 0x58};
	for (size_t step = 0; step <= 1; step++) {
		hs_ws_frame f[4];
		assert_int_equal(events(text, sizeof text, step, 4096, f, 4), 1);
		assert_int_equal(f[0].event, HS_WS_DATA);
		assert_int_equal(f[0].data_B, 5);
		assert_int_equal(events(pong, sizeof pong, step, 4096, f, 4), 1);
		assert_int_equal(f[0].event, HS_WS_PONG);
		assert_int_equal(f[0].len, 5);
		assert_memory_equal(f[0].payload, "Hello", 5);
	}
}

static void test_the_rfc_server_headers(void **state)
{
	(void)state;
	uint8_t h[HS_WS_HEADER_MAX_B];
	/* 5.7: "Hello" unmasked; 256 bytes; 64 KiB */
	assert_int_equal(hs_ws_header(h, HS_WS_OP_TEXT, 5), 2);
	assert_memory_equal(h, ((uint8_t[]){0x81, 0x05}), 2);
	assert_int_equal(hs_ws_header(h, HS_WS_OP_BINARY, 256), 4);
	assert_memory_equal(h, ((uint8_t[]){0x82, 0x7e, 0x01, 0x00}), 4);
	assert_int_equal(hs_ws_header(h, HS_WS_OP_BINARY, 65536), 10);
	assert_memory_equal(h, ((uint8_t[]){0x82, 0x7f, 0, 0, 0, 0, 0, 1, 0, 0}), 10);
	assert_int_equal(hs_ws_header(h, HS_WS_OP_BINARY, 65535), 4);
	assert_int_equal(hs_ws_header(h, HS_WS_OP_PING, 125), 2);
}

/* A masked client frame of op with payload p (n bytes), fin or not. */
static size_t frame(uint8_t *out, unsigned op, bool fin, const void *p, size_t n)
{
	const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
	size_t k = 0;
	out[k++] = (uint8_t)((fin ? 0x80 : 0) | op);
	if (n < 126) {
		out[k++] = (uint8_t)(0x80 | n);
	} else {
		out[k++] = 0x80 | 126;
		out[k++] = (uint8_t)(n >> 8);
		out[k++] = (uint8_t)n;
	}
	memcpy(out + k, mask, 4);
	k += 4;
	for (size_t b = 0; b < n; b++)
		out[k++] = ((const uint8_t *)p)[b] ^ mask[b & 3];
	return k;
}

static void test_fragments_pings_and_closes(void **state)
{
	(void)state;
	uint8_t buf[512];
	size_t n = frame(buf, HS_WS_OP_TEXT, false, "Hel", 3);
	n += frame(buf + n, HS_WS_OP_PING, true, "p", 1); /* 5.4: inside a fragmented message */
	n += frame(buf + n, HS_WS_OP_CONT, true, "lo", 2);
	n += frame(buf + n, HS_WS_OP_CLOSE, true,
		   "\x03\xe8"
		   "bye",
		   5);
	for (size_t step = 0; step <= 3; step++) {
		hs_ws_frame f[8];
		assert_int_equal(events(buf, n, step, 4096, f, 8), 3);
		assert_int_equal(f[0].event, HS_WS_PING);
		assert_int_equal(f[0].len, 1);
		assert_int_equal(f[1].event, HS_WS_DATA);
		assert_int_equal(f[1].data_B, 5);
		assert_int_equal(f[2].event, HS_WS_CLOSE);
		assert_int_equal(f[2].code, 1000);
	}
	n = frame(buf, HS_WS_OP_CLOSE, true, "", 0);
	hs_ws_frame f[2];
	assert_int_equal(events(buf, n, 0, 4096, f, 2), 1);
	assert_int_equal(f[0].code, 1005); /* none given */
}

static void refused(const uint8_t *buf, size_t n, uint64_t max, unsigned code, const char *why)
{
	for (size_t step = 0; step <= 1; step++) {
		hs_ws_frame f[4];
		int k = events(buf, n, step, max, f, 4);
		assert_true(k >= 1);
		assert_int_equal(f[k - 1].event, HS_WS_ERROR);
		assert_int_equal(f[k - 1].code, code);
		assert_non_null(strstr(f[k - 1].why, why));
	}
}

static void test_each_protocol_error(void **state)
{
	(void)state;
	uint8_t b[300];
	refused((uint8_t[]){0x81, 0x02, 'h', 'i'}, 4, 4096, 1002, "unmasked");
	refused((uint8_t[]){0x89, 0x00}, 2, 4096, 1002, "unmasked");
	refused((uint8_t[]){0xc1, 0x80, 0, 0, 0, 0}, 6, 4096, 1002, "RSV");
	refused((uint8_t[]){0x83, 0x80, 0, 0, 0, 0}, 6, 4096, 1002, "reserved opcode");
	refused((uint8_t[]){0x8b, 0x80, 0, 0, 0, 0}, 6, 4096, 1002, "reserved opcode");
	refused((uint8_t[]){0x09, 0x80, 0, 0, 0, 0}, 6, 4096, 1002, "fragmented control");
	refused((uint8_t[]){0x89, 0xfe, 0, 200}, 4, 4096, 1002, "over 125");
	refused((uint8_t[]){0x80, 0x80, 0, 0, 0, 0}, 6, 4096, 1002, "continuation");
	refused((uint8_t[]){0x82, 0xff, 0x80, 0, 0, 0, 0, 0, 0, 0}, 10, 4096, 1002, "top bit");
	size_t n = frame(b, HS_WS_OP_TEXT, false, "a", 1);
	n += frame(b + n, HS_WS_OP_TEXT, true, "b", 1);
	refused(b, n, 4096, 1002, "inside a fragmented");
	refused(b, frame(b, HS_WS_OP_CLOSE, true, "\x03", 1), 4096, 1002, "1 byte");
	refused(b, frame(b, HS_WS_OP_CLOSE, true, "\x03\xed", 2), 4096, 1002, "7.4"); /* 1005 */
	refused(b, frame(b, HS_WS_OP_CLOSE, true, "\x03\xe7", 2), 4096, 1002, "7.4"); /* 999 */
	/* too long: from the header alone, before any payload */
	refused((uint8_t[]){0x82, 0xff, 0, 0, 0, 0, 0x0c, 0x80, 0, 0}, 10, 4096, 1009, "longer");
	refused((uint8_t[]){0x82, 0xfe, 0x10, 0x01}, 4, 4096, 1009, "longer");
	n = frame(b, HS_WS_OP_TEXT, false, "abc", 3);
	n += frame(b + n, HS_WS_OP_CONT, true, "de", 2);
	refused(b, n, 4, 1009, "longer"); /* the message, over its fragments */
	/* and a failed reader stays failed */
	hs_ws_rx rx;
	hs_ws_rx_init(&rx, 4096);
	hs_ws_frame f;
	hs_ws_rx_take(&rx, (uint8_t[]){0x81, 0x02}, 2, &f);
	assert_int_equal(f.event, HS_WS_ERROR);
	n = frame(b, HS_WS_OP_PING, true, "x", 1);
	assert_int_equal(hs_ws_rx_take(&rx, b, n, &f), 0);
	assert_int_equal(f.event, HS_WS_ERROR);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_the_rfc_accept_key),
	    cmocka_unit_test(test_the_rfc_masked_frames),
	    cmocka_unit_test(test_the_rfc_server_headers),
	    cmocka_unit_test(test_fragments_pings_and_closes),
	    cmocka_unit_test(test_each_protocol_error),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
