/* libFuzzer target: the feed's WebSocket reader (src/web/hs_ws.c). The
 * input's first byte picks the piece size; the rest is what a client sent.
 * Fed whole and in pieces, the reader gives the same events; it always
 * moves (bytes used, or an event), never reads past its input (ASan),
 * keeps control payloads within 125 bytes and messages within its limit,
 * and once failed stays failed.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_ws tests/fuzz/corpus-ws
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "web/hs_ws.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAX_EVENTS 256

typedef struct seen {
	int n;
	hs_ws_frame f[MAX_EVENTS];
} seen;

static void run(const uint8_t *buf, size_t n, size_t step, seen *s)
{
	hs_ws_rx rx;
	hs_ws_rx_init(&rx, 64);
	s->n = 0;
	for (size_t at = 0; at < n && s->n < MAX_EVENTS;) {
		size_t piece = step && n - at > step ? step : n - at;
		uint8_t *copy = malloc(piece); /* exactly the piece: ASan sees overreads */
		if (!copy)
			abort();
		memcpy(copy, buf + at, piece);
		size_t used = 0;
		while (used < piece && s->n < MAX_EVENTS) {
			hs_ws_frame f;
			size_t u = hs_ws_rx_take(&rx, copy + used, piece - used, &f);
			if (u > piece - used || (u == 0 && f.event == HS_WS_MORE))
				abort();
			used += u;
			if (f.event == HS_WS_MORE)
				continue;
			if (f.len > HS_WS_CTL_MAX_B || (f.event == HS_WS_DATA && f.data_B > 64))
				abort();
			s->f[s->n++] = f;
			if (f.event == HS_WS_ERROR) {
				if (hs_ws_rx_take(&rx, copy, piece, &f) != 0 ||
				    f.event != HS_WS_ERROR)
					abort();
				free(copy);
				return;
			}
		}
		free(copy);
		at += piece;
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size < 1 || size > 1 << 16)
		return 0;
	static seen whole, parts;
	run(data + 1, size - 1, 0, &whole);
	run(data + 1, size - 1, 1u + data[0] % 17u, &parts);
	if (whole.n != parts.n)
		abort();
	for (int k = 0; k < whole.n; k++) {
		const hs_ws_frame *a = &whole.f[k], *b = &parts.f[k];
		if (a->event != b->event || a->code != b->code || a->len != b->len ||
		    a->data_B != b->data_B || memcmp(a->payload, b->payload, a->len))
			abort();
	}
	return 0;
}
