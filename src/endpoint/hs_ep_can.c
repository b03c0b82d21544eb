/* Endpoint kind: SocketCAN through a DBC matrix and its map
 * (hilsim/canlink.h). CAN has no session: no INFO, RESET or owner, so
 * those ops stay NULL and the options that need them are refused by name.
 * The frames hilsim sends go out at the map's periods in plant time. */
#include <inttypes.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/canlink.h"
#include "hs_endpoint_kinds.h"

#define CAN_PREFIX "can:"

typedef struct can_ep {
	hs_can_map map; /* owned; the link borrows it */
	hs_can_link *link;
	hs_cmd_source src;
	hs_reply_sink sink;
	char iface[64];
} can_ep;

const char *hs_can_link_iface(const char *link)
{
	size_t n = strlen(CAN_PREFIX);
	return link && !strncmp(link, CAN_PREFIX, n) ? link + n : NULL;
}

static bool can_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	can_ep *c = ctx;
	return c->src.next(c->src.ctx, cycle, frames_left, out);
}

static bool can_wait(void *ctx, int timeout_ms)
{
	can_ep *c = ctx;
	return c->src.wait(c->src.ctx, timeout_ms);
}

static bool can_send(void *ctx, const hs_hil_reply *r)
{
	can_ep *c = ctx;
	return c->sink.send(c->sink.ctx, r);
}

static void can_counts(const void *ctx, hs_endpoint_counts *out)
{
	const can_ep *c = ctx;
	hs_can_link_counts lc;
	hs_can_link_counts_get(c->link, &lc);
	*out =
	    (hs_endpoint_counts){.commands = lc.commands,
				 .replies = lc.frames_sent,
				 .rejected = lc.unknown_id + lc.bad_dlc + lc.rtr + lc.fd_mismatch +
					     lc.e2e_crc + lc.e2e_repeated + lc.e2e_lost};
}

static void can_json(const void *ctx, FILE *f, bool final)
{
	(void) final;
	const can_ep *c = ctx;
	hs_can_link_counts lc;
	hs_can_link_counts_get(c->link, &lc);
	hs_endpoint_counts ec;
	can_counts(ctx, &ec);
	fprintf(f, ",\n  \"rejected\": %" PRIu64, ec.rejected);
	fprintf(f,
		",\n  \"commands\": %" PRIu64 ",\n  \"frames_sent\": %" PRIu64
		",\n  \"tx_dropped\": %" PRIu64 ",\n  \"tx_failed\": %" PRIu64
		",\n  \"saturated\": %" PRIu64
		",\n  \"rejected_by_reason\": {\"unknown_id\": %" PRIu64 ", \"bad_dlc\": %" PRIu64
		", \"rtr\": %" PRIu64 ", \"fd_mismatch\": %" PRIu64 ", \"e2e_crc\": %" PRIu64
		", \"e2e_repeated\": %" PRIu64 ", \"e2e_lost\": %" PRIu64
		"},\n  \"error_frames\": %" PRIu64 ",\n  \"bus_off\": %" PRIu64
		",\n  \"kernel_drops\": %" PRIu64,
		lc.commands, lc.frames_sent, lc.bus.tx_dropped, lc.bus.tx_failed, lc.saturated,
		lc.unknown_id, lc.bad_dlc, lc.rtr, lc.fd_mismatch, lc.e2e_crc, lc.e2e_repeated,
		lc.e2e_lost, lc.bus.error_frames, lc.bus.bus_off, (uint64_t)lc.bus.rx_overflow);
}

static void can_report(const void *ctx, FILE *f, const char *prog, const hs_hil_counts *hc)
{
	const can_ep *c = ctx;
	hs_can_link_counts lc;
	hs_can_link_counts_get(c->link, &lc);
	fprintf(f,
		"%s: can: %" PRIu64 " commands, %" PRIu64 " frames sent (%" PRIu64
		" dropped: queue full, %" PRIu64 " failed), %" PRIu64 " values saturated\n",
		prog, lc.commands, lc.frames_sent, lc.bus.tx_dropped, lc.bus.tx_failed,
		lc.saturated);
	fprintf(f,
		"%s: can: rejected: unknown id %" PRIu64 ", wrong length %" PRIu64
		", remote %" PRIu64 ", FD mismatch %" PRIu64 "; E2E: crc %" PRIu64
		", repeated %" PRIu64 ", lost %" PRIu64 "\n",
		prog, lc.unknown_id, lc.bad_dlc, lc.rtr, lc.fd_mismatch, lc.e2e_crc,
		lc.e2e_repeated, lc.e2e_lost);
	fprintf(f,
		"%s: can: error frames %" PRIu64 " (bus-off %" PRIu64 ", error-passive %" PRIu64
		", lost arbitration %" PRIu64 ", controller %" PRIu64 "), kernel drops %" PRIu64
		"; watchdog timeouts %" PRIu64 "\n",
		prog, lc.bus.error_frames, lc.bus.bus_off, lc.bus.error_passive,
		lc.bus.lost_arbitration, lc.bus.controller, (uint64_t)lc.bus.rx_overflow,
		hc->timeouts);
	fprintf(f,
		"%s: can: faults: dropped %" PRIu64 ", delayed %" PRIu64 ", CRC corrupted %" PRIu64
		", counter stuck %" PRIu64 ", bus-off %" PRIu64 "\n",
		prog, lc.fault_dropped, lc.fault_delayed, lc.fault_corrupted, lc.fault_stuck,
		lc.bus_off_suppressed);
}

