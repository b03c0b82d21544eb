/* hilsim-ecu on CAN (see ecu_port.h), through the map's signals: every
 * period, the newest counts frame hilsim sent is the reply, timed by its
 * alive counter (the frame comes every GenMsgCycleTime of plant time:
 * counter steps times that period, as firmware reading a periodic sensor
 * frame does), or, with no counter, by the kernel's receive stamp; and the
 * command frame goes out, E2E sealed. Frames that fail E2E are counted;
 * after --e2e-limit of them, or --rx-timeout-ms without a counts frame, the
 * ECU goes to its safe state (duty 0, latched), as firmware with E2E
 * supervision does. */
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>

#include "ecu_port.h"
#include "hilsim/canlink.h"
#include "hilsim/canmap.h"
#include "hilsim/socketcan.h"

typedef struct can_port {
	const ecu_opts *o;
	hs_can_map map;
	hs_can_bus *bus;
	int counts_frame;      /* the frame with axis 0's counts: the "reply" */
	uint64_t counts_every; /* its period in the ECU's periods */
	hs_can_rx_state rx[HS_CAN_MAX_TX];
	hs_can_tx_state tx;
	uint64_t replies, missed, e2e_errors, sent, last_fresh;
	bool safe;
	uint64_t sample_ns; /* the counts frame's time: its alive counter x its period */
	int64_t last_rx_ns;
} can_port;

static void can_first(void *ctx, const double *duty)
{
	can_port *c = ctx;
	hs_can_frame cmd;
	hs_can_ecu_command(&c->map, duty, &c->tx, &cmd);
	c->sent += hs_can_bus_send(c->bus, &cmd);
}

/* The counts frame just taken (was: its receive state before): the plant
 * time it carries. */
static void sample_time(can_port *c, const hs_can_rx_state *was, int64_t rx_ns)
{
	const hs_dbc_signal *al = c->map.tx[c->counts_frame].e2e.alive;
	if (al && was->have_alive) {
		/* the frame is sampled every period of plant time: its counter
		 * gives the periods between two, exactly, up to its wrap (16 for
		 * 4 bits); the receive times say which wrap, so a long gap does
		 * not alias */
		double per_ns = c->map.tx[c->counts_frame].period_s * 1e9;
		uint64_t mod = al->length >= 63 ? 0 : 1ull << al->length;
		uint64_t d = (c->rx[c->counts_frame].last_alive - was->last_alive) &
			     (mod ? mod - 1 : UINT64_MAX);
		if (mod && c->last_rx_ns && !c->o->lockstep) { /* wall time = plant time */
			double est = (double)(rx_ns - c->last_rx_ns) / per_ns;
			double wraps = nearbyint((est - (double)d) / (double)mod);
			if (wraps > 0)
				d += (uint64_t)wraps * mod;
		}
		c->sample_ns += d * (uint64_t)llround(per_ns);
	} else if (!al) {
		c->sample_ns = (uint64_t)rx_ns;
	}
	c->last_rx_ns = rx_ns;
}

static int can_wait(void *ctx, uint64_t k, struct timespec *next, hs_reply *r)
{
	can_port *c = ctx;
	const ecu_opts *o = c->o;
	bool fresh = false;
	struct pollfd pfd = {.fd = hs_can_bus_fd(c->bus), .events = POLLIN};
	int64_t deadline = (int64_t)next->tv_sec * 1000000000 + next->tv_nsec, left;
	/* lockstep: no clock of its own. hilsim steps once per command and
	 * sends the counts frame after step j when (j + 1) is a multiple of its
	 * period in steps (and after the first): then wait for it, up to the
	 * timeout; after the others take only what has come */
	if (o->lockstep)
		deadline = hs_mono_ns() + (k == 0 || (k + 1) % c->counts_every == 0
					       ? (int64_t)o->timeout_ms * 1000000
					       : 0);
	/* read what waits even when the deadline has passed (a late cycle
	 * still takes the newest frames), then wait for more until it */
	for (bool first = true; !ecu_stop && !(o->lockstep && fresh); first = false) {
		left = deadline - hs_mono_ns();
		if (!first && left <= 0)
			break;
		if (left > 0) {
			struct timespec w = {left / 1000000000, left % 1000000000};
			if (ppoll(&pfd, 1, &w, NULL) <= 0)
				continue;
		}
		hs_can_frame f;
		while (hs_can_bus_recv(c->bus, &f) == 1) {
			hs_can_rx_state was = c->rx[c->counts_frame];
			if (hs_can_ecu_take(&c->map, &f, c->rx, r) != c->counts_frame)
				continue;
			fresh = true;
			sample_time(c, &was, f.t_ns ? f.t_ns : hs_mono_ns());
			r->sim_time_ns = c->sample_ns;
		}
	}
	if (fresh) {
		c->replies++;
		c->last_fresh = k;
	} else {
		c->missed++;
	}
	return fresh;
}

