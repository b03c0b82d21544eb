/* Endpoint kind "loopback", made by the caller (no spec names it): the
 * caller is the ECU, in memory. It pushes
 * commands (hs_endpoint_loopback_push) and takes the replies
 * (hs_endpoint_loopback_take); two single-producer single-consumer
 * queues of LOOP_SLOTS each, so the caller's thread and the cycle's may
 * differ. No session: no INFO, RESET or owner. */
#include <inttypes.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>

#include "hs_endpoint_kinds.h"

#define LOOP_SLOTS 64 /* a power of two */

typedef struct loop_ep {
	hs_hil_cmd cmd[LOOP_SLOTS];
	hs_hil_reply reply[LOOP_SLOTS];
	_Atomic uint64_t cmd_head, cmd_tail; /* head: the caller's; tail: the cycle's */
	_Atomic uint64_t rep_head, rep_tail; /* head: the cycle's; tail: the caller's */
	_Atomic uint64_t commands, replies, replies_dropped;
} loop_ep;

static bool loop_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)cycle;
	loop_ep *l = ctx;
	uint64_t t = atomic_load_explicit(&l->cmd_tail, memory_order_relaxed);
	if (*frames_left == 0 || t == atomic_load_explicit(&l->cmd_head, memory_order_acquire))
		return false;
	(*frames_left)--;
	*out = l->cmd[t % LOOP_SLOTS];
	atomic_store_explicit(&l->cmd_tail, t + 1, memory_order_release);
	atomic_fetch_add_explicit(&l->commands, 1, memory_order_relaxed);
	return true;
}

/* The lockstep driver's wait: not RT (it naps until a command is queued). */
static bool loop_wait(void *ctx, int timeout_ms)
{
	loop_ep *l = ctx;
	for (int64_t left_us = (int64_t)timeout_ms * 1000;; left_us -= 100) {
		if (atomic_load_explicit(&l->cmd_tail, memory_order_relaxed) !=
		    atomic_load_explicit(&l->cmd_head, memory_order_acquire))
			return true;
		if (left_us <= 0)
			return false;
		struct timespec nap = {0, 100 * 1000};
		nanosleep(&nap, NULL);
	}
}

static bool loop_send(void *ctx, const hs_hil_reply *r)
{
	loop_ep *l = ctx;
	uint64_t h = atomic_load_explicit(&l->rep_head, memory_order_relaxed);
	if (h - atomic_load_explicit(&l->rep_tail, memory_order_acquire) >= LOOP_SLOTS) {
		atomic_fetch_add_explicit(&l->replies_dropped, 1, memory_order_relaxed);
		return false;
	}
	l->reply[h % LOOP_SLOTS] = *r;
	atomic_store_explicit(&l->rep_head, h + 1, memory_order_release);
	atomic_fetch_add_explicit(&l->replies, 1, memory_order_relaxed);
	return true;
}

static void loop_counts(const void *ctx, hs_endpoint_counts *out)
{
	loop_ep *l = (loop_ep *)ctx;
	out->commands = atomic_load_explicit(&l->commands, memory_order_relaxed);
	out->replies = atomic_load_explicit(&l->replies, memory_order_relaxed);
}

static void loop_json(const void *ctx, FILE *f, bool final)
{
	(void) final;
	loop_ep *l = (loop_ep *)ctx;
	fprintf(f,
		",\n  \"commands\": %" PRIu64 ",\n  \"replies\": %" PRIu64
		",\n  \"replies_dropped\": %" PRIu64,
		atomic_load(&l->commands), atomic_load(&l->replies),
		atomic_load(&l->replies_dropped));
}

static void loop_close(void *ctx)
{
	free(ctx);
}

static const hs_endpoint_ops loop_ops = {
    .kind = "loopback",
    .next = loop_next,
    .wait = loop_wait,
    .send = loop_send,
    .counts = loop_counts,
    .counters_json = loop_json,
    .close = loop_close,
};

bool hs_endpoint_loopback_push(hs_endpoint *ep, const hs_hil_cmd *cmd)
{
	if (hs_endpoint_ops_get(ep) != &loop_ops)
		return false;
	loop_ep *l = hs_endpoint_ctx(ep);
	uint64_t h = atomic_load_explicit(&l->cmd_head, memory_order_relaxed);
	if (h - atomic_load_explicit(&l->cmd_tail, memory_order_acquire) >= LOOP_SLOTS)
		return false;
	l->cmd[h % LOOP_SLOTS] = *cmd;
	atomic_store_explicit(&l->cmd_head, h + 1, memory_order_release);
	return true;
}

bool hs_endpoint_loopback_take(hs_endpoint *ep, hs_hil_reply *out)
{
	if (hs_endpoint_ops_get(ep) != &loop_ops)
		return false;
	loop_ep *l = hs_endpoint_ctx(ep);
	uint64_t t = atomic_load_explicit(&l->rep_tail, memory_order_relaxed);
	if (t == atomic_load_explicit(&l->rep_head, memory_order_acquire))
		return false;
	*out = l->reply[t % LOOP_SLOTS];
	atomic_store_explicit(&l->rep_tail, t + 1, memory_order_release);
	return true;
}

hs_status hs_endpoint_loopback(hs_endpoint **out, hs_err *err)
{
	*out = NULL;
	loop_ep *l = calloc(1, sizeof *l);
	if (!l)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	hs_status st = hs_endpoint_new(&loop_ops, l, out, err);
	if (st)
		free(l);
	return st;
}
