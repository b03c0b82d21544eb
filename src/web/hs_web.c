/* The live view's server: civetweb for HTTP and WebSocket, one web thread
 * for the batches, one sender thread per browser (see hilsim/web.h). */
#include <civetweb.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>

#include "../util/hs_format.h"
#include "../util/hs_parse.h"
#include "hilsim/web.h"
#include "hs_web_assets.h"
#include "hs_web_feed.h"

#define MAX_CLIENTS  16
#define CLIENT_QUEUE 32         /* batches waiting for one browser, at most */
#define MAX_BODY     4096       /* a control's body, at most */
#define MAX_WS_IN    4096       /* a message from a browser, at most (the feed needs none) */
#define HISTORY_S    60.0       /* a new browser gets this much of the kept rows */
#define BATCH_ROWS   (1u << 15) /* rows in one batch, at most */

typedef struct msg {
	char *buf;
	size_t len;
	uint64_t rows;
} msg;

typedef struct client {
	struct hs_web *w;
	struct mg_connection *conn;
	bool used, ready, closing;
	atomic_bool dead; /* a write failed, or the connection goes: drop what waits */
	pthread_t th;
	bool th_started;
	pthread_mutex_t m;
	pthread_cond_t cv;
	msg q[CLIENT_QUEUE];
	unsigned head, n;
} client;

struct hs_web {
	hs_web_cfg cfg;
	char *info, *setpoint;
	struct mg_context *mg;
	hs_feed feed;
	pthread_t th;
	bool th_started;
	_Atomic bool stop;
	pthread_mutex_t clients_lock;
	client cl[MAX_CLIENTS];
	pthread_mutex_t ctl_lock; /* hs_live's one controlling thread, and recording */
	bool recording;
	char url[160], token[33];
	unsigned port;
	bool loopback;
	_Atomic uint64_t display_dropped, batches, clients, requests, refused_token, refused_host,
	    bad_requests, ws_in, ws_closed, controls;
};

void hs_web_cfg_defaults(hs_web_cfg *c)
{
	*c = (hs_web_cfg){
	    .stream_hz = 50.0, .push_hz = 25.0, .keep_rows = 1u << 20, .n_axes = 1, .dt_s = 1e-3};
}

static void bump(_Atomic uint64_t *c)
{
	atomic_fetch_add_explicit(c, 1, memory_order_relaxed);
}

/* ---- the browsers' senders ---- */

static void *sender(void *arg)
{
	client *c = arg;
	hs_web *w = c->w;
	pthread_setname_np(pthread_self(), "hs-web-tx"); /* for top and bench/web.sh */
	/* the history first, in parts; the live batches queue meanwhile (the
	 * page drops rows it has by their running number r0) */
	double newest = 0.0;
	pthread_mutex_lock(&w->feed.lock);
	if (w->feed.n_hist)
		newest = w->feed.hist[(w->feed.n_hist - 1) % w->feed.keep].t_s;
	pthread_mutex_unlock(&w->feed.lock);
	uint64_t cursor = 0;
	for (;;) {
		char *buf = NULL;
		size_t len = 0;
		FILE *j = open_memstream(&buf, &len);
		if (!j)
			break;
		fputs("{\"type\":\"history\",", j);
		size_t n = hs_feed_history(&w->feed, newest - HISTORY_S, &cursor, 4096, j);
		fputs("}", j);
		fclose(j);
		int ok = mg_websocket_write(c->conn, MG_WEBSOCKET_OPCODE_TEXT, buf, len);
		free(buf);
		if (ok <= 0) {
			atomic_store(&c->dead, true);
			break;
		}
		if (n < 4096)
			break;
	}
	pthread_mutex_lock(&c->m);
	for (;;) {
		while (!c->n && !c->closing)
			pthread_cond_wait(&c->cv, &c->m);
		if (!c->n)
			break;
		msg m = c->q[c->head];
		c->head = (c->head + 1) % CLIENT_QUEUE;
		c->n--;
		pthread_mutex_unlock(&c->m);
		if (!atomic_load(&c->dead) &&
		    mg_websocket_write(c->conn, MG_WEBSOCKET_OPCODE_TEXT, m.buf, m.len) <= 0)
			atomic_store(&c->dead, true); /* the rest is dropped: counted below */
		if (atomic_load(&c->dead))
			atomic_fetch_add(&w->display_dropped, m.rows);
		free(m.buf);
		pthread_mutex_lock(&c->m);
		pthread_cond_broadcast(&c->cv); /* for hs_web_stop's wait */
	}
	pthread_mutex_unlock(&c->m);
	return NULL;
}

