/* Endpoint kind: the wire protocol (hilsim/proto.h) on UDP or a serial
 * line, through the link (hilsim/link.h): its session frames (HELLO/INFO,
 * RESET, STATS, BYE), the owner and its release, the arrivals. */
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../util/hs_clock.h"
#include "hilsim/hil.h"
#include "hilsim/link.h"
#include "hs_endpoint_kinds.h"

#define AWAIT_FRAMES 8 /* frames read per look while awaiting the first command */

/* ---- the link as a source and a sink ---- */

static bool link_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)cycle;
	hs_command c;
	if (!hs_link_recv(ctx, &c, frames_left))
		return false;
	out->seq = c.h.seq;
	out->t_ns = hs_mono_ns();
	out->n = 0;
	for (unsigned k = 0; k < c.n_axes; k++)
		hs_hil_cmd_add(out, HS_ROLE_DUTY, k, c.duty[k]);
	return true;
}

static bool link_wait(void *ctx, int timeout_ms)
{
	return hs_link_wait(ctx, timeout_ms);
}

hs_cmd_source hs_link_source(hs_link *l)
{
	return (hs_cmd_source){.next = link_next, .wait = link_wait, .ctx = l};
}

static bool link_send(void *ctx, const hs_hil_reply *r)
{
	hs_reply w;
	hs_hil_reply_to_wire(r, &w);
	return hs_link_send_reply(ctx, &w);
}

static bool link_send_frame(void *ctx, const uint8_t *frame, size_t len)
{
	return hs_link_send_frame(ctx, frame, len);
}

hs_reply_sink hs_link_sink(hs_link *l)
{
	return (hs_reply_sink){.send = link_send, .send_frame = link_send_frame, .ctx = l};
}

/* ---- the session ---- */

static void wire_bind(void *ctx, const hs_info *info, hs_ep_stats_fn stats, void *stats_ctx)
{
	hs_link_set_info(ctx, info);
	hs_link_set_stats(ctx, stats, stats_ctx);
}

static void wire_set_lockstep(void *ctx)
{
	hs_link_set_policy(ctx, HS_POLICY_LOCKSTEP);
}

static bool wire_take_reset(void *ctx)
{
	return hs_link_take_reset(ctx);
}

static void wire_answer_reset(void *ctx, bool accepted, uint32_t session_id)
{
	if (accepted) {
		hs_link_counts_reset(ctx);
		hs_link_set_session_id(ctx, session_id);
	}
	hs_link_answer_reset(ctx, accepted);
}

static void wire_release(void *ctx)
{
	hs_link_release(ctx);
}

static int wire_await(void *ctx, int timeout_ms, int64_t *arrived_ns)
{
	hs_link *l = ctx;
	int64_t until = hs_mono_ns() + (int64_t)timeout_ms * 1000000;
	hs_link_counts lc;
	hs_link_counts_get(l, &lc);
	while (lc.infos_sent == 0) {
		int64_t left_ms = (until - hs_mono_ns()) / 1000000;
		if (left_ms <= 0)
			return 0;
		hs_command cmd;
		unsigned budget = AWAIT_FRAMES;
		if (hs_link_wait(l, left_ms > 20 ? 20 : (int)left_ms))
			hs_link_recv(l, &cmd, &budget);
		hs_link_counts_get(l, &lc);
	}
	/* the ECU reads its INFO, possibly late (an emulated UART), then
	 * commands: the first one waiting says its loop has begun */
	int64_t left_ms = (until - hs_mono_ns()) / 1000000;
	if (left_ms <= 0 || !hs_link_wait(l, (int)left_ms))
		return 0;
	*arrived_ns = hs_mono_ns();
	return 1;
}

/* ---- what it saw ---- */

static void wire_counts(const void *ctx, hs_endpoint_counts *out)
{
	hs_link_counts lc;
	hs_link_counts_get(ctx, &lc);
	*out = (hs_endpoint_counts){.commands = lc.commands,
				    .replies = lc.replies,
				    .rejected = lc.rejected_total,
				    .infos_sent = lc.infos_sent};
}

static void wire_json(const void *ctx, FILE *f, bool final)
{
	(void) final;
	hs_link_counts lc;
	hs_link_counts_get(ctx, &lc);
	fprintf(f,
		",\n  \"commands\": %" PRIu64 ",\n  \"replies\": %" PRIu64
		",\n  \"rejected\": %" PRIu64 ",\n  \"kernel_drops\": %" PRIu64
		",\n  \"owned\": %s,\n  \"owner_changes\": %" PRIu64 ",\n  \"frames\": %" PRIu64
		",\n  \"rejected_by_reason\": {",
		lc.commands, lc.replies, lc.rejected_total, lc.kernel_drops,
		lc.owned ? "true" : "false", lc.owner_changes, lc.frames);
	for (int k = 1; k < HS_REJ_COUNT; k++)
		fprintf(f, "%s\"%s\": %" PRIu64, k > 1 ? ", " : "", hs_reject_name((hs_reject)k),
			lc.rejected[k]);
	fprintf(f, "},\n  \"infos_sent\": %" PRIu64 ",\n  \"ecu_overruns\": %" PRIu64,
		lc.infos_sent, lc.ecu_overruns);
}

