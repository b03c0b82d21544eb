/* hilsim run --link can:IFACE --dbc F --map M: the HIL session with CAN as
 * its command source and reply sink (hilsim/canlink.h). */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "cli_loop.h"
#include "cli_rt.h"
#include "cmd_run.h"
#include "hilsim/canlink.h"
#include "hilsim/socketcan.h"
#include "hilsim/trace.h"

typedef struct can_ctx {
	const run_opts *o;
	hs_hil *hil;
	hs_engine *engine;
	hs_can_link *link;
	FILE *trace;
	hs_trace_csv csv;
	uint64_t last_commands;
	double last_cmd_s;
	hs_cli_web web;
} can_ctx;

/* The web view's counters (the web thread: atomics only). */
static void web_counts(void *ctx, FILE *f)
{
	can_ctx *c = ctx;
	hs_can_link_counts lc;
	hs_hil_counts hc;
	hs_can_link_counts_get(c->link, &lc);
	hs_hil_counts_get(c->hil, &hc);
	fprintf(f,
		"{\"mode\": \"%s\", \"steps\": %" PRIu64 ", \"commands\": %" PRIu64
		", \"frames_sent\": %" PRIu64 ", \"tx_dropped\": %" PRIu64
		", \"tx_failed\": %" PRIu64 ", \"rejected_by_reason\": {\"unknown_id\": %" PRIu64
		", \"bad_dlc\": %" PRIu64 ", \"rtr\": %" PRIu64 ", \"fd_mismatch\": %" PRIu64
		", \"e2e_crc\": %" PRIu64 ", \"e2e_repeated\": %" PRIu64 ", \"e2e_lost\": %" PRIu64
		"}, \"error_frames\": %" PRIu64 ", \"bus_off\": %" PRIu64
		", \"kernel_drops\": %" PRIu64 ", \"timeouts\": %" PRIu64
		", \"trace_rows_lost\": %" PRIu64,
		c->o->lockstep ? "lockstep" : "free-run", hc.steps, lc.commands, lc.frames_sent,
		lc.bus.tx_dropped, lc.bus.tx_failed, lc.unknown_id, lc.bad_dlc, lc.rtr,
		lc.fd_mismatch, lc.e2e_crc, lc.e2e_repeated, lc.e2e_lost, lc.bus.error_frames,
		lc.bus.bus_off, lc.bus.rx_overflow, hc.timeouts, hc.trace_dropped);
	hs_engine *e = __atomic_load_n(&c->engine, __ATOMIC_ACQUIRE);
	if (e) {
		hs_engine_counts ec;
		hs_engine_counts_get(e, &ec);
		fprintf(f,
			", \"cycles\": %" PRIu64 ", \"overruns\": %" PRIu64 ", \"missed\": %" PRIu64
			", \"max_us\": %.1f",
			ec.cycles, ec.overruns, ec.missed, (double)ec.max_wake_latency_ns / 1e3);
	}
	fputs("}", f);
}

static void can_cycle(void *ctx, const hs_cycle_record *r)
{
	can_ctx *c = ctx;
	hs_cli_web_cycle(&c->web, r);
}

static void on_drain(void *ctx)
{
	can_ctx *c = ctx;
	hs_hil_trace_drain(c->hil);
	hs_hil_record_drain(c->hil);
	if (c->o->idle_s > 0 && c->engine) {
		hs_can_link_counts lc;
		hs_can_link_counts_get(c->link, &lc);
		double now = hs_now_s();
		if (lc.commands != c->last_commands) {
			c->last_commands = lc.commands;
			c->last_cmd_s = now;
		} else if (lc.commands > 0 && now - c->last_cmd_s > c->o->idle_s) {
			hs_engine_stop(c->engine);
		}
	}
}

