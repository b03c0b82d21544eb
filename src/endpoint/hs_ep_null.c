/* Endpoint kind "null": an ECU that never commands. Replies are counted
 * and go nowhere; the watchdog never arms (no first command). For a
 * plant that runs open loop on a bench, and for the tests. */
#include <inttypes.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>

#include "hs_endpoint_kinds.h"

typedef struct null_ep {
	_Atomic uint64_t replies;
} null_ep;

static bool null_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)ctx, (void)cycle, (void)frames_left, (void)out;
	return false;
}

/* Not RT (the lockstep driver's): nothing ever comes. */
static bool null_wait(void *ctx, int timeout_ms)
{
	(void)ctx;
	struct timespec t = {timeout_ms / 1000, (long)(timeout_ms % 1000) * 1000000L};
	nanosleep(&t, NULL);
	return false;
}

static bool null_send(void *ctx, const hs_hil_reply *r)
{
	(void)r;
	null_ep *n = ctx;
	atomic_fetch_add_explicit(&n->replies, 1, memory_order_relaxed);
	return true;
}

static void null_counts(const void *ctx, hs_endpoint_counts *out)
{
	out->replies = atomic_load_explicit(&((null_ep *)ctx)->replies, memory_order_relaxed);
}

static void null_json(const void *ctx, FILE *f, bool final)
{
	(void) final;
	fprintf(f, ",\n  \"commands\": 0,\n  \"replies\": %" PRIu64,
		atomic_load(&((null_ep *)ctx)->replies));
}

static void null_close(void *ctx)
{
	free(ctx);
}

static const hs_endpoint_ops null_ops = {
    .kind = "null",
    .next = null_next,
    .wait = null_wait,
    .send = null_send,
    .counts = null_counts,
    .counters_json = null_json,
    .close = null_close,
};

static hs_status null_open(const char *spec, const hs_endpoint_opts *o, hs_endpoint **out,
			   hs_err *err)
{
	if (o->lockstep)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: no ECU, so no command: a lockstep session would never make a "
			       "step (run it free-run)",
			       spec);
	null_ep *n = calloc(1, sizeof *n);
	if (!n)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	hs_status st = hs_endpoint_new(&null_ops, n, out, err);
	if (st)
		free(n);
	return st;
}

const hs_ep_kind hs_ep_null_kind = {.prefix = "null", .open = null_open, .usage = "null"};