static void wire_report(const void *ctx, FILE *f, const char *prog, const hs_hil_counts *hc)
{
	(void)prog;
	hs_link_counts lc;
	hs_link_counts_get(ctx, &lc);
	fprintf(f,
		"  link: %" PRIu64 " frames, %" PRIu64 " valid commands, %" PRIu64
		" replies (%" PRIu64 " could not be sent), %" PRIu64 " rejected",
		lc.frames, lc.commands, lc.replies, lc.replies_dropped, lc.rejected_total);
	for (int k = 1; k < HS_REJ_COUNT; k++)
		if (lc.rejected[k])
			fprintf(f, " %s:%" PRIu64, hs_reject_name((hs_reject)k), lc.rejected[k]);
	fprintf(f,
		"\n  kernel socket drops %" PRIu64 ", cycles that deferred frames %" PRIu64
		", sessions claimed %" PRIu64 ", resets %" PRIu64 "\n",
		lc.kernel_drops, hc->deferred, lc.owner_changes, hc->resets);
	fprintf(f,
		"  watchdog: %" PRIu64 " command timeouts%s; plant: %" PRIu64 " steps, %" PRIu64
		" late steps given up%s\n",
		hc->timeouts, hc->timeout_active ? " (one still active)" : "", hc->steps,
		hc->slipped_steps, hc->trace_dropped ? ", TRACE ROWS LOST" : "");
}

static unsigned wire_port(const void *ctx)
{
	return hs_transport_local_port(hs_link_transport((hs_link *)ctx));
}

static void wire_describe(const void *ctx, char *buf, size_t cap)
{
	snprintf(buf, cap, "port %u", wire_port(ctx));
}

static const hs_link_arrivals *wire_arrivals(const void *ctx)
{
	return hs_link_arrivals_get(ctx);
}

static void wire_close(void *ctx)
{
	hs_link_free(ctx);
}

/* What UDP and serial share: everything but where they listen. */
#define WIRE_OPS                                                                                   \
	.next = link_next, .wait = link_wait, .send = link_send, .send_frame = link_send_frame,    \
	.bind = wire_bind, .set_lockstep = wire_set_lockstep, .take_reset = wire_take_reset,       \
	.answer_reset = wire_answer_reset, .release = wire_release, .await_command = wire_await,   \
	.counts = wire_counts, .counters_json = wire_json, .report = wire_report,                  \
	.arrivals = wire_arrivals, .close = wire_close

static const hs_endpoint_ops udp_ops = {
    .kind = "udp", WIRE_OPS, .describe = wire_describe, .local_port = wire_port};
static const hs_endpoint_ops serial_ops = {.kind = "serial", WIRE_OPS};

hs_status hs_endpoint_wire(hs_link *link, hs_endpoint **out, hs_err *err)
{
	bool serial = hs_transport_kind_of(hs_link_transport(link)) == HS_TRANSPORT_SERIAL;
	return hs_endpoint_new(serial ? &serial_ops : &udp_ops, link, out, err);
}

hs_link *hs_endpoint_link(const hs_endpoint *ep)
{
	const hs_endpoint_ops *o = hs_endpoint_ops_get(ep);
	return o == &udp_ops || o == &serial_ops ? hs_endpoint_ctx(ep) : NULL;
}

/* A serial line must carry a reply every wall period (free-run). */
static hs_status check_baud(const char *spec, const hs_link_spec *ls, const hs_endpoint_opts *o,
			    hs_err *err)
{
	if (ls->kind != HS_TRANSPORT_SERIAL || o->wall_s <= 0)
		return HS_OK;
	double need = hs_link_min_baud(o->n_axes, o->telemetry, o->wall_s);
	if ((double)ls->baud >= need)
		return HS_OK;
	char msg[400];
	snprintf(msg, sizeof msg,
		 "link %s: %u baud is too slow: a %zu-byte reply every %.0f us needs at least "
		 "%.0f baud (8N1, COBS)%s",
		 spec, ls->baud, hs_proto_reply_size(o->n_axes, o->telemetry), o->wall_s * 1e6,
		 ceil(need),
		 o->force ? "; --force: running anyway, replies will queue and drop"
			  : "; use a faster baud, a longer --period, --no-telemetry, or --force");
	if (!o->force)
		return hs_fail(err, HS_ERR_INVALID, "%s", msg);
	hs_endpoint_note(o, true, msg);
	return HS_OK;
}

static hs_status wire_open(const char *spec, const hs_endpoint_opts *o, hs_endpoint **out,
			   hs_err *err)
{
	*out = NULL;
	if (o->dbc || o->map) {
		const char *pre = o->option_prefix ? o->option_prefix : "";
		return hs_fail(err, HS_ERR_INVALID, "%sdbc and %smap are for a can:IFACE link", pre,
			       pre);
	}
	hs_link_spec ls;
	hs_link_cfg lcfg = {.n_axes = o->n_axes};
	hs_transport *t = NULL;
	hs_link *link = NULL;
	bool exposed = false;
	hs_status st;
	if ((st = hs_link_spec_parse(spec, true, &ls, err)) ||
	    (o->allow && (st = hs_link_parse_allow(o->allow, &lcfg, err))) ||
	    (st = hs_link_check_exposure(&ls, &lcfg, &exposed, err)) ||
	    (st = check_baud(spec, &ls, o, err)) || (st = hs_transport_open_server(&ls, &t, err)))
		return st;
	if ((st = hs_link_new(t, &lcfg, &link, err))) {
		hs_transport_close(t);
		return st;
	}
	if ((st = hs_endpoint_wire(link, out, err))) {
		hs_link_free(link);
		return st;
	}
	if (exposed) {
		char msg[300];
		snprintf(msg, sizeof msg, "%s is reachable from other machines; %s", spec,
			 lcfg.allow_any ? "--allow any: every sender may command the motor"
					: "only --allow addresses may command the motor");
		hs_endpoint_note(o, true, msg);
	}
	return HS_OK;
}

const hs_ep_kind hs_ep_udp_kind = {
    .prefix = "udp:", .open = wire_open, .usage = "udp:PORT, udp:ADDR:PORT"};
const hs_ep_kind hs_ep_serial_kind = {
    .prefix = "serial:", .open = wire_open, .usage = "serial:/dev/TTY[:BAUD]"};
