/* hilsim latency: the machine's real-time floor, measured by the engine
 * with an empty step. Flags follow cyclictest so the two can be swapped. */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "cli_rt.h"

static void usage(FILE *f)
{
	fprintf(f,
		"usage: hilsim latency [OPTIONS]\n\n"
		"Runs the real-time engine with an empty step and reports wake latency\n"
		"(actual wake - deadline), compute time and slack: the floor any plant run\n"
		"on this machine stands on. Flags follow cyclictest's.\n\n"
		"options:\n"
		"  -i, --interval US    period in us, 20 .. 1000000 (default 1000)\n"
		"  -l, --loops N        stop after N cycles (default: run until -D or Ctrl-C)\n"
		"  -D, --duration T     stop after T: seconds, or with suffix s, m, h, d\n"
		"  -q, --quiet          no status line; only the summary at the end\n"
		"      --json FILE      write the results as JSON ('-' for stdout)\n"
		"  -h, --help           this text\n\n" HS_RT_HELP
		"\nWith --histogram the histogram's non-empty bins are printed after the summary.\n"
		"exit codes: 0 ok, 1 runtime failure (or --overrun stop fired), 2 usage or\n"
		"real-time set-up refused (--require-rt)\n");
}

static bool parse_duration(const char *s, double *out_s)
{
	char *end;
	double v = strtod(s, &end);
	double mul = 1.0;
	if (end == s || v < 0)
		return false;
	if (*end == 's' || *end == '\0')
		mul = 1.0;
	else if (*end == 'm')
		mul = 60.0;
	else if (*end == 'h')
		mul = 3600.0;
	else if (*end == 'd')
		mul = 86400.0;
	else
		return false;
	if (*end && end[1] != '\0')
		return false;
	/* finite and at most 1e9 s (about 31 years): the cycle count must fit */
	if (!isfinite(v * mul) || v * mul > 1e9)
		return false;
	*out_s = v * mul;
	return true;
}

static bool empty_step(void *user, const hs_cycle *c)
{
	(void)user;
	(void)c;
	return true;
}

static void json_stats(FILE *f, const char *name, const hs_stats *s, bool last)
{
	fprintf(
	    f,
	    "  \"%s\": {\"min_us\": %.3f, \"avg_us\": %.3f, \"p50_us\": %.0f, \"p99_us\": %.0f, "
	    "\"p999_us\": %.0f, \"max_us\": %.3f}%s\n",
	    name, s->n ? (double)s->min_ns / 1e3 : 0.0, hs_stats_avg_ns(s) / 1e3,
	    (double)hs_stats_quantile_ns(s, 0.5) / 1e3, (double)hs_stats_quantile_ns(s, 0.99) / 1e3,
	    (double)hs_stats_quantile_ns(s, 0.999) / 1e3, s->n ? (double)s->max_ns / 1e3 : 0.0,
	    last ? "" : ",");
}

static int write_json(const char *path, hs_engine *e, const hs_engine_cfg *cfg)
{
	FILE *f = strcmp(path, "-") == 0 ? stdout : fopen(path, "w");
	if (!f) {
		fprintf(stderr, "hilsim latency: --json %s: cannot open for writing: %s\n", path,
			strerror(errno));
		return HS_EXIT_FAIL;
	}
	hs_engine_counts c;
	hs_engine_counts_get(e, &c);
	const hs_engine_stats *st = hs_engine_stats_get(e);
	const hs_stats *w = &st->wake_latency;
	long minflt, majflt;
	hs_engine_page_faults(e, &minflt, &majflt);
	const hs_rt_report *rr = hs_engine_rt_report(e);
	fprintf(f,
		"{\n  \"interval_us\": %.3f,\n  \"wake\": \"%s\",\n  \"priority\": %d,\n"
		"  \"priority_in_force\": %d,\n  \"policy_in_force\": \"%s\",\n",
		(double)cfg->period_ns / 1e3, hs_wake_mode_name(cfg->wake), cfg->priority,
		rr->fifo_ok ? cfg->priority : 0, rr->fifo_ok ? "SCHED_FIFO" : "SCHED_OTHER");
	fprintf(f,
		"  \"cycles\": %" PRIu64 ",\n  \"overruns\": %" PRIu64 ",\n  \"missed\": %" PRIu64
		",\n  \"records_dropped\": %" PRIu64 ",\n  \"minor_faults\": %ld,\n"
		"  \"major_faults\": %ld,\n",
		c.cycles, c.overruns, c.missed, c.ring_dropped, minflt, majflt);
	fprintf(
	    f,
	    "  \"min_us\": %.3f,\n  \"avg_us\": %.3f,\n  \"p50_us\": %.0f,\n  \"p99_us\": %.0f,\n"
	    "  \"p999_us\": %.0f,\n  \"max_us\": %.3f,\n",
	    w->n ? (double)w->min_ns / 1e3 : 0.0, hs_stats_avg_ns(w) / 1e3,
	    (double)hs_stats_quantile_ns(w, 0.5) / 1e3, (double)hs_stats_quantile_ns(w, 0.99) / 1e3,
	    (double)hs_stats_quantile_ns(w, 0.999) / 1e3, w->n ? (double)w->max_ns / 1e3 : 0.0);
	size_t last = 0;
	for (size_t k = 0; k < w->n_bins; k++)
		if (w->bins[k])
			last = k + 1;
	fprintf(f, "  \"histogram\": {\"bin_us\": 1, \"overflow\": %" PRIu64 ", \"counts\": [",
		w->overflow);
	for (size_t k = 0; k < last; k++)
		fprintf(f, "%s%" PRIu64, k ? ", " : "", w->bins[k]);
	fprintf(f, "]},\n");
	json_stats(f, "compute", &st->compute, false);
	json_stats(f, "slack", &st->slack, true);
	fprintf(f, "}\n");
	int bad = ferror(f);
	if (f != stdout)
		bad |= fclose(f);
	if (bad) {
		fprintf(stderr, "hilsim latency: --json %s: write failed\n", path);
		return HS_EXIT_FAIL;
	}
	return HS_EXIT_OK;
}