/* One batch to every browser: a copy into each queue; a full queue drops
 * it (the rows counted as not shown). */
static void broadcast(hs_web *w, const char *buf, size_t len, uint64_t rows)
{
	pthread_mutex_lock(&w->clients_lock);
	for (int k = 0; k < MAX_CLIENTS; k++) {
		client *c = &w->cl[k];
		if (!c->used || !c->ready)
			continue;
		pthread_mutex_lock(&c->m);
		char *copy = c->n < CLIENT_QUEUE && !atomic_load(&c->dead) ? malloc(len) : NULL;
		if (copy) {
			memcpy(copy, buf, len);
			c->q[(c->head + c->n) % CLIENT_QUEUE] = (msg){copy, len, rows};
			c->n++;
			pthread_cond_signal(&c->cv);
		} else {
			atomic_fetch_add(&w->display_dropped, rows);
		}
		pthread_mutex_unlock(&c->m);
	}
	pthread_mutex_unlock(&w->clients_lock);
}

/* ---- the web thread ---- */

static void live_json(hs_web *w, FILE *j)
{
	if (!w->cfg.live) {
		fputs("null", j);
		return;
	}
	hs_live_view v;
	pthread_mutex_lock(&w->ctl_lock);
	hs_live_get_view(w->cfg.live, &v);
	bool rec = w->recording;
	pthread_mutex_unlock(&w->ctl_lock);
	fputs("{\"load_Nm\":[", j);
	for (unsigned a = 0; a < w->cfg.n_axes; a++) {
		if (a)
			fputc(',', j);
		hs_json_num(j, v.load_Nm[a]);
	}
	fputs("],\"vbat_V\":", j);
	hs_json_num(j, v.vbat_V);
	fprintf(j, ",\"recording\":%s,\"faults\":[", rec ? "true" : "false");
	for (int k = 0; k < v.n_faults; k++) {
		fprintf(j, "%s{\"name\":", k ? "," : "");
		hs_json_str(j, v.fault[k].name);
		fputs(",\"kind\":", j);
		hs_json_str(j, v.fault[k].kind);
		fprintf(j, ",\"axis\":%u,\"on\":%s,\"bit\":%d}", v.fault[k].axis,
			v.fault[k].on ? "true" : "false", v.fault[k].bit);
	}
	fputs("]}", j);
}

static void tick(hs_web *w)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *j = open_memstream(&buf, &len);
	if (!j)
		return;
	fputs("{\"type\":\"batch\",", j);
	size_t rows = hs_feed_take(&w->feed, j, BATCH_ROWS);
	fputs(",\"counters\":{\"session\":", j);
	w->cfg.counters_json(w->cfg.ctx, j);
	fputs(",\"web\":", j);
	hs_web_counts_json(w, j);
	fputs("},\"live\":", j);
	live_json(w, j);
	fputs("}", j);
	fclose(j);
	broadcast(w, buf, len, rows);
	bump(&w->batches);
	free(buf);
}

static void *web_thread(void *arg)
{
	hs_web *w = arg;
	pthread_setname_np(pthread_self(), "hs-web");
	double period = 1.0 / w->cfg.push_hz;
	struct timespec nap = {(time_t)period, (long)(fmod(period, 1.0) * 1e9)};
	while (!atomic_load(&w->stop)) {
		nanosleep(&nap, NULL);
		tick(w);
	}
	while (hs_ring_used(&w->feed.rows) || hs_ring_used(&w->feed.cycles))
		tick(w); /* what is left */
	tick(w);         /* and the final counters */
	return NULL;
}

void hs_web_row(void *ctx, const hs_trace_row *row)
{
	hs_web *w = ctx;
	hs_ring_push(&w->feed.rows, row);
}

