/* RFC 6455 WebSocket framing, the server's side, for the live view's feed
 * (hs_web.c owns the socket; this file only reads and writes bytes).
 *
 * The feed needs nothing from a browser but control frames, so the reader
 * keeps no data: a data message is counted and skipped, and one that says
 * it is longer than max_msg_B ends the connection (1009) from its header,
 * before any of its payload is taken. Everything RFC 6455 5.1-5.5 makes a
 * protocol error ends it with 1002: an unmasked client frame, RSV bits (no
 * extension is ever agreed), a reserved opcode, a fragmented or oversized
 * control frame, a continuation with no message, a close of 1 byte. */
#ifndef HS_WS_H
#define HS_WS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#define HS_WS_CTL_MAX_B    125u /* a control frame's payload, at most (5.5) */
#define HS_WS_HEADER_MAX_B 10u  /* a server frame's header, at most */
#define HS_WS_ACCEPT_LEN   28u  /* Sec-WebSocket-Accept's characters */

enum {
	HS_WS_OP_CONT = 0x0,
	HS_WS_OP_TEXT = 0x1,
	HS_WS_OP_BINARY = 0x2,
	HS_WS_OP_CLOSE = 0x8,
	HS_WS_OP_PING = 0x9,
	HS_WS_OP_PONG = 0xA,
};

typedef enum hs_ws_event {
	HS_WS_MORE,  /* the input is used up: give more */
	HS_WS_PING,  /* payload: answer with a PONG of it */
	HS_WS_PONG,  /* payload: ours back */
	HS_WS_CLOSE, /* the peer closes: code (1005: none given) */
	HS_WS_DATA,  /* a data message ended: bytes counted in data_B */
	HS_WS_ERROR, /* code: 1002 or 1009, why: one line; the connection ends */
} hs_ws_event;

typedef struct hs_ws_frame {
	hs_ws_event event;
	unsigned code;                    /* HS_WS_CLOSE, HS_WS_ERROR */
	const char *why;                  /* HS_WS_ERROR */
	uint8_t payload[HS_WS_CTL_MAX_B]; /* a control frame's, unmasked */
	size_t len;
	uint64_t data_B; /* HS_WS_DATA: the message's payload bytes */
} hs_ws_frame;

typedef struct hs_ws_rx {
	uint64_t max_msg_B; /* a data message's payload, at most */
	/* the parser's state */
	unsigned stage; /* 0: first byte, 1: length, 2: extended length, 3: mask, 4: payload */
	uint8_t op, fin, ext[8];
	unsigned need, have;
	uint64_t left; /* payload bytes still to come */
	uint8_t mask[4];
	uint64_t at; /* payload bytes so far, for the mask's phase */
	bool in_msg; /* a fragmented data message goes on */
	uint64_t msg_B;
	uint8_t ctl[HS_WS_CTL_MAX_B];
	bool failed;
	unsigned fail_code;
} hs_ws_rx;

void hs_ws_rx_init(hs_ws_rx *rx, uint64_t max_msg_B);

/* Parses from buf[0..n): returns the bytes used and stops at the first
 * event (out->event; HS_WS_MORE when it used them all). After HS_WS_ERROR
 * every further call returns the error again and uses nothing. */
size_t hs_ws_rx_take(hs_ws_rx *rx, const uint8_t *buf, size_t n, hs_ws_frame *out);

/* A server frame's header (FIN, unmasked) for a payload of len bytes;
 * returns its length (2, 4 or 10). */
size_t hs_ws_header(uint8_t out[HS_WS_HEADER_MAX_B], unsigned opcode, uint64_t len);

/* Sec-WebSocket-Accept for a client's Sec-WebSocket-Key (4.2.1: base64
 * of 16 bytes, else HS_ERR_INVALID naming it): base64(SHA-1(key + the
 * RFC's GUID)), NUL-terminated. */
hs_status hs_ws_accept(const char *key, char out[HS_WS_ACCEPT_LEN + 1], hs_err *err);

#endif