int hs_cmd_latency(int argc, char **argv)
{
	enum { O_JSON = 300, O_HELP };
	static const struct option longs[] = {{"interval", required_argument, 0, 'i'},
					      {"loops", required_argument, 0, 'l'},
					      {"duration", required_argument, 0, 'D'},
					      {"quiet", no_argument, 0, 'q'},
					      {"json", required_argument, 0, O_JSON},
					      {"help", no_argument, 0, O_HELP},
					      HS_RT_LONG_OPTIONS,
					      {0, 0, 0, 0}};
	hs_engine_cfg cfg;
	hs_engine_cfg_defaults(&cfg);
	const char *json = NULL;
	bool quiet = false, histogram = false;
	double duration_s = 0.0;
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "i:l:D:qp:a:m", longs, NULL)) != -1) {
		switch (c) {
		case 'i':
			if (!hs_opt_u64("latency", "--interval", optarg, 20, 1000000, &u))
				return hs_usage_error("latency");
			cfg.period_ns = (int64_t)u * 1000;
			break;
		case 'l':
			if (!hs_opt_u64("latency", "--loops", optarg, 0, UINT64_MAX, &cfg.cycles))
				return hs_usage_error("latency");
			break;
		case 'D':
			if (!parse_duration(optarg, &duration_s)) {
				fprintf(stderr,
					"hilsim latency: --duration '%s': seconds up to 1e9, or N "
					"with s, m, "
					"h or d\n",
					optarg);
				return hs_usage_error("latency");
			}
			break;
		case 'q': quiet = true; break;
		case O_JSON: json = optarg; break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: {
			int r = hs_cli_rt_option("latency", c, optarg, &cfg);
			if (r == 1) {
				histogram |= c == HS_OPT_HIST;
				break;
			}
			return hs_usage_error("latency");
		}
		}
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim latency: unexpected argument '%s'\n", argv[optind]);
		return hs_usage_error("latency");
	}
	if (!hs_cli_rt_finish("latency", &cfg))
		return hs_usage_error("latency");
	if (duration_s > 0.0) {
		uint64_t by_time = (uint64_t)(duration_s * 1e9 / (double)cfg.period_ns);
		if (cfg.cycles == 0 || by_time < cfg.cycles)
			cfg.cycles = by_time ? by_time : 1;
	}

	/* as cyclictest: a late wake-up is measured, never skipped, so -l N
	 * loops are N cycles measured (the engine's cycles count deadlines) */
	cfg.catch_up = true;
	hs_engine_ops ops = {.step = empty_step};
	hs_engine *e;
	hs_err err;
	if (hs_engine_new(&cfg, &ops, &e, &err)) {
		fprintf(stderr, "hilsim latency: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	/* the report after the start: the RT thread's own set-up (SCHED_FIFO,
	 * affinity) is known only once it has run */
	hs_status start_st = hs_engine_start(e, &err);
	if (!quiet)
		hs_cli_rt_report("latency", e, &cfg);
	if (start_st) {
		fprintf(stderr, "hilsim latency: %s\n", err.msg);
		hs_engine_free(e);
		return HS_EXIT_USAGE;
	}
	hs_monitor m = {.cmd = "latency", .quiet = quiet};
	hs_cli_monitor(e, &m);
	hs_status st = hs_engine_join(e);
	FILE *out = json && strcmp(json, "-") == 0 ? stderr : stdout;
	hs_cli_summary(out, "hilsim latency", e, &cfg);
	if (histogram) {
		const hs_stats *w = &hs_engine_stats_get(e)->wake_latency;
		fprintf(out, "# histogram of wake latency: us count\n");
		for (size_t k = 0; k < w->n_bins; k++)
			if (w->bins[k])
				fprintf(out, "%06zu %" PRIu64 "\n", k, w->bins[k]);
		fprintf(out, "# overflow (>= %zu us) %" PRIu64 "\n", w->n_bins, w->overflow);
	}
	int rc = st == HS_OK ? HS_EXIT_OK : HS_EXIT_FAIL;
	if (json && write_json(json, e, &cfg) != HS_EXIT_OK)
		rc = HS_EXIT_FAIL;
	hs_engine_free(e);
	return rc;
}