void hs_web_cycle(void *ctx, const hs_cycle_record *r)
{
	hs_web *w = ctx;
	hs_ring_push(&w->feed.cycles, r);
}

/* ---- who may ask ---- */

static bool same(const char *a, const char *b)
{
	/* constant time in the token's length */
	size_t na = strlen(a), nb = strlen(b);
	unsigned char d = na != nb;
	for (size_t k = 0; k < nb; k++)
		d |= (unsigned char)(a[k < na ? k : 0] ^ b[k]);
	return d == 0;
}

/* The token from the query (token=), the X-Hilsim-Token header or the
 * cookie the page set. */
static bool has_token(hs_web *w, struct mg_connection *c)
{
	const struct mg_request_info *ri = mg_get_request_info(c);
	char t[80];
	const char *h = mg_get_header(c, "X-Hilsim-Token");
	if (h && same(h, w->token))
		return true;
	if (ri->query_string &&
	    mg_get_var(ri->query_string, strlen(ri->query_string), "token", t, sizeof t) > 0 &&
	    same(t, w->token))
		return true;
	const char *ck = mg_get_header(c, "Cookie");
	return ck && mg_get_cookie(ck, "hs_token", t, sizeof t) > 0 && same(t, w->token);
}

static bool host_ok(hs_web *w, const char *host)
{
	if (!w->loopback)
		return true;
	if (!host)
		return false;
	char want[64];
	const char *names[] = {"127.0.0.1", "localhost", "[::1]"};
	for (int k = 0; k < 3; k++) {
		snprintf(want, sizeof want, "%s:%u", names[k], w->port);
		if (!strcmp(host, want))
			return true;
	}
	return false;
}

/* One whole response through civetweb's header API, so that it keeps or
 * closes the connection as HTTP/1.1 says. extra: header lines or NULL. */
static void reply(struct mg_connection *c, int code, const char *type, const char *body, size_t len,
		  const char *extra)
{
	char n[24];
	snprintf(n, sizeof n, "%zu", len);
	mg_response_header_start(c, code);
	mg_response_header_add(c, "Content-Type", type, -1);
	mg_response_header_add(c, "Content-Length", n, -1);
	mg_response_header_add(c, "Cache-Control", "no-store", -1);
	mg_response_header_add(c, "X-Content-Type-Options", "nosniff", -1);
	if (extra)
		mg_response_header_add_lines(c, extra);
	mg_response_header_send(c);
	mg_write(c, body, len);
}

static int refuse(hs_web *w, struct mg_connection *c, int code, const char *text)
{
	bump(code == 401 ? &w->refused_token : code == 403 ? &w->refused_host : &w->bad_requests);
	reply(c, code, "text/plain", text, strlen(text), NULL);
	return code;
}

/* 0 if c may go on; else the refusal was sent. with_origin: a control or
 * the feed, which a browser must ask for from the page's own origin. */
static int admit(hs_web *w, struct mg_connection *c, bool with_origin)
{
	const char *host = mg_get_header(c, "Host");
	if (!host_ok(w, host))
		return refuse(w, c, 403, "hilsim: not this server's host name\n");
	if (w->token[0] && !has_token(w, c))
		return refuse(w, c, 401,
			      "hilsim: this server needs its token (printed at start)\n");
	const char *origin = mg_get_header(c, "Origin");
	char want[200];
	snprintf(want, sizeof want, "http://%s", host ? host : "");
	if (with_origin && origin && strcmp(origin, want))
		return refuse(w, c, 403, "hilsim: a control from another origin\n");
	return 0;
}

/* ---- the pages and the API ---- */

static void info_json(hs_web *w, FILE *j)
{
	fprintf(j, "{\"info\":%s,\"axes\":%u,\"dt_s\":", w->info, w->cfg.n_axes);
	hs_json_num(j, w->cfg.dt_s);
	fputs(",\"setpoint\":", j);
	if (w->setpoint)
		hs_json_str(j, w->setpoint);
	else
		fputs("null", j);
	fprintf(j, ",\"controls\":%s,\"recording_control\":%s,\"keep_rows\":%zu,\"fault_kinds\":[",
		w->cfg.live ? "true" : "false", w->cfg.set_recording ? "true" : "false",
		w->cfg.keep_rows);
	for (int k = 0; k < HS_F_COUNT; k++) {
		if (k)
			fputc(',', j);
		hs_json_str(j, hs_fault_kind_name((hs_fault_kind)k));
	}
	fputs("]}", j);
}

