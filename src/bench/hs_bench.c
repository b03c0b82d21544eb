/* The bench (see hilsim/bench.h): the cycle, its driver, the drain loop,
 * the trace outputs, the recorder and the host-timing judge. */
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../rt/hs_rt_setup.h"
#include "hilsim/bench.h"
#include "hilsim/link.h"

#define NAP_NS (5 * 1000 * 1000) /* the drain loop's pace: 5 ms */

struct hs_bench {
	hs_bench_cfg cfg;
	hs_hil *hil;
	_Atomic(hs_engine *) engine;
	bool locked;         /* hs_bench_await_command has locked memory */
	bool joined;         /* the engine's run over: joined and drained */
	hs_status engine_st; /* its join */
	hs_recorder *recorder;
	hs_trace_csv csv;
	atomic_bool csv_paused;
	hs_trace_row *rows; /* the drainer's */
	size_t n_rows, cap_rows;
	bool rows_oom;
	hs_trace_row last;
	bool have_last;
	/* lockstep's thread */
	atomic_bool lockstep_done;
	hs_status lockstep_st;
};

void hs_bench_cfg_defaults(hs_bench_cfg *c)
{
	memset(c, 0, sizeof *c);
	hs_hil_cfg_defaults(&c->hil);
	hs_engine_cfg_defaults(&c->engine);
	c->clock = HS_BENCH_OFFLINE;
}

/* ---- the trace outputs, on the drainer's thread ---- */

static void keep(hs_bench *b, const hs_trace_row *r)
{
	if (b->n_rows == b->cap_rows) {
		size_t cap = b->cap_rows ? 2 * b->cap_rows : 4096;
		hs_trace_row *p = realloc(b->rows, cap * sizeof *p);
		if (!p) {
			b->rows_oom = true;
			return;
		}
		b->rows = p;
		b->cap_rows = cap;
	}
	b->rows[b->n_rows++] = *r;
}

static void on_row(void *ctx, const hs_trace_row *r)
{
	hs_bench *b = ctx;
	if (b->cfg.trace_csv && !atomic_load_explicit(&b->csv_paused, memory_order_relaxed))
		hs_trace_csv_row(&b->csv, r);
	if (b->cfg.tap.fn)
		b->cfg.tap.fn(b->cfg.tap.ctx, r);
	if (b->cfg.keep_rows && !b->rows_oom)
		keep(b, r);
	b->last = *r;
	b->have_last = true;
}

/* ---- set-up ---- */

static hs_status prepare(hs_bench *b, const hs_bench_cfg *cfg, hs_hil_cfg *hc, hs_err *err)
{
	b->cfg = *cfg;
	atomic_init(&b->engine, NULL);
	atomic_init(&b->lockstep_done, false);
	atomic_init(&b->csv_paused, false);
	*hc = cfg->hil;
	hc->trace_sink = (hs_trace_sink){.fn = on_row, .ctx = b};
	if (cfg->trace_csv)
		hs_trace_csv_init(&b->csv, cfg->trace_csv, cfg->cols);
	if (!cfg->record)
		return HS_OK;
	hs_status st = hs_recorder_new(cfg->record, hc, &cfg->meta, &b->recorder, err);
	if (!st)
		hc->record = hs_recorder_sink(b->recorder);
	return st;
}

/* The bench on ep (on_ep), or on src and sink. */
static hs_status bench_new(const hs_bench_cfg *cfg, bool on_ep, hs_endpoint *ep,
			   const hs_cmd_source *src, const hs_reply_sink *sink, hs_bench **out,
			   hs_err *err)
{
	*out = NULL;
	hs_bench *b = calloc(1, sizeof *b);
	if (!b)
		return hs_fail(err, HS_ERR_NOMEM, "bench: out of memory");
	hs_hil_cfg hc;
	hs_status st = prepare(b, cfg, &hc, err);
	if (!st)
		st = on_ep ? hs_hil_new(&hc, ep, &b->hil, err)
			   : hs_hil_new_io(&hc, src, sink, &b->hil, err);
	if (st) {
		hs_bench_free(b);
		return st;
	}
	*out = b;
	return HS_OK;
}

hs_status hs_bench_new(const hs_bench_cfg *cfg, hs_endpoint *ep, hs_bench **out, hs_err *err)
{
	return bench_new(cfg, true, ep, NULL, NULL, out, err);
}

hs_status hs_bench_new_io(const hs_bench_cfg *cfg, const hs_cmd_source *src,
			  const hs_reply_sink *sink, hs_bench **out, hs_err *err)
{
	return bench_new(cfg, false, NULL, src, sink, out, err);
}

void hs_bench_free(hs_bench *b)
{
	if (!b)
		return;
	hs_bench_halt(b);
	hs_engine_free(atomic_load(&b->engine));
	hs_hil_free(b->hil);
	hs_recorder_free(b->recorder);
	free(b->rows);
	free(b);
}

