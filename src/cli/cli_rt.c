/* Shared real-time options, the live status line and the summary. */
#include <inttypes.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "cli_rt.h"

int hs_cli_rt_option(const char *cmd, int code, const char *arg, hs_engine_cfg *cfg)
{
	uint64_t u;
	switch (code) {
	case HS_OPT_WAKE:
		if (hs_wake_mode_from_name(arg, &cfg->wake)) {
			fprintf(stderr, "hilsim %s: --wake '%s': must be sleep, hybrid or spin\n",
				cmd, arg);
			return -1;
		}
		return 1;
	case HS_OPT_MARGIN:
		if (!hs_opt_u64(cmd, "--margin", arg, 1, 1000000, &u))
			return -1;
		cfg->hybrid_margin_ns = (int64_t)u * 1000;
		return 1;
	case 'p':
	case HS_OPT_PRIORITY:
		if (!hs_opt_u64(cmd, "--priority", arg, 0, 99, &u))
			return -1;
		cfg->priority = (int)u;
		return 1;
	case 'a':
	case HS_OPT_AFFINITY:
		if (!hs_opt_u64(cmd, "--affinity", arg, 0, 4095, &u))
			return -1;
		cfg->cpu = (int)u;
		return 1;
	case 'm':
	case HS_OPT_MLOCK: cfg->lock_memory = true; return 1;
	case HS_OPT_REQUIRE_RT: cfg->require_rt = true; return 1;
	case HS_OPT_OVERRUN:
		if (hs_overrun_policy_from_name(arg, &cfg->policy)) {
			fprintf(stderr, "hilsim %s: --overrun '%s': must be count, hold or stop\n",
				cmd, arg);
			return -1;
		}
		return 1;
	case HS_OPT_CATCH_UP: cfg->catch_up = true; return 1;
	case HS_OPT_GRACE:
		if (!hs_opt_u64(cmd, "--grace", arg, 0, UINT32_MAX, &u))
			return -1;
		cfg->grace_cycles = u;
		return 1;
	case HS_OPT_HIST:
		if (!hs_opt_u64(cmd, "--histogram", arg, 1, 10000000, &u))
			return -1;
		cfg->hist_bins = (size_t)u;
		return 1;
	}
	return 0;
}

bool hs_cli_rt_finish(const char *cmd, hs_engine_cfg *cfg)
{
	if (cfg->require_rt) {
		cfg->lock_memory = true;
		cfg->dma_latency = true;
		if (cfg->priority == 0) {
			fprintf(
			    stderr,
			    "hilsim %s: --require-rt needs a SCHED_FIFO priority: add -p 1..99\n",
			    cmd);
			return false;
		}
	}
	if (cfg->catch_up && cfg->policy != HS_OVERRUN_COUNT) {
		fprintf(stderr, "hilsim %s: --catch-up goes with --overrun count only\n", cmd);
		return false;
	}
	return true;
}

void hs_cli_rt_report(const char *cmd, const hs_engine *e, const hs_engine_cfg *cfg)
{
	const hs_rt_report *r = hs_engine_rt_report(e);
	for (int k = 0; k < r->n_lines; k++)
		fprintf(stderr, "hilsim %s: rt: %s\n", cmd, r->lines[k]);
	if (cfg->priority == 0)
		fprintf(
		    stderr,
		    "hilsim %s: rt: SCHED_OTHER (no -p): expect millisecond wake-ups under load\n",
		    cmd);
	if (r->rt_throttling && cfg->wake != HS_WAKE_SLEEP && cfg->priority > 0)
		fprintf(stderr,
			"hilsim %s: warning: RT throttling is on (sched_rt_runtime_us %" PRId64
			" of %" PRId64 "): a SCHED_FIFO thread that %s is stopped for %" PRId64
			" ms of every %" PRId64
			" ms; set /proc/sys/kernel/sched_rt_runtime_us to -1 or use --wake sleep\n",
			cmd, r->rt_runtime_us, r->rt_period_us,
			cfg->wake == HS_WAKE_SPIN ? "spins all the time" : "spins",
			(r->rt_period_us - r->rt_runtime_us) / 1000, r->rt_period_us / 1000);
}

static _Atomic(hs_engine *) g_engine;

static void on_signal(int sig)
{
	(void)sig;
	hs_engine *e = atomic_load(&g_engine);
	if (e)
		hs_engine_stop(e);
}

static void status_line(const char *cmd, hs_engine *e, bool tty)
{
	hs_engine_counts c;
	hs_engine_counts_get(e, &c);
	const hs_engine_stats *s = hs_engine_stats_get(e);
	double p99 = (double)hs_stats_quantile_ns(&s->wake_latency, 0.99) / 1000.0;
	fprintf(stderr,
		"%s%s: cycles %" PRIu64 "  overruns %" PRIu64 "  missed %" PRIu64
		"  wake p99 %.0f us  max %.1f us%s",
		tty ? "\r" : "", cmd, c.cycles, c.overruns, c.missed, p99,
		(double)c.max_wake_latency_ns / 1000.0, tty ? "\033[K" : "\n");
	fflush(stderr);
}

void hs_cli_monitor(hs_engine *e, const hs_monitor *m)
{
	atomic_store(&g_engine, e);
	struct sigaction sa = {.sa_handler = on_signal};
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);

	bool tty = isatty(STDERR_FILENO);
	double shown = hs_now_s();
	const double every = tty ? 0.25 : 2.0;
	struct timespec nap = {.tv_sec = 0, .tv_nsec = 5 * 1000 * 1000};
	while (hs_engine_running(e)) {
		hs_engine_drain(e, m->on_record, m->ctx);
		if (m->on_drain)
			m->on_drain(m->ctx);
		if (!m->quiet && hs_now_s() - shown >= every) {
			shown = hs_now_s();
			status_line(m->cmd, e, tty);
		}
		nanosleep(&nap, NULL);
	}
	hs_engine_drain(e, m->on_record, m->ctx);
	if (m->on_drain)
		m->on_drain(m->ctx);
	if (!m->quiet && tty)
		fprintf(stderr, "\r\033[K");
	atomic_store(&g_engine, NULL);
}