static int send_json(struct mg_connection *c, hs_web *w, void (*fn)(hs_web *, FILE *))
{
	char *buf = NULL;
	size_t len = 0;
	FILE *j = open_memstream(&buf, &len);
	if (!j)
		return 500;
	fn(w, j);
	fclose(j);
	reply(c, 200, "application/json", buf, len, NULL);
	free(buf);
	return 200;
}

static void counters_all(hs_web *w, FILE *j)
{
	fputs("{\"session\":", j);
	w->cfg.counters_json(w->cfg.ctx, j);
	fputs(",\"web\":", j);
	hs_web_counts_json(w, j);
	fputs(",\"live\":", j);
	live_json(w, j);
	fputs("}", j);
}

static int send_csv(struct mg_connection *c, hs_web *w)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	if (!f)
		return 500;
	uint64_t first = hs_feed_csv(&w->feed, f);
	fclose(f);
	char extra[160];
	snprintf(extra, sizeof extra,
		 "Content-Disposition: attachment; filename=\"hilsim-trace.csv\"\r\n"
		 "X-Hilsim-First-Row: %" PRIu64 "\r\n",
		 first);
	reply(c, 200, "text/csv", buf, len, extra);
	free(buf);
	return 200;
}

static int control_error(hs_web *w, struct mg_connection *c, const char *text)
{
	bump(&w->bad_requests);
	char *buf = NULL;
	size_t len = 0;
	FILE *j = open_memstream(&buf, &len);
	if (!j)
		return 500;
	fputs("{\"ok\":false,\"error\":", j);
	hs_json_str(j, text);
	fputs("}", j);
	fclose(j);
	reply(c, 400, "application/json", buf, len, NULL);
	free(buf);
	return 400;
}

/* POST /api/NAME with a form body (application/x-www-form-urlencoded). */
static int control(hs_web *w, struct mg_connection *c, const char *what)
{
	const struct mg_request_info *ri = mg_get_request_info(c);
	char body[MAX_BODY + 1], v[4][256];
	if (strcmp(ri->request_method, "POST"))
		return refuse(w, c, 405, "hilsim: controls are POST\n");
	if (ri->content_length > MAX_BODY)
		return refuse(w, c, 413, "hilsim: a control's body is at most 4096 bytes\n");
	int n = 0, got;
	while (n < MAX_BODY && (got = mg_read(c, body + n, (size_t)(MAX_BODY - n))) > 0)
		n += got;
	body[n] = '\0';
	/* a body cut short (the client stopped, the read timed out) is not
	 * half a control: refused, never applied */
	if (ri->content_length >= 0 && n != ri->content_length)
		return control_error(w, c, "the body ended short of its Content-Length");
	const char *keys[5] = {"name", "type", "axis", "value", "params"};
	char params[1024] = "";
	for (int k = 0; k < 5; k++) {
		char *dst = k < 4 ? v[k] : params;
		size_t cap = k < 4 ? sizeof v[k] : sizeof params;
		int len = mg_get_var(body, (size_t)n, keys[k], dst, cap);
		if (len < 0) {
			dst[0] = '\0';
		} else if ((size_t)len != strlen(dst)) { /* a %00 inside: "48%00junk" */
			char why[64];
			snprintf(why, sizeof why, "%s: holds a NUL byte (%%00)", keys[k]);
			return control_error(w, c, why);
		}
	}
	if (!w->cfg.live && strcmp(what, "recording"))
		return control_error(w, c, "this session has no live controls");
	hs_err err = {0};
	hs_status st = HS_OK;
	unsigned long axis = 0;
	double value = NAN;
	if (v[2][0] && hs_parse_uint(v[2], HS_PROTO_MAX_AXES - 1, &axis))
		return control_error(w, c, "axis: not a whole number 0..15");
	if (v[3][0] && hs_parse_double(v[3], &value))
		return control_error(w, c, "value: not a number");
	pthread_mutex_lock(&w->ctl_lock);
	if (!strcmp(what, "fault_on")) {
		const char *pairs[17];
		char axis_kv[32], *save = NULL;
		int np = 0;
		if (v[2][0]) {
			snprintf(axis_kv, sizeof axis_kv, "axis=%lu", axis);
			pairs[np++] = axis_kv;
		}
		for (char *t = strtok_r(params, " ,;", &save); t && np < 17;
		     t = strtok_r(NULL, " ,;", &save))
			pairs[np++] = t;
		st = hs_live_fault_on(w->cfg.live, v[0], v[1], pairs, np, &err);
	} else if (!strcmp(what, "fault_off")) {
		st = hs_live_fault_off(w->cfg.live, v[0], &err);
	} else if (!strcmp(what, "load")) {
		st = hs_live_set_load(w->cfg.live, (unsigned)axis, value, &err);
	} else if (!strcmp(what, "vbat")) {
		st = hs_live_set_vbat(w->cfg.live, value, &err);
	} else if (!strcmp(what, "recording") && w->cfg.set_recording) {
		w->recording = !strcmp(v[3], "1") || !strcmp(v[3], "on");
		w->cfg.set_recording(w->cfg.ctx, w->recording);
	} else {
		st = hs_fail(&err, HS_ERR_INVALID, "no control '%s'", what);
	}
	pthread_mutex_unlock(&w->ctl_lock);
	if (st)
		return control_error(w, c, err.msg);
	bump(&w->controls);
	reply(c, 200, "application/json", "{\"ok\":true}", 11, NULL);
	return 200;
}

