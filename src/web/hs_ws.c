/* RFC 6455 framing, the server's side (see hs_ws.h). SHA-1 and base64
 * are nettle's. */
#include "hs_ws.h"

#include <nettle/base64.h>
#include <nettle/sha1.h>
#include <string.h>

enum { ST_FIRST, ST_LEN, ST_EXT, ST_MASK, ST_PAYLOAD };

void hs_ws_rx_init(hs_ws_rx *rx, uint64_t max_msg_B)
{
	*rx = (hs_ws_rx){.max_msg_B = max_msg_B};
}

static size_t fail(hs_ws_rx *rx, hs_ws_frame *out, unsigned code, const char *why, size_t used)
{
	rx->failed = true;
	rx->fail_code = code;
	out->event = HS_WS_ERROR;
	out->code = code;
	out->why = why;
	return used;
}

/* RFC 6455 7.4: the codes a peer may send */
static bool close_code_ok(unsigned c)
{
	return (c >= 1000 && c <= 1003) || (c >= 1007 && c <= 1014) || (c >= 3000 && c <= 4999);
}

/* The frame whose payload has all come. true: out holds an event. */
static bool frame_done(hs_ws_rx *rx, hs_ws_frame *out, uint64_t len)
{
	rx->stage = ST_FIRST;
	switch (rx->op) {
	case HS_WS_OP_PING:
	case HS_WS_OP_PONG:
		out->event = rx->op == HS_WS_OP_PING ? HS_WS_PING : HS_WS_PONG;
		out->len = (size_t)len;
		memcpy(out->payload, rx->ctl, (size_t)len);
		return true;
	case HS_WS_OP_CLOSE:
		out->event = HS_WS_CLOSE;
		out->code = len ? (unsigned)rx->ctl[0] << 8 | rx->ctl[1] : 1005u;
		out->len = (size_t)len;
		memcpy(out->payload, rx->ctl, (size_t)len);
		return true;
	default: /* a data frame: the message ends with its FIN */
		rx->msg_B += len;
		rx->in_msg = !rx->fin;
		if (rx->in_msg)
			return false;
		out->event = HS_WS_DATA;
		out->data_B = rx->msg_B;
		rx->msg_B = 0;
		return true;
	}
}

/* The length is known: check it, then the mask. */
static size_t length_known(hs_ws_rx *rx, hs_ws_frame *out, size_t used)
{
	if (!(rx->op & 8) && rx->left > rx->max_msg_B - rx->msg_B)
		return fail(rx, out, 1009, "a message longer than the feed takes", used);
	rx->stage = ST_MASK;
	rx->need = 4;
	rx->have = 0;
	return 0;
}