static void print_can(FILE *f, const hs_can_link_counts *lc, const hs_hil_counts *hc)
{
	fprintf(f,
		"hilsim run: can: %" PRIu64 " commands, %" PRIu64 " frames sent (%" PRIu64
		" dropped: queue full, %" PRIu64 " failed), %" PRIu64 " values saturated\n"
		"hilsim run: can: rejected: unknown id %" PRIu64 ", wrong length %" PRIu64
		", remote %" PRIu64 ", FD mismatch %" PRIu64 "; E2E: crc %" PRIu64
		", repeated %" PRIu64 ", lost %" PRIu64 "\n"
		"hilsim run: can: error frames %" PRIu64 " (bus-off %" PRIu64
		", error-passive %" PRIu64 ", lost arbitration %" PRIu64 ", controller %" PRIu64
		"), kernel drops %" PRIu64 "; watchdog timeouts %" PRIu64 "\n"
		"hilsim run: can: faults: dropped %" PRIu64 ", delayed %" PRIu64
		", CRC corrupted %" PRIu64 ", counter stuck %" PRIu64 ", bus-off %" PRIu64 "\n",
		lc->commands, lc->frames_sent, lc->bus.tx_dropped, lc->bus.tx_failed, lc->saturated,
		lc->unknown_id, lc->bad_dlc, lc->rtr, lc->fd_mismatch, lc->e2e_crc,
		lc->e2e_repeated, lc->e2e_lost, lc->bus.error_frames, lc->bus.bus_off,
		lc->bus.error_passive, lc->bus.lost_arbitration, lc->bus.controller,
		lc->bus.rx_overflow, hc->timeouts, lc->fault_dropped, lc->fault_delayed,
		lc->fault_corrupted, lc->fault_stuck, lc->bus_off_suppressed);
}

/* Options that belong to the wire protocol's links, refused here by name. */
static bool refuse_wire_only(const run_opts *o)
{
	const char *bad = o->allow                  ? "--allow"
			  : o->status_json          ? "--status-json"
			  : o->summary_json         ? "--summary-json"
			  : o->arrivals             ? "--arrivals"
			  : o->start_phase >= 0     ? "--start-on-command"
			  : o->time_scale > 1       ? "--time-scale"
			  : o->hil.allow_reset      ? "--allow-reset"
			  : o->hil.reply_on_command ? "--reply on-command"
						    : NULL;
	if (bad)
		fprintf(stderr,
			"hilsim run: %s: not on CAN (it belongs to the wire protocol's session: "
			"UDP and serial links)\n",
			bad);
	return bad != NULL;
}