static int handler(struct mg_connection *c, void *cbdata)
{
	hs_web *w = cbdata;
	const struct mg_request_info *ri = mg_get_request_info(c);
	const char *uri = ri->local_uri ? ri->local_uri : "";
	bump(&w->requests);
	bool is_api = !strncmp(uri, "/api/", 5);
	int rc = admit(w, c, is_api && strcmp(ri->request_method, "GET"));
	if (rc)
		return rc;
	/* no cross-origin use: a preflight gets no Access-Control-Allow-Origin */
	if (!strcmp(ri->request_method, "OPTIONS"))
		return refuse(w, c, 405, "hilsim: no cross-origin requests\n");
	if (!strcmp(uri, "/") || !strcmp(uri, "/index.html")) {
		char cookie[128] = "";
		if (w->token[0])
			snprintf(cookie, sizeof cookie,
				 "Set-Cookie: hs_token=%s; Path=/; HttpOnly; SameSite=Strict\r\n",
				 w->token);
		reply(c, 200, "text/html; charset=utf-8", hs_web_asset_index,
		      hs_web_asset_index_len(), cookie);
	} else if (!strcmp(uri, "/app.js")) {
		reply(c, 200, "text/javascript", hs_web_asset_app, hs_web_asset_app_len(), NULL);
	} else if (!strcmp(uri, "/uplot.js")) {
		reply(c, 200, "text/javascript", hs_web_asset_uplot, hs_web_asset_uplot_len(),
		      NULL);
	} else if (!strcmp(uri, "/uplot.css")) {
		reply(c, 200, "text/css", hs_web_asset_uplot_css, hs_web_asset_uplot_css_len(),
		      NULL);
	} else if (!strcmp(uri, "/api/info")) {
		return send_json(c, w, info_json);
	} else if (!strcmp(uri, "/api/counters")) {
		return send_json(c, w, counters_all);
	} else if (!strcmp(uri, "/trace.csv")) {
		return send_csv(c, w);
	} else if (is_api) {
		return control(w, c, uri + 5);
	} else {
		return refuse(w, c, 404, "hilsim: no such page\n");
	}
	return 200;
}

/* ---- the feed's WebSocket ---- */

