/* The bench: one HIL cycle (hilsim/hil.h) on one clock, with everything a
 * run needs around it. Every program that runs the cycle (hilsim run, sim,
 * test, the Python Session) is a few lines over it.
 *
 *   endpoint (or a command source) ──▶ hs_hil ──▶ trace ring ──▶ CSV, rows, tap
 *                                         │  └──▶ record ring ──▶ the recorder
 *   clock: offline | lockstep | real time (the engine)
 *                                         └──▶ the host-timing judge
 *
 * The bench owns the cycle, the driver of the clock chosen, the drain loop,
 * the trace outputs and the recorder. Its drain loop runs on the caller's
 * thread: hs_bench_run() returns once the cycle has stopped, calling the
 * caller's tick between drains (progress, a status file, the ECU's
 * liveness). hs_bench_start() and hs_bench_poll() drive a real-time bench
 * from a caller that keeps its own loop.
 *
 * Threads: offline runs on the caller's thread; lockstep on a thread of the
 * bench's own (the tick then reads atomics only, never the trace); real time
 * on the engine's thread, drained here.
 */
#ifndef HILSIM_BENCH_H
#define HILSIM_BENCH_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "hilsim/engine.h"
#include "hilsim/hil.h"
#include "hilsim/record.h"
#include "hilsim/trace.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hs_bench_clock {
	HS_BENCH_OFFLINE = 0,  /* cycle after cycle as fast as the machine goes (virtual time) */
	HS_BENCH_LOCKSTEP = 1, /* one plant step per command (virtual time) */
	HS_BENCH_REALTIME = 2, /* the engine paces the cycle on the wall clock */
} hs_bench_clock;

typedef struct hs_bench hs_bench; /* opaque */

typedef struct hs_bench_cfg {
	hs_hil_cfg hil; /* the cycle; its trace_sink and record are the bench's */
	hs_bench_clock clock;
	hs_engine_cfg engine;   /* real time: the engine (its period: the caller's) */
	int idle_exit_ms;       /* lockstep: ends this long after the last command (0: never) */
	int start_timeout_ms;   /* lockstep: HS_ERR_TIMEOUT with no first command (0: wait) */
	uint64_t offline_chunk; /* offline: cycles between two ticks (0: 1024) */
	/* the trace outputs, fed on the drainer's thread */
	FILE *trace_csv;     /* NULL, or the CSV trace (borrowed: the caller closes it) */
	hs_trace_cols cols;  /* its columns */
	bool keep_rows;      /* every row in memory too (hs_bench_rows) */
	hs_trace_sink tap;   /* fn NULL, or every row to this as well (a live view) */
	double peer_slip_s;  /* an ECU emulated on this host (PIL): a gap between its
				commands longer than this is the host's slip (0: not judged) */
	FILE *record;        /* NULL, or the command record (borrowed) */
	hs_record_meta meta; /* the record's header */
	/* between drains, on the caller's thread; may call hs_bench_stop */
	void (*tick)(void *ctx, hs_bench *b);
	void *ctx;
	/* real time: each cycle's timing, on the caller's thread (a live view) */
	void (*cycle)(void *cycle_ctx, const hs_cycle_record *r);
	void *cycle_ctx;
} hs_bench_cfg;

/* Defaults: hs_hil_cfg_defaults, offline, the engine's defaults, no trace
 * file, no rows kept, no record. */
HS_API void hs_bench_cfg_defaults(hs_bench_cfg *c);

/* A bench on the ECU's endpoint. On HS_OK it owns ep (closed by
 * hs_bench_free); on error the caller still does. Init time: every error
 * (the cycle's settings, the record's header) is caught here. */
HS_API hs_status hs_bench_new(const hs_bench_cfg *cfg, hs_endpoint *ep, hs_bench **out,
			      hs_err *err);
/* A bench on any command source and reply sink (sink NULL: no replies). */
HS_API hs_status hs_bench_new_io(const hs_bench_cfg *cfg, const hs_cmd_source *src,
				 const hs_reply_sink *sink, hs_bench **out, hs_err *err);
/* Stops a running bench first. The caller's files stay open. */
HS_API void hs_bench_free(hs_bench *b);

/* Real time: the engine made and started (a no-op on the other clocks).
 * Errors name the engine's setting. */
HS_API hs_status hs_bench_start(hs_bench *b, hs_err *err);
/* Real time, before hs_bench_start, for an ECU with a clock of its own:
 * memory locked first if the engine is to lock it (that can take seconds:
 * not between the ECU's first command and the first cycle), then the
 * session's frames answered until the ECU's first command waits
 * (hs_hil_await_command). 1 then, with the engine's cycles set to fall
 * phase x period after the commands arrive; 0 after timeout_ms (call
 * again); -1 for an endpoint without a session. */