static bool can_safe(void *ctx, uint64_t k, double t)
{
	can_port *c = ctx;
	const ecu_opts *o = c->o;
	c->e2e_errors = 0; /* frames dropped for a wrong CRC or a stuck counter */
	for (int i = 0; i < c->map.n_tx; i++)
		c->e2e_errors += c->rx[i].crc_errors + c->rx[i].repeated;
	if (!c->safe && c->e2e_errors >= o->e2e_limit) {
		c->safe = true;
		if (!o->quiet)
			fprintf(stderr,
				"hilsim-ecu: t = %.3f s: %" PRIu64
				" frames failed E2E: safe state, duty 0\n",
				t, c->e2e_errors);
	}
	if (!c->safe && c->replies &&
	    (double)(k - c->last_fresh) * o->period_s * 1e3 > o->rx_timeout_ms) {
		c->safe = true;
		if (!o->quiet)
			fprintf(stderr,
				"hilsim-ecu: t = %.3f s: no counts frame for %u ms: safe state, "
				"duty 0\n",
				t, o->rx_timeout_ms);
	}
	return c->safe;
}

static void can_send(void *ctx, const double *duty, uint64_t k)
{
	(void)k;
	can_first(ctx, duty);
}

static uint64_t can_finish(void *ctx)
{
	can_port *c = ctx;
	hs_can_bus_counts bc;
	hs_can_bus_counts_get(c->bus, &bc);
	uint64_t lost = 0;
	for (int i = 0; i < c->map.n_tx; i++)
		lost += c->rx[i].lost;
	if (!c->o->quiet)
		fprintf(stderr,
			"hilsim-ecu: can: %" PRIu64 " commands sent (%" PRIu64 " dropped), %" PRIu64
			" counts frames, %" PRIu64 " cycles without one; E2E: %" PRIu64
			" failed, %" PRIu64 " lost; %" PRIu64 " error frames%s\n",
			c->sent, bc.tx_dropped, c->replies, c->missed, c->e2e_errors, lost,
			bc.error_frames, c->safe ? "; ended in the safe state" : "");
	return c->replies;
}

static void can_close(void *ctx)
{
	can_port *c = ctx;
	hs_can_bus_close(c->bus);
	hs_can_map_free(&c->map);
	free(c);
}

/* The map, its command and its counts frame, and the bus; false: said. */
static bool can_setup(can_port *c, const ecu_opts *o)
{
	hs_err err;
	if (hs_can_map_load(o->map, o->dbc, &c->map, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		return false;
	}
	if (c->map.n_axes < o->ctl.axes) {
		fprintf(stderr, "hilsim-ecu: %s: duties for %u axes, --axes %u\n", o->map,
			c->map.n_axes, o->ctl.axes);
		hs_can_map_free(&c->map);
		return false;
	}
	c->counts_frame = -1;
	for (int k = 0; k < c->map.n_tx && c->counts_frame < 0; k++)
		for (int f = 0; f < c->map.tx[k].n_fields; f++)
			if (c->map.tx[k].field[f].q == HS_CQ_COUNTS &&
			    c->map.tx[k].field[f].axis == 0)
				c->counts_frame = k;
	if (c->counts_frame < 0) {
		fprintf(stderr, "hilsim-ecu: %s: no frame carries axis 0's counts\n", o->map);
		hs_can_map_free(&c->map);
		return false;
	}
	if (hs_can_bus_open(hs_can_link_iface(o->link), c->map.fd, &c->bus, &err)) {
		fprintf(stderr, "hilsim-ecu: %s\n", err.msg);
		hs_can_map_free(&c->map);
		return false;
	}
	c->counts_every =
	    (uint64_t)fmax(1.0, (double)llround(c->map.tx[c->counts_frame].period_s / o->period_s));
	return true;
}

static bool can_takes(const char *link)
{
	return hs_can_link_iface(link) != NULL;
}

static bool can_open(ecu_opts *o, ecu_port *p)
{
	if (!o->dbc || !o->map) {
		fprintf(stderr, "hilsim-ecu: --link %s needs --dbc FILE and --map FILE\n", o->link);
		return false;
	}
	if (o->reply_log) {
		fprintf(stderr, "hilsim-ecu: --reply-log is for wire links; on CAN, candump "
				"shows the frames\n");
		return false;
	}
	can_port *c = calloc(1, sizeof *c);
	if (!c) {
		fprintf(stderr, "hilsim-ecu: out of memory\n");
		return false;
	}
	c->o = o;
	if (!can_setup(c, o)) {
		free(c);
		return false;
	}
	*p = (ecu_port){.first = can_first,
			.wait = can_wait,
			.safe = can_safe,
			.send = can_send,
			.finish = can_finish,
			.close = can_close,
			.ctx = c};
	return true;
}

const ecu_port_kind ecu_port_can = {.takes = can_takes, .open = can_open};