static int ws_connect(const struct mg_connection *cc, void *cbdata)
{
	hs_web *w = cbdata;
	struct mg_connection *c = (struct mg_connection *)cc;
	bump(&w->requests);
	if (admit(w, c, true))
		return 1;
	pthread_mutex_lock(&w->clients_lock);
	client *free_slot = NULL;
	for (int k = 0; k < MAX_CLIENTS && !free_slot; k++)
		if (!w->cl[k].used)
			free_slot = &w->cl[k];
	if (free_slot) {
		client *cl = free_slot;
		cl->used = true;
		cl->ready = cl->closing = false;
		atomic_store(&cl->dead, false);
		cl->conn = c;
		cl->head = cl->n = 0;
		cl->w = w;
		mg_set_user_connection_data(c, cl);
	}
	pthread_mutex_unlock(&w->clients_lock);
	if (!free_slot) {
		bump(&w->bad_requests);
		return 1;
	}
	bump(&w->clients);
	return 0;
}

static void ws_ready(struct mg_connection *c, void *cbdata)
{
	hs_web *w = cbdata;
	client *cl = mg_get_user_connection_data(c);
	pthread_mutex_lock(&w->clients_lock);
	cl->th_started = pthread_create(&cl->th, NULL, sender, cl) == 0;
	cl->ready = cl->th_started;
	pthread_mutex_unlock(&w->clients_lock);
}

/* Ends the connection with a close frame of RFC 6455 code (1002: a
 * protocol error, 1009: too big) and returns 0 for civetweb to close it. */
static int ws_refuse(hs_web *w, struct mg_connection *c, unsigned code)
{
	char body[2] = {(char)(code >> 8), (char)(code & 0xff)};
	mg_websocket_write(c, MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, body, sizeof body);
	bump(&w->bad_requests);
	return 0;
}

static int ws_data(struct mg_connection *c, int bits, char *data, size_t len, void *cbdata)
{
	hs_web *w = cbdata;
	int op = bits & 0xf;
	/* RFC 6455 5.2: no extension is agreed, so the RSV bits must be 0;
	 * opcodes 3-7 and 11-15 are reserved */
	if ((bits & 0x70) || (op >= 3 && op <= 7) || op >= 11)
		return ws_refuse(w, c, 1002);
	if (op == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE)
		return 0;
	if (op == MG_WEBSOCKET_OPCODE_PING) /* 5.5.3: a PONG with the PING's data (<= 125 B) */
		return mg_websocket_write(c, MG_WEBSOCKET_OPCODE_PONG, data, len) >= 0;
	if (op == MG_WEBSOCKET_OPCODE_PONG)
		return 1;
	bump(&w->ws_in); /* the feed takes nothing from the browser */
	return len > MAX_WS_IN ? ws_refuse(w, c, 1009) : 1;
}

static void ws_close(const struct mg_connection *cc, void *cbdata)
{
	hs_web *w = cbdata;
	client *cl = mg_get_user_connection_data(cc);
	if (!cl)
		return;
	pthread_mutex_lock(&cl->m);
	cl->closing = true;
	atomic_store(&cl->dead, true); /* the connection goes: what waits is dropped */
	pthread_cond_broadcast(&cl->cv);
	pthread_mutex_unlock(&cl->m);
	if (cl->th_started)
		pthread_join(cl->th, NULL);
	pthread_mutex_lock(&w->clients_lock);
	for (; cl->n; cl->n--, cl->head = (cl->head + 1) % CLIENT_QUEUE)
		free(cl->q[cl->head].buf);
	cl->used = cl->ready = cl->th_started = false;
	pthread_mutex_unlock(&w->clients_lock);
	bump(&w->ws_closed);
}

static int http_error(struct mg_connection *c, int status, const char *text)
{
	(void)text;
	hs_web *w = mg_get_user_data(mg_get_context(c));
	if (status >= 400)
		bump(&w->bad_requests); /* civetweb's own: oversized, malformed */
	return 1;
}

static int quiet_log(const struct mg_connection *c, const char *m)
{
	(void)c;
	(void)m;
	return 1; /* not on the session's terminal; the counters say it */
}

/* ---- start and stop ---- */