HS_API int hs_bench_await_command(hs_bench *b, int timeout_ms, double phase);
/* Runs the cycle until it stops (its max_steps, hs_bench_stop, the driver's
 * end) or, offline, `cycles` more cycles (0: no bound), ticking between
 * drains; starts a real-time bench first. HS_ERR_TIMEOUT: lockstep, no
 * first command in start_timeout_ms; real time, the engine stopped on an
 * overrun (--overrun stop). */
HS_API hs_status hs_bench_run(hs_bench *b, uint64_t cycles, hs_err *err);
/* Real time: one drain, for a caller with a loop of its own; returns the
 * rows moved. The one drainer: one thread. */
HS_API size_t hs_bench_poll(hs_bench *b);
/* Real time: the engine stopped, joined and drained. A no-op otherwise. */
HS_API void hs_bench_halt(hs_bench *b);
/* Asks the cycle to stop after its current step. Any thread, and from a
 * signal handler (atomic stores). */
HS_API void hs_bench_stop(hs_bench *b);
/* True while a real-time bench's engine runs. */
HS_API bool hs_bench_running(const hs_bench *b);
/* The record's last line written; its write errors then show in ferror()
 * of the caller's file. Once, after the run. */
HS_API void hs_bench_finish(hs_bench *b);

/* Borrowed, valid until hs_bench_free. */
HS_API hs_hil *hs_bench_hil(hs_bench *b);
HS_API hs_endpoint *hs_bench_endpoint(hs_bench *b); /* NULL for a source and a sink */
HS_API hs_engine *hs_bench_engine(hs_bench *b);     /* NULL until a real-time start */
HS_API const hs_bench_cfg *hs_bench_cfg_get(const hs_bench *b);
/* Rows to the CSV trace paused (true) or resumed: a live view's record
 * switch. Any thread; the rows while paused go to the other outputs only. */
HS_API void hs_bench_pause_csv(hs_bench *b, bool paused);
/* The CSV writer's state (rows written, a failed write): the drainer's. */
HS_API const hs_trace_csv *hs_bench_csv(const hs_bench *b);

/* The rows kept (keep_rows), in step order, and the last row seen. The
 * pointer is valid until the next run or poll. hs_bench_rows_ok is false
 * when memory ran out (the rows after it are not kept). */
HS_API const hs_trace_row *hs_bench_rows(const hs_bench *b, size_t *n);
HS_API bool hs_bench_rows_ok(const hs_bench *b);
HS_API const hs_trace_row *hs_bench_last_row(const hs_bench *b); /* NULL before one */
/* The kept rows handed to the caller (free() them); the bench keeps none. */
HS_API hs_trace_row *hs_bench_take_rows(hs_bench *b, size_t *n);

/* Whether the host kept time, the one place that judges it. A run in
 * virtual time (offline, lockstep) always kept it; a real-time run did
 * when no cycle overran its deadline, none was missed, no late step was
 * dropped and, for an ECU emulated on this host (peer_slip_s), no gap
 * between its commands outlasted peer_slip_s. `why` says what was lost. */
typedef struct hs_host_timing {
	bool virtual_time;      /* offline or lockstep: the wall clock played no part */
	bool kept;              /* the host kept every deadline */
	bool peer_late;         /* an emulated peer's own counters say it slipped (not the
				   gaps between its commands: a slow cycle reads them late) */
	uint64_t cycles;        /* cycles the engine ran (real time) */
	uint64_t overruns;      /* cycles finished after their deadline (after grace) */
	uint64_t missed;        /* deadlines passed with no cycle */
	uint64_t slipped_steps; /* late plant steps dropped (over HS_HIL_MAX_CATCHUP) */
	double wake_max_us;     /* the worst wake-up latency */
	double peer_gap_max_ms; /* an emulated ECU: the longest gap between its commands */
	char why[256];          /* "" when kept; else "3 overruns, 1 missed cycle" */
	char peer[512];         /* an emulated peer's own account (its overruns, stale
				   replies, round trip), whether it slipped or not; "" if none */
} hs_host_timing;

/* Any thread once the run has ended; while it runs, a snapshot. */
HS_API void hs_bench_host_timing(const hs_bench *b, hs_host_timing *out);

/* ---- replay ---- */

/* Replays r on a new bench (the record as its command source, the offline
 * clock) into trace (CSV rows, header first; NULL: no trace). A record
 * with live controls (version 3) needs their hooks: hs_live_replay()
 * (hilsim/live.h) gives them; these refuse it. */
HS_API hs_status hs_record_replay(const hs_record *r, FILE *trace, hs_err *err);
/* As hs_record_replay, through the plant model pm (NULL: the motor bank
 * the record describes). A record of an FMU plant (#! plant) needs its
 * model from the caller, who opens the FMU it names. */
HS_API hs_status hs_record_replay_on(const hs_record *r, const hs_plant_model *pm, FILE *trace,
				     hs_err *err);
/* As hs_record_replay_on, with the session's hooks (copied; NULL: none). */
HS_API hs_status hs_record_replay_hooks(const hs_record *r, const hs_plant_model *pm,
					const hs_hil_hooks *hooks, FILE *trace, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