/* ---- the drivers ---- */

static void nap(void)
{
	struct timespec ts = {0, NAP_NS};
	nanosleep(&ts, NULL);
}

static void tick(hs_bench *b)
{
	if (b->cfg.tick)
		b->cfg.tick(b->cfg.ctx, b);
}

hs_status hs_bench_start(hs_bench *b, hs_err *err)
{
	hs_engine *old = atomic_load(&b->engine);
	if (b->cfg.clock != HS_BENCH_REALTIME || (old && !b->joined))
		return HS_OK;
	/* a bench stopped before starts anew (the last run's counts go) */
	atomic_store(&b->engine, NULL);
	hs_engine_free(old);
	b->joined = false;
	hs_engine_ops ops = hs_hil_engine_ops(b->hil);
	hs_engine *e = NULL;
	hs_status st = hs_engine_new(&b->cfg.engine, &ops, &e, err);
	if (st)
		return st;
	atomic_store(&b->engine, e);
	st = hs_engine_start(e, err);
	b->joined = st != HS_OK; /* nothing to join */
	return st;
}

int hs_bench_await_command(hs_bench *b, int timeout_ms, double phase)
{
	if (!b->locked && b->cfg.engine.lock_memory) {
		char line[128];
		(void)hs_rt_lock_memory(line, sizeof line); /* the engine reports it */
		b->locked = true;
	}
	int64_t at = 0;
	int got = hs_hil_await_command(b->hil, timeout_ms, &at);
	if (got == 1)
		b->cfg.engine.align_ns = at + (int64_t)(phase * (double)b->cfg.engine.period_ns);
	return got;
}

size_t hs_bench_poll(hs_bench *b)
{
	hs_engine *e = atomic_load(&b->engine);
	if (e)
		hs_engine_drain(e, b->cfg.cycle, b->cfg.cycle_ctx);
	size_t n = hs_hil_trace_drain(b->hil);
	if (b->recorder)
		hs_recorder_drain(b->recorder);
	return n;
}

void hs_bench_halt(hs_bench *b)
{
	hs_engine *e = atomic_load(&b->engine);
	if (!e || b->joined)
		return;
	hs_engine_stop(e);
	b->engine_st = hs_engine_join(e);
	b->joined = true;
	hs_bench_poll(b);
}

static hs_status run_offline(hs_bench *b, uint64_t cycles)
{
	const uint64_t chunk = b->cfg.offline_chunk ? b->cfg.offline_chunk : 1024;
	uint64_t left = cycles;
	for (;;) {
		uint64_t n = cycles && left < chunk ? left : chunk;
		bool over = hs_hil_offline(b->hil, n);
		if (b->recorder)
			hs_recorder_drain(b->recorder);
		if (cycles)
			left -= n;
		if (over || (cycles && left == 0))
			return HS_OK;
		tick(b);
	}
}

static void *lockstep_main(void *arg)
{
	hs_bench *b = arg;
	b->lockstep_st = hs_hil_lockstep(b->hil, b->cfg.idle_exit_ms, b->cfg.start_timeout_ms);
	atomic_store(&b->lockstep_done, true);
	return NULL;
}

static hs_status run_lockstep(hs_bench *b, hs_err *err)
{
	pthread_t th;
	atomic_store(&b->lockstep_done, false);
	if (pthread_create(&th, NULL, lockstep_main, b) != 0)
		return hs_fail(err, HS_ERR_NOMEM, "bench: no thread for the lockstep cycle");
	while (!atomic_load(&b->lockstep_done)) {
		tick(b);
		nap();
	}
	pthread_join(th, NULL);
	if (b->recorder)
		hs_recorder_drain(b->recorder);
	if (b->lockstep_st == HS_ERR_TIMEOUT)
		return hs_fail(err, HS_ERR_TIMEOUT, "no command from the ECU within %d s",
			       b->cfg.start_timeout_ms / 1000);
	return b->lockstep_st;
}

static hs_status run_realtime(hs_bench *b, hs_err *err)
{
	hs_status st = hs_bench_start(b, err);
	if (st)
		return st;
	hs_engine *e = atomic_load(&b->engine);
	while (hs_engine_running(e)) {
		hs_bench_poll(b);
		tick(b);
		nap();
	}
	hs_bench_halt(b); /* stopped already: joined and drained */
	if (b->engine_st)
		return hs_fail(err, b->engine_st, "the engine stopped on an overrun (safe state)");
	return HS_OK;
}

hs_status hs_bench_run(hs_bench *b, uint64_t cycles, hs_err *err)
{
	switch (b->cfg.clock) {
	case HS_BENCH_LOCKSTEP: return run_lockstep(b, err);
	case HS_BENCH_REALTIME: return run_realtime(b, err);
	case HS_BENCH_OFFLINE:
	default: return run_offline(b, cycles);
	}
}