static hs_status split_listen(const char *spec, char *addr, size_t n, unsigned *port, hs_err *err)
{
	const char *colon = strrchr(spec, ':');
	unsigned long p;
	const char *ps = colon ? colon + 1 : spec;
	if (hs_parse_uint(ps, 65535, &p) || (colon && (size_t)(colon - spec) >= n))
		return hs_fail(err, HS_ERR_INVALID,
			       "--web %s: expected [ADDR:]PORT (an IPv4 address, port 0..65535)",
			       spec);
	snprintf(addr, n, "%.*s", colon ? (int)(colon - spec) : 0, spec);
	if (!addr[0])
		snprintf(addr, n, "127.0.0.1");
	*port = (unsigned)p;
	return HS_OK;
}

hs_status hs_web_start(const hs_web_cfg *cfg, hs_web **out, hs_err *err)
{
	if (!cfg->counters_json || cfg->n_axes < 1 || cfg->n_axes > HS_PROTO_MAX_AXES ||
	    !(cfg->push_hz >= 1.0 && cfg->push_hz <= 100.0) || cfg->keep_rows < 1024)
		return hs_fail(err, HS_ERR_INVALID,
			       "web: counters, 1..16 axes, 1..100 batches a second and at least "
			       "1024 kept rows are needed");
	hs_web *w = calloc(1, sizeof *w);
	if (!w)
		return hs_fail(err, HS_ERR_NOMEM, "web: out of memory");
	w->cfg = *cfg;
	w->recording = cfg->set_recording != NULL; /* a session records from its start */
	w->info = strdup(cfg->info_json ? cfg->info_json : "{}");
	w->setpoint = cfg->setpoint ? strdup(cfg->setpoint) : NULL;
	pthread_mutex_init(&w->clients_lock, NULL);
	pthread_mutex_init(&w->ctl_lock, NULL);
	for (int k = 0; k < MAX_CLIENTS; k++) {
		pthread_mutex_init(&w->cl[k].m, NULL);
		pthread_cond_init(&w->cl[k].cv, NULL);
	}
	hs_status st = hs_feed_init(&w->feed, cfg->n_axes,
				    (cfg->thermal ? HS_TRACE_COL_THERMAL : 0u) |
					(cfg->sampled ? HS_TRACE_COL_SAMPLED : 0u),
				    cfg->keep_rows, cfg->stream, cfg->stream_hz, err);
	char addr[64] = "";
	unsigned port = 0;
	if (!st && cfg->listen)
		st = split_listen(cfg->listen, addr, sizeof addr, &port, err);
	if (!st && cfg->listen) {
		w->loopback = !strncmp(addr, "127.", 4);
		if (!w->loopback) {
			unsigned char r[16];
			if (getrandom(r, sizeof r, 0) != (ssize_t)sizeof r)
				st = hs_fail(err, HS_ERR_IO, "--web: no random token: %s",
					     strerror(errno));
			for (int k = 0; k < 16; k++)
				snprintf(w->token + 2 * k, 3, "%02x", r[k]);
		}
	}
	if (!st && cfg->listen) {
		char ports[96];
		snprintf(ports, sizeof ports, "%s:%u", addr, port);
		const char *opts[] = {"listening_ports", ports, "num_threads", "24",
				      "request_timeout_ms", "2000", "websocket_timeout_ms",
				      "3600000", "max_request_size", "16384",
				      /* civetweb answers CORS preflights itself with
				       * "Access-Control-Allow-Origin: *" unless this is empty */
				      "access_control_allow_origin", "",
				      /* every answer closes its connection: a browser
				       * never sends a control on one the server has
				       * just timed out (a POST is not retried) */
				      "enable_keep_alive", "no", NULL};
		struct mg_callbacks cb = {.http_error = http_error, .log_message = quiet_log};
		mg_init_library(0);
		w->mg = mg_start(&cb, w, opts);
		if (!w->mg)
			st = hs_fail(err, HS_ERR_IO,
				     "--web %s: cannot listen on %s (in use, or not an address of "
				     "this machine?)",
				     cfg->listen, ports);
	}
	if (!st && w->mg) {
		struct mg_server_port sp[4];
		int n = mg_get_server_ports(w->mg, 4, sp);
		w->port = n > 0 ? (unsigned)sp[0].port : port;
		mg_set_request_handler(w->mg, "/", handler, w);
		mg_set_websocket_handler(w->mg, "/ws", ws_connect, ws_ready, ws_data, ws_close, w);
		snprintf(w->url, sizeof w->url, "http://%s:%u/%s%s", addr, w->port,
			 w->token[0] ? "?token=" : "", w->token);
	}
	if (!st) {
		w->th_started = pthread_create(&w->th, NULL, web_thread, w) == 0;
		if (!w->th_started)
			st = hs_fail(err, HS_ERR_NOMEM, "web: cannot start its thread");
	}
	if (st) {
		hs_web_stop(w);
		return st;
	}
	*out = w;
	return HS_OK;
}