static _Atomic(hs_bench *) g_bench;

static void on_bench_signal(int sig)
{
	(void)sig;
	hs_bench *b = atomic_load(&g_bench);
	if (b)
		hs_bench_stop(b);
}

static void bench_tick(void *ctx, hs_bench *b)
{
	hs_cli_bench *w = ctx;
	hs_engine *e = hs_bench_engine(b);
	if (e && !w->quiet && hs_now_s() - w->shown >= (w->tty ? 0.25 : 2.0)) {
		w->shown = hs_now_s();
		status_line(w->cmd, e, w->tty);
	}
	if (w->tick)
		w->tick(w->ctx, b);
}

void hs_cli_bench_watch(hs_cli_bench *w, const char *cmd, bool quiet, hs_bench_cfg *bc)
{
	*w = (hs_cli_bench){.cmd = cmd,
			    .quiet = quiet,
			    .tty = isatty(STDERR_FILENO),
			    .shown = hs_now_s(),
			    .tick = bc->tick,
			    .ctx = bc->ctx};
	bc->tick = bench_tick;
	bc->ctx = w;
}

bool hs_cli_bench_start(hs_cli_bench *w, hs_bench *b)
{
	hs_err err;
	hs_status st = hs_bench_start(b, &err);
	hs_engine *e = hs_bench_engine(b);
	/* the report after the start: the RT thread's own set-up (SCHED_FIFO,
	 * affinity) is known only once it has run */
	if (e && !w->quiet)
		hs_cli_rt_report(w->cmd, e, &hs_bench_cfg_get(b)->engine);
	if (st)
		fprintf(stderr, "hilsim %s: %s\n", w->cmd, err.msg);
	return st == HS_OK;
}

hs_status hs_cli_bench_run(hs_cli_bench *w, hs_bench *b, uint64_t cycles, hs_err *err)
{
	atomic_store(&g_bench, b);
	struct sigaction sa = {.sa_handler = on_bench_signal}, old_int, old_term;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, &old_int);
	sigaction(SIGTERM, &sa, &old_term);
	hs_status st = hs_bench_run(b, cycles, err);
	sigaction(SIGINT, &old_int, NULL);
	sigaction(SIGTERM, &old_term, NULL);
	atomic_store(&g_bench, NULL);
	if (hs_bench_engine(b) && !w->quiet && w->tty)
		fprintf(stderr, "\r\033[K");
	return st;
}

static void row(FILE *f, const char *name, const hs_stats *s)
{
	if (s->n == 0) {
		fprintf(f, "  %-13s (no samples)\n", name);
		return;
	}
	fprintf(f, "  %-13s %9.1f %9.1f %9.0f %9.0f %9.0f %9.1f\n", name, (double)s->min_ns / 1e3,
		hs_stats_avg_ns(s) / 1e3, (double)hs_stats_quantile_ns(s, 0.5) / 1e3,
		(double)hs_stats_quantile_ns(s, 0.99) / 1e3,
		(double)hs_stats_quantile_ns(s, 0.999) / 1e3, (double)s->max_ns / 1e3);
}

void hs_cli_summary(FILE *f, const char *cmd, hs_engine *e, const hs_engine_cfg *cfg)
{
	hs_engine_counts c;
	hs_engine_counts_get(e, &c);
	const hs_engine_stats *s = hs_engine_stats_get(e);
	long minflt, majflt;
	hs_engine_page_faults(e, &minflt, &majflt);
	/* what really happened, not what was asked for */
	const hs_rt_report *r = hs_engine_rt_report(e);
	fprintf(f, "%s: %" PRIu64 " cycles of %.0f us, wake %s, ", cmd, c.cycles,
		(double)cfg->period_ns / 1e3, hs_wake_mode_name(cfg->wake));
	if (cfg->priority && r->fifo_ok)
		fprintf(f, "SCHED_FIFO %d", cfg->priority);
	else if (cfg->priority)
		fprintf(f, "SCHED_OTHER (SCHED_FIFO %d was refused)", cfg->priority);
	else
		fprintf(f, "SCHED_OTHER");
	if (cfg->cpu >= 0)
		fprintf(f, r->affinity_ok ? ", CPU %d" : ", any CPU (CPU %d was refused)",
			cfg->cpu);
	fprintf(f, "\n  %-13s %9s %9s %9s %9s %9s %9s   (us; percentiles to 1 us)\n", "", "min",
		"avg", "p50", "p99", "p99.9", "max");
	row(f, "wake latency", &s->wake_latency);
	row(f, "compute", &s->compute);
	row(f, "slack", &s->slack);
	fprintf(f,
		"  overruns %" PRIu64 " (policy %s; %" PRIu64 " more in the %" PRIu64
		"-cycle grace), missed %" PRIu64 ", stale %" PRIu64
		", timing records dropped %" PRIu64
		"\n  page faults after warm-up: %ld minor, %ld major; latencies over the %zu us "
		"histogram: %" PRIu64 "\n",
		c.overruns, hs_overrun_policy_name(cfg->policy), c.grace_overruns,
		cfg->grace_cycles, c.missed, c.stale, c.ring_dropped, minflt, majflt,
		cfg->hist_bins, s->wake_latency.overflow);
	if (c.safe_state)
		fprintf(f, "  STOPPED: an overrun entered the safe state (--overrun stop)\n");
}