void hs_bench_stop(hs_bench *b)
{
	hs_hil_stop(b->hil);
	hs_engine *e = atomic_load(&b->engine);
	if (e)
		hs_engine_stop(e);
}

bool hs_bench_running(const hs_bench *b)
{
	hs_engine *e = atomic_load(&((hs_bench *)b)->engine);
	return e && hs_engine_running(e);
}

void hs_bench_finish(hs_bench *b)
{
	if (b->recorder)
		hs_recorder_finish(b->recorder, hs_hil_steps(b->hil));
}

/* ---- reading ---- */

hs_hil *hs_bench_hil(hs_bench *b)
{
	return b->hil;
}

hs_endpoint *hs_bench_endpoint(hs_bench *b)
{
	return hs_hil_endpoint(b->hil);
}

hs_engine *hs_bench_engine(hs_bench *b)
{
	return atomic_load(&b->engine);
}

const hs_bench_cfg *hs_bench_cfg_get(const hs_bench *b)
{
	return &b->cfg;
}

void hs_bench_pause_csv(hs_bench *b, bool paused)
{
	atomic_store_explicit(&b->csv_paused, paused, memory_order_relaxed);
}

const hs_trace_csv *hs_bench_csv(const hs_bench *b)
{
	return &b->csv;
}

const hs_trace_row *hs_bench_rows(const hs_bench *b, size_t *n)
{
	*n = b->n_rows;
	return b->rows;
}

bool hs_bench_rows_ok(const hs_bench *b)
{
	return !b->rows_oom;
}

const hs_trace_row *hs_bench_last_row(const hs_bench *b)
{
	return b->have_last ? &b->last : NULL;
}

hs_trace_row *hs_bench_take_rows(hs_bench *b, size_t *n)
{
	hs_trace_row *r = b->rows;
	*n = b->n_rows;
	b->rows = NULL;
	b->n_rows = b->cap_rows = 0;
	return r;
}

/* ---- the host-timing judge ---- */

static void add_why(char *why, size_t cap, uint64_t n, const char *one, const char *many)
{
	if (!n)
		return;
	size_t len = strlen(why);
	snprintf(why + len, cap - len, "%s%" PRIu64 " %s", len ? ", " : "", n, n == 1 ? one : many);
}

void hs_bench_host_timing(const hs_bench *b, hs_host_timing *out)
{
	memset(out, 0, sizeof *out);
	hs_hil_counts hc;
	hs_hil_counts_get(b->hil, &hc);
	out->slipped_steps = hc.slipped_steps;
	hs_engine *e = atomic_load(&((hs_bench *)b)->engine);
	out->virtual_time = b->cfg.clock != HS_BENCH_REALTIME;
	if (e) {
		hs_engine_counts c;
		hs_engine_counts_get(e, &c);
		out->cycles = c.cycles;
		out->overruns = c.overruns;
		out->missed = c.missed;
		out->wake_max_us = (double)c.max_wake_latency_ns / 1e3;
	}
	if (out->virtual_time) {
		/* an emulated peer's account (its step profile) is shown, not
		 * judged: in virtual time the host cannot have lost any */
		hs_endpoint *vep = hs_hil_endpoint(b->hil);
		if (vep)
			(void)hs_endpoint_peer_slipped(vep, out->peer, sizeof out->peer);
		out->kept = true;
		return;
	}
	add_why(out->why, sizeof out->why, out->overruns, "overrun", "overruns");
	add_why(out->why, sizeof out->why, out->missed, "missed cycle", "missed cycles");
	add_why(out->why, sizeof out->why, out->slipped_steps, "late step dropped",
		"late steps dropped");
	hs_endpoint *ep = hs_hil_endpoint(b->hil);
	const hs_endpoint_ops *eo = ep ? hs_endpoint_ops_get(ep) : NULL;
	const hs_link_arrivals *a =
	    b->cfg.peer_slip_s > 0 && eo && eo->arrivals ? eo->arrivals(hs_endpoint_ctx(ep)) : NULL;
	if (a && a->n > 1) {
		out->peer_gap_max_ms = (double)a->gaps.max_ns / 1e6;
		size_t len = strlen(out->why);
		if (out->peer_gap_max_ms > b->cfg.peer_slip_s * 1e3)
			snprintf(out->why + len, sizeof out->why - len,
				 "%sthe emulated ECU slipped: %.0f ms between two commands (over "
				 "%.0f ms)",
				 len ? ", " : "", out->peer_gap_max_ms, b->cfg.peer_slip_s * 1e3);
	}
	if (ep && hs_endpoint_peer_slipped(ep, out->peer, sizeof out->peer)) {
		out->peer_late = true;
		size_t len = strlen(out->why);
		snprintf(out->why + len, sizeof out->why - len, "%s%s", len ? "; " : "", out->peer);
	}
	out->kept = !out->why[0];
}