size_t hs_ws_rx_take(hs_ws_rx *rx, const uint8_t *buf, size_t n, hs_ws_frame *out)
{
	*out = (hs_ws_frame){.event = HS_WS_MORE};
	if (rx->failed)
		return fail(rx, out, rx->fail_code, "the connection has failed", 0);
	size_t k = 0;
	while (k < n) {
		uint8_t c = buf[k++];
		switch (rx->stage) {
		case ST_FIRST:
			rx->fin = c >> 7;
			rx->op = c & 0x0f;
			if (c & 0x70) /* 5.2: no extension is agreed */
				return fail(rx, out, 1002,
					    "RSV bits set, but no extension is agreed", k);
			if ((rx->op >= 3 && rx->op <= 7) || rx->op >= 11)
				return fail(rx, out, 1002, "a reserved opcode", k);
			if ((rx->op & 8) && !rx->fin)
				return fail(rx, out, 1002, "a fragmented control frame", k);
			if (rx->op == HS_WS_OP_CONT && !rx->in_msg)
				return fail(rx, out, 1002, "a continuation of no message", k);
			if ((rx->op == HS_WS_OP_TEXT || rx->op == HS_WS_OP_BINARY) && rx->in_msg)
				return fail(rx, out, 1002, "a new message inside a fragmented one",
					    k);
			rx->stage = ST_LEN;
			break;
		case ST_LEN:
			if (!(c & 0x80)) /* 5.1: a client masks every frame */
				return fail(rx, out, 1002, "an unmasked frame from the client", k);
			c &= 0x7f;
			if ((rx->op & 8) && c > HS_WS_CTL_MAX_B)
				return fail(rx, out, 1002, "a control frame over 125 bytes", k);
			if (c >= 126) {
				rx->stage = ST_EXT;
				rx->need = c == 126 ? 2 : 8;
				rx->have = 0;
				break;
			}
			rx->left = c;
			if (length_known(rx, out, k))
				return k;
			break;
		case ST_EXT:
			rx->ext[rx->have++] = c;
			if (rx->have < rx->need)
				break;
			rx->left = 0;
			for (unsigned b = 0; b < rx->need; b++)
				rx->left = rx->left << 8 | rx->ext[b];
			if (rx->left >> 63) /* 5.2: the most significant bit is 0 */
				return fail(rx, out, 1002, "a 64-bit length with its top bit set",
					    k);
			if (length_known(rx, out, k))
				return k;
			break;
		case ST_MASK:
			rx->mask[rx->have++] = c;
			if (rx->have < 4)
				break;
			rx->stage = ST_PAYLOAD;
			rx->at = 0;
			if (!rx->left && frame_done(rx, out, 0))
				return k;
			break;
		default: { /* the payload: a control frame's kept, data skipped */
			size_t take = (size_t)(rx->left < n - k + 1 ? rx->left : n - k + 1);
			if (rx->op & 8)
				for (size_t b = 0; b < take; b++, rx->at++)
					rx->ctl[rx->at] = buf[k - 1 + b] ^ rx->mask[rx->at & 3];
			else
				rx->at += take;
			k += take - 1;
			rx->left -= take;
			if (!rx->left) {
				uint64_t len = rx->at;
				if (rx->op == HS_WS_OP_CLOSE && len == 1)
					return fail(rx, out, 1002, "a close frame of 1 byte", k);
				if (rx->op == HS_WS_OP_CLOSE && len >= 2 &&
				    !close_code_ok((unsigned)rx->ctl[0] << 8 | rx->ctl[1]))
					return fail(rx, out, 1002,
						    "a close code RFC 6455 7.4 does not allow", k);
				if (frame_done(rx, out, len))
					return k;
			}
		}
		}
	}
	return k;
}

size_t hs_ws_header(uint8_t out[HS_WS_HEADER_MAX_B], unsigned opcode, uint64_t len)
{
	out[0] = (uint8_t)(0x80u | (opcode & 0x0fu));
	if (len < 126) {
		out[1] = (uint8_t)len;
		return 2;
	}
	if (len <= 0xffff) {
		out[1] = 126;
		out[2] = (uint8_t)(len >> 8);
		out[3] = (uint8_t)len;
		return 4;
	}
	out[1] = 127;
	for (int b = 0; b < 8; b++)
		out[2 + b] = (uint8_t)(len >> (56 - 8 * b));
	return 10;
}

hs_status hs_ws_accept(const char *key, char out[HS_WS_ACCEPT_LEN + 1], hs_err *err)
{
	static const char guid[] = "258EAFA5-E914-47DA-95CA-C5AB0DC85B11"; /* RFC 6455 1.3 */
	size_t n = key ? strlen(key) : 0;
	uint8_t raw[BASE64_DECODE_LENGTH(24) + 1];
	size_t got = sizeof raw;
	struct base64_decode_ctx d;
	base64_decode_init(&d);
	if (n != 24 || !base64_decode_update(&d, &got, raw, n, key) || !base64_decode_final(&d) ||
	    got != 16)
		return hs_fail(err, HS_ERR_INVALID,
			       "Sec-WebSocket-Key: not 16 bytes in base64 (24 characters)");
	struct sha1_ctx h;
	uint8_t digest[SHA1_DIGEST_SIZE];
	sha1_init(&h);
	sha1_update(&h, n, (const uint8_t *)key);
	sha1_update(&h, sizeof guid - 1, (const uint8_t *)guid);
	sha1_digest(&h, sizeof digest, digest);
	base64_encode_raw(out, sizeof digest, digest);
	out[HS_WS_ACCEPT_LEN] = '\0';
	return HS_OK;
}