void hs_web_stop(hs_web *w)
{
	if (!w)
		return;
	atomic_store(&w->stop, true);
	if (w->th_started)
		pthread_join(w->th, NULL);
	/* let the browsers have the last batches (2 s at most), then close */
	struct timespec until;
	clock_gettime(CLOCK_REALTIME, &until);
	until.tv_sec += 2;
	for (int k = 0; k < MAX_CLIENTS; k++) {
		client *c = &w->cl[k];
		pthread_mutex_lock(&c->m);
		while (c->used && c->n && !atomic_load(&c->dead) &&
		       pthread_cond_timedwait(&c->cv, &c->m, &until) == 0)
			;
		pthread_mutex_unlock(&c->m);
	}
	if (w->mg)
		mg_stop(w->mg);
	hs_feed_deinit(&w->feed);
	for (int k = 0; k < MAX_CLIENTS; k++) {
		pthread_mutex_destroy(&w->cl[k].m);
		pthread_cond_destroy(&w->cl[k].cv);
	}
	pthread_mutex_destroy(&w->clients_lock);
	pthread_mutex_destroy(&w->ctl_lock);
	free(w->info);
	free(w->setpoint);
	free(w);
}

const char *hs_web_url(const hs_web *w)
{
	return w->url;
}

const char *hs_web_token(const hs_web *w)
{
	return w->token;
}

unsigned hs_web_port(const hs_web *w)
{
	return w->port;
}

void hs_web_get_counts(const hs_web *w, hs_web_counts *o)
{
	hs_web *m = (hs_web *)w;
	pthread_mutex_lock(&m->feed.lock);
	uint64_t rows = m->feed.n_hist;
	pthread_mutex_unlock(&m->feed.lock);
	*o = (hs_web_counts){
	    .rows = rows,
	    .rows_dropped = hs_ring_dropped(&m->feed.rows),
	    .display_dropped = atomic_load(&m->display_dropped),
	    .batches = atomic_load(&m->batches),
	    .clients = atomic_load(&m->clients),
	    .requests = atomic_load(&m->requests),
	    .refused_token = atomic_load(&m->refused_token),
	    .refused_host = atomic_load(&m->refused_host),
	    .bad_requests = atomic_load(&m->bad_requests),
	    .ws_messages_in = atomic_load(&m->ws_in),
	    .ws_closed = atomic_load(&m->ws_closed),
	    .controls = atomic_load(&m->controls),
	    .stream_sent = atomic_load(&m->feed.sent),
	    .stream_failed = atomic_load(&m->feed.send_failed),
	};
}

void hs_web_counts_json(const hs_web *w, FILE *j)
{
	hs_web_counts c;
	hs_web_get_counts(w, &c);
	fprintf(j,
		"{\"rows\":%" PRIu64 ",\"rows_dropped\":%" PRIu64 ",\"display_dropped\":%" PRIu64
		",\"batches\":%" PRIu64 ",\"clients\":%" PRIu64 ",\"requests\":%" PRIu64
		",\"refused_token\":%" PRIu64 ",\"refused_host\":%" PRIu64
		",\"bad_requests\":%" PRIu64 ",\"ws_messages_in\":%" PRIu64
		",\"ws_closed\":%" PRIu64 ",\"controls\":%" PRIu64 ",\"stream_sent\":%" PRIu64
		",\"stream_failed\":%" PRIu64 "}",
		c.rows, c.rows_dropped, c.display_dropped, c.batches, c.clients, c.requests,
		c.refused_token, c.refused_host, c.bad_requests, c.ws_messages_in, c.ws_closed,
		c.controls, c.stream_sent, c.stream_failed);
}
