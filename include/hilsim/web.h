/* The live view: the running session in a browser, and a UDP stream for
 * plotting tools (PlotJuggler). See docs/web.md.
 *
 *   cycle ──▶ trace ring ──▶ the one drainer ──▶ hs_web_row / hs_web_cycle
 *                                                 │ (lock-free rings; full: counted, dropped)
 *                              web thread ◀───────┘ 25 batches a second
 *                                │                    ├──▶ each browser's queue ──▶ its sender
 *                                │                    └──▶ UDP datagrams (--stream)
 *                                └── history: the last keep_rows rows, for the page and CSV
 *   browser ──HTTP──▶ libmicrohttpd, a thread per connection: the page, INFO,
 *                     counters, trace.csv, controls (hilsim/live.h, under one lock)
 *           ──/ws───▶ the feed's own reader (RFC 6455 framed by hilsim)
 *
 * Nothing here runs on the real-time thread, and nothing it does can block
 * the drainer: a slow or stalled browser loses display samples (counted,
 * shown on the page), never the session's. The HTTP server is libmicrohttpd;
 * a connection silent for 2 s ends, one address holds per_addr connections
 * at most, a feed silent for feed_idle_s ends (it is PINGed first).
 * On a loopback address every request must name the host it was sent to
 * (127.0.0.1, localhost or [::1]: no DNS rebinding) and controls must come
 * from the page's own origin; on any other address a random token, printed
 * at the start, is required on every request. Not RT.
 */
#ifndef HILSIM_WEB_H
#define HILSIM_WEB_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "hilsim/engine.h"
#include "hilsim/live.h"
#include "hilsim/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_web_cfg {
	const char *listen;    /* "[ADDR:]PORT"; ADDR default 127.0.0.1; PORT 0: any free one;
				  NULL: no web server (the stream alone) */
	const char *stream;    /* "udp:ADDR:PORT" (PlotJuggler's UDP server), or NULL */
	double stream_hz;      /* datagrams a second (default 50) */
	double push_hz;        /* batches a second to each browser (default 25) */
	size_t keep_rows;      /* trace rows kept for the page and trace.csv (default 1 Mi) */
	unsigned n_axes;       /* 1..16 */
	bool thermal;          /* rows carry winding_C, as the trace then does */
	bool sampled;          /* rows carry current_sampled_A (after winding_C), as the
				  trace then does */
	double dt_s;           /* the plant step */
	const char *info_json; /* the session's INFO, a JSON object (copied) */
	const char *setpoint;  /* the speed setpoint to draw, "T=RPM,..." as [ecu] setpoint
				  (T~RPM ramps), in plant time; NULL: none */
	hs_live *live;         /* the controls; NULL: the page shows none */
	/* The session's counters as one JSON object, written to f on the web
	 * thread (atomics only: the cycle may be running). Required. */
	void (*counters_json)(void *ctx, FILE *f);
	/* Recording the trace (--trace) on or off, from the page; NULL: the
	 * page offers no such control. Called under the control lock. */
	void (*set_recording)(void *ctx, bool on);
	void *ctx;
	unsigned max_feeds; /* browsers on the feed at once (--web-feeds, default 16) */
	unsigned per_addr;  /* connections from one address at once, feeds included
			       (--web-per-addr, default 8) */
	double feed_idle_s; /* a feed whose client sends nothing, not even the PONG to
			       the PING sent after a third of it, ends (--web-idle,
			       default 30 s) */
} hs_web_cfg;

#define HS_WEB_FEEDS_DEFAULT    16u
#define HS_WEB_FEEDS_MAX        64u
#define HS_WEB_PER_ADDR_DEFAULT 8u
#define HS_WEB_IDLE_S_DEFAULT   30.0

HS_API void hs_web_cfg_defaults(hs_web_cfg *c);

typedef struct hs_web hs_web; /* opaque */

/* Binds, starts the HTTP server and the web thread. Errors name the option and
 * value ("--web 0.0.0.0:80: cannot listen: ..."). Init time. */
HS_API hs_status hs_web_start(const hs_web_cfg *cfg, hs_web **out, hs_err *err);
/* Serves what is left (one last batch), then stops and frees. */
HS_API void hs_web_stop(hs_web *w);

/* The page's address ("http://127.0.0.1:8080/", with "?token=..." when
 * one is required), the token ("" if none) and the bound port. */
HS_API const char *hs_web_url(const hs_web *w);
HS_API const char *hs_web_token(const hs_web *w);
HS_API unsigned hs_web_port(const hs_web *w);

/* From the session's one drainer (never the RT thread): a trace row and
 * an engine cycle's timing. Never block; a full ring drops and counts. */
HS_API void hs_web_row(void *w, const hs_trace_row *row);
HS_API void hs_web_cycle(void *w, const hs_cycle_record *r);

typedef struct hs_web_counts {
	uint64_t rows;            /* rows the web thread took */
	uint64_t rows_dropped;    /* rows lost between the drainer and the web thread */
	uint64_t display_dropped; /* rows not shown: a browser's queue was full */
	uint64_t batches;         /* batches sent to browsers */
	uint64_t clients;         /* WebSocket clients so far */
	uint64_t requests;        /* HTTP requests */
	uint64_t refused_token;   /* no or wrong token where one is required (401) */
	uint64_t refused_host;    /* a Host or Origin that is not the server's (403) */
	uint64_t bad_requests;    /* malformed controls, unknown paths, oversized requests */
	uint64_t ws_messages_in;  /* WebSocket data frames from clients (the feed takes none) */
	uint64_t ws_closed;       /* WebSocket connections closed */
	uint64_t ws_refused;      /* feeds refused: every slot taken (503) */
	uint64_t ws_idle;         /* feeds ended for silence (--web-idle) */
	uint64_t controls;        /* controls accepted */
	uint64_t stream_sent;     /* UDP datagrams sent */
	uint64_t stream_failed;   /* ... that could not be sent */
} hs_web_counts;
HS_API void hs_web_get_counts(const hs_web *w, hs_web_counts *out);
/* The same as a JSON object (no newline). */
HS_API void hs_web_counts_json(const hs_web *w, FILE *f);

#ifdef __cplusplus
}
#endif
#endif