static void can_close(void *ctx)
{
	can_ep *c = ctx;
	hs_can_link_free(c->link);
	hs_can_map_free(&c->map);
	free(c);
}

static const hs_endpoint_ops can_ops = {
    .kind = "can",
    .next = can_next,
    .wait = can_wait,
    .send = can_send,
    .counts = can_counts,
    .counters_json = can_json,
    .report = can_report,
    .close = can_close,
};

/* What belongs to the wire protocol's session, refused by name. */
static hs_status refuse_wire_only(const char *spec, const hs_endpoint_opts *o, hs_err *err)
{
	const char *bad = o->allow                                           ? "allow"
			  : o->wall_s > 0 && o->wall_s > o->dt_s * 1.0000001 ? "time-scale"
			  : o->session_reset                                 ? "allow-reset"
			  : o->reply_on_command                              ? "reply on-command"
									     : NULL;
	if (!bad)
		return HS_OK;
	return hs_fail(err, HS_ERR_INVALID,
		       "%s%s: not on %s (it belongs to the wire protocol's session: UDP and "
		       "serial links)",
		       o->option_prefix ? o->option_prefix : "", bad, spec);
}

/* The bus load the map's frames make, as a note. */
static void note_load(const can_ep *c, const hs_endpoint_opts *o)
{
	double fps;
	double p500 = hs_can_bus_load_pct(&c->map, o->dt_s, 500e3, &fps);
	double p1m = hs_can_bus_load_pct(&c->map, o->dt_s, 1e6, NULL);
	char msg[PATH_MAX + 512];
	snprintf(msg, sizeof msg,
		 "can: %s on %s, %s frames; bus load %.0f frames/s: %.1f %% at 500 kbit/s, "
		 "%.1f %% at 1 Mbit/s (worst-case bits with stuffing%s)",
		 c->map.dbc.path, c->iface, c->map.fd ? "CAN FD" : "classic", fps, p500, p1m,
		 c->map.fd ? "; FD frames counted at the arbitration rate: an upper bound" : "");
	hs_endpoint_note(o, false, msg);
	if (p500 > 80)
		hs_endpoint_note(o, true, "can: over 80 % of a 500 kbit/s bus");
}

/* The endpoint on bus, or with bus NULL on the interface iface (opened
 * for the map's frames, classic or FD); name is what errors call it. bus
 * is consumed: the endpoint's on HS_OK, closed on an error. */
static hs_status can_on(hs_can_bus *bus, const char *iface, const char *name,
			const hs_endpoint_opts *o, hs_endpoint **out, hs_err *err)
{
	*out = NULL;
	const char *pre = o->option_prefix ? o->option_prefix : "";
	hs_status st = HS_OK;
	can_ep *c = NULL;
	if (!o->dbc || !o->map)
		st = hs_fail(err, HS_ERR_INVALID, "%s needs %sdbc FILE and %smap FILE", name, pre,
			     pre);
	else if (!(st = refuse_wire_only(name, o, err)) && !(c = calloc(1, sizeof *c)))
		st = hs_fail(err, HS_ERR_NOMEM, "out of memory");
	if (st) {
		hs_can_bus_close(bus);
		return st;
	}
	snprintf(c->iface, sizeof c->iface, "%s", iface);
	if ((st = hs_can_map_load(o->map, o->dbc, &c->map, err))) {
		hs_can_bus_close(bus);
		free(c);
		return st;
	}
	/* what the DBC reader skipped, said before the loop starts */
	for (const char *w = c->map.dbc.warnings; w && *w;) {
		size_t len = strcspn(w, "\n");
		fprintf(stderr, "hilsim: warning: %.*s\n", (int)len, w);
		w += len + (w[len] == '\n');
	}
	if (c->map.n_axes != o->n_axes)
		st = hs_fail(err, HS_ERR_INVALID, "%s: duties for %u axes, the session has %u",
			     o->map, c->map.n_axes, o->n_axes);
	else if (!bus)
		st = hs_can_bus_open(iface, c->map.fd, &bus, err);
	if (!st)
		st = hs_can_link_new(bus, &c->map, o->dt_s, &c->link, err);
	if (st) {
		hs_can_bus_close(bus);
		hs_can_map_free(&c->map);
		free(c);
		return st;
	}
	/* the link has the bus now */
	if (o->frame_faults)
		hs_can_link_set_faults(c->link, o->frame_faults);
	c->src = hs_can_link_source(c->link);
	c->sink = hs_can_link_sink(c->link);
	note_load(c, o);
	if ((st = hs_endpoint_new(&can_ops, c, out, err))) {
		hs_can_link_free(c->link);
		hs_can_map_free(&c->map);
		free(c);
	}
	return st;
}

hs_status hs_can_endpoint_on(hs_can_bus *bus, const char *name, const hs_endpoint_opts *o,
			     hs_endpoint **out, hs_err *err)
{
	return can_on(bus, name, name, o, out, err);
}

static hs_status can_open(const char *spec, const hs_endpoint_opts *o, hs_endpoint **out,
			  hs_err *err)
{
	return can_on(NULL, hs_can_link_iface(spec), spec, o, out, err);
}

static const hs_endpoint_spec_kind can_kind = {
    .prefix = CAN_PREFIX, .open = can_open, .usage = "can:IFACE", .matrix = true};

hs_status hs_can_register(void)
{
	return hs_endpoint_kind_register(&can_kind);
}