int hs_run_can(run_opts *o)
{
	if (!o->dbc || !o->map) {
		fprintf(stderr, "hilsim run: --link %s needs --dbc FILE and --map FILE\n", o->link);
		return HS_EXIT_USAGE;
	}
	if (refuse_wire_only(o))
		return HS_EXIT_USAGE;
	hs_err err;
	hs_can_map map;
	if (hs_can_map_load(o->map, o->dbc, &map, &err)) {
		fprintf(stderr, "hilsim run: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	int exit_code = HS_EXIT_USAGE;
	can_ctx c = {.o = o};
	hs_can_bus *bus = NULL;
	if (map.n_axes != o->hil.n_axes) {
		fprintf(stderr, "hilsim run: %s: duties for %u axes, the session has %u (--axes)\n",
			o->map, map.n_axes, o->hil.n_axes);
		goto out;
	}
	if (hs_can_bus_open(hs_can_link_iface(o->link), map.fd, &bus, &err) ||
	    hs_can_link_new(bus, &map, o->hil.dt_s, &c.link, &err)) {
		fprintf(stderr, "hilsim run: %s\n", err.msg);
		hs_can_bus_close(bus);
		goto out;
	}
	if (!o->quiet) {
		double fps;
		double p500 = hs_can_bus_load_pct(&map, o->hil.dt_s, 500e3, &fps);
		double p1m = hs_can_bus_load_pct(&map, o->hil.dt_s, 1e6, NULL);
		fprintf(stderr,
			"hilsim run: can: %s on %s, %s frames; bus load %.0f frames/s: %.1f %% at "
			"500 kbit/s, %.1f %% at 1 Mbit/s (worst-case bits with stuffing%s)\n",
			map.dbc.path, hs_can_link_iface(o->link), map.fd ? "CAN FD" : "classic",
			fps, p500, p1m,
			map.fd ? "; FD frames counted at the arbitration rate: an upper bound"
			       : "");
		if (p500 > 80)
			fprintf(stderr,
				"hilsim run: can: warning: over 80 %% of a 500 kbit/s bus\n");
	}
	FILE *rec = NULL;
	if (o->record && !(rec = fopen(o->record, "w"))) {
		fprintf(stderr, "hilsim run: --record %s: cannot write: %s\n", o->record,
			strerror(errno));
		goto out;
	}
	o->hil.record = rec;
	if (o->trace) {
		if (!(c.trace = fopen(o->trace, "w"))) {
			fprintf(stderr, "hilsim run: --trace %s: cannot open for writing\n",
				o->trace);
			if (rec)
				fclose(rec);
			goto out;
		}
		hs_trace_csv_init(&c.csv, c.trace, hs_hil_trace_cols(&o->hil, HS_TRACE_COLS_HIL));
		o->hil.trace_sink = hs_trace_csv_sink(&c.csv);
	}
	if (o->duration_s > 0) /* -T: plant time (the engine's cycles bound the wall time) */
		o->hil.max_steps = (uint64_t)llround(o->duration_s / o->hil.dt_s);
	hs_cmd_source src = hs_can_link_source(c.link);
	hs_reply_sink sink = hs_can_link_sink(c.link);
	const char *info_kv[] = {
	    "motor", o->plant.fmu ? o->plant.fmu : o->motor, "link", o->link, "dbc", o->dbc,
	    "mode",  o->lockstep ? "lockstep" : "free-run"};
	char info_num[96];
	snprintf(info_num, sizeof info_num, "\"period_us\": %.0f, \"axes\": %u", o->hil.dt_s * 1e6,
		 o->hil.n_axes);
	char *info = hs_cli_info_json(info_kv, 4, info_num);
	if (!hs_cli_web_prepare("run", &o->web, &o->hil, !o->plant.fmu, &c.web)) {
		/* printed */
	} else if (hs_hil_new_io(&o->hil, &src, &sink, &c.hil, &err)) {
		fprintf(stderr, "hilsim run: %s\n", err.msg);
	} else if (!hs_cli_web_start("run", &o->web, &c.web, c.hil, &o->hil, info, web_counts, &c,
				     o->quiet)) {
		hs_hil_free(c.hil);
	} else {
		if (!o->quiet)
			fprintf(stderr, "hilsim run: %s on %s, %s, period %.0f us, %u %s\n",
				o->motor, o->link, o->lockstep ? "lockstep" : "free-run",
				o->hil.dt_s * 1e6, o->hil.n_axes,
				o->hil.n_axes > 1 ? "axes" : "axis");
		exit_code = HS_EXIT_OK;
		hs_engine *e = NULL;
		if (o->lockstep) {
			hs_cli_lockstep(c.hil, (int)(o->idle_s * 1000));
		} else {
			hs_engine_ops ops = hs_hil_engine_ops(c.hil);
			if (hs_engine_new(&o->rt, &ops, &e, &err) || hs_engine_start(e, &err)) {
				fprintf(stderr, "hilsim run: %s\n", err.msg);
				exit_code = HS_EXIT_USAGE;
			} else {
				__atomic_store_n(&c.engine, e, __ATOMIC_RELEASE);
				if (!o->quiet)
					hs_cli_rt_report("run", e, &o->rt);
				hs_monitor m = {.cmd = "run",
						.quiet = o->quiet,
						.on_drain = on_drain,
						.on_record = c.web.web ? can_cycle : NULL,
						.ctx = &c};
				hs_cli_monitor(e, &m);
				if (hs_engine_join(e) != HS_OK)
					exit_code = HS_EXIT_FAIL;
			}
		}
		on_drain(&c);
		hs_cli_web_finish(&c.web); /* the browsers get the final counters */
		if (rec)
			hs_hil_record_finish(c.hil);
		hs_can_link_counts lc;
		hs_hil_counts hc;
		hs_can_link_counts_get(c.link, &lc);
		hs_hil_counts_get(c.hil, &hc);
		if (!o->quiet) {
			if (e)
				hs_cli_summary(stderr, "hilsim run", e, &o->rt);
			else
				fprintf(stderr, "hilsim run: lockstep, %" PRIu64 " steps\n",
					hc.steps);
			print_can(stderr, &lc, &hc);
		}
		if (hc.trace_dropped || hc.record_dropped || (c.trace && c.csv.failed)) {
			fprintf(stderr,
				"hilsim run: %" PRIu64 " trace rows and %" PRIu64
				" recorded commands lost%s\n",
				hc.trace_dropped, hc.record_dropped,
				c.trace && c.csv.failed ? "; writing the trace failed" : "");
			exit_code = HS_EXIT_FAIL;
		}
		hs_engine_free(e);
		hs_hil_free(c.hil);
	}
	hs_cli_web_free(&c.web);
	free(info);
	if (c.trace)
		fclose(c.trace);
	if (rec)
		fclose(rec);
out:
	hs_can_link_free(c.link);
	hs_can_map_free(&map);
	return exit_code;
}
