/* hilsim campaign: expand a plan into runs, run them on an engine (local
 * fork pool, GNU parallel, Slurm), resume, and report. The running is the
 * library's (hilsim/campaign_run.h: one supervisor every engine runs, one
 * child per run, a wall-time limit, a crash turned into a result); this
 * file parses, prints the progress and stops on a signal. */
#include <getopt.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/hs_parse.h"
#include "cli.h"
#include "hilsim/campaign_run.h"

static void usage(FILE *f)
{
	fprintf(
	    f,
	    "usage: hilsim campaign expand PLAN.ini            (runs.tsv on stdout)\n"
	    "       hilsim campaign run PLAN.ini|RUNS.tsv -o OUT [OPTIONS]\n"
	    "       hilsim campaign run1 -o OUT [--timeout S] [--trace] RUNS.tsv ID...\n"
	    "       hilsim campaign report OUT\n\n"
	    "A campaign is scenarios times grids times seeded random draws (docs/campaigns.md).\n"
	    "expand numbers the runs, one line each: ID, scenario, seed, overrides (as\n"
	    "hilsim test --set). run runs every run not yet done (it resumes), each in its\n"
	    "own process under a wall-time limit, writing OUT/ID/result.json and junit.xml,\n"
	    "then reports. report merges: OUT/report/junit.xml, summary.md, pass rates with\n"
	    "Wilson 95 %% intervals per scenario, fault kind and parameter, plots, and the\n"
	    "command that re-runs each failure.\n\n"
	    "run options:\n"
	    "  -o, --out DIR        the campaign folder (required)\n"
	    "  -j, --jobs N         runs at a time (default: the CPUs)\n"
	    "      --engine E       local (default: a fork pool), parallel (GNU parallel,\n"
	    "                       --joblog, --resume-failed) or slurm (a job array,\n"
	    "                       sbatch --wait)\n"
	    "      --timeout S      a run's wall-time limit (default: the plan's run_timeout_s,\n"
	    "                       else 120)\n"
	    "      --slurm-chunk N  runs per Slurm array task (default 25)\n"
	    "      --trace          keep each run's trace.csv (default: results only)\n"
	    "      --rerun inconclusive\n"
	    "                       run again the runs whose verdict was inconclusive (host):\n"
	    "                       their host did not keep time (the old result is kept as\n"
	    "                       result.json.inconclusive)\n"
	    "  -q, --quiet          no progress line (the opening line stays)\n"
	    "  -h, --help           this text\n\n"
	    "Inconclusive runs are counted apart and left out of the rates and intervals.\n"
	    "exit codes: 0 every run passed, 1 a run failed or broke, 2 usage or a bad plan,\n"
	    "3 no run failed, but some were inconclusive (host)\n");
}

/* ---- what the library says ---- */

static void on_note(void *ctx, const char *msg)
{
	(void)ctx;
	fprintf(stderr, "hilsim campaign: %s\n", msg);
}

/* The progress line: in place on a terminal twice a second, else a line
 * every 5 s; the last always. */
static void on_progress(void *ctx, const hs_campaign_progress *p)
{
	static double shown;
	bool quiet = *(const bool *)ctx, tty = isatty(STDERR_FILENO);
	double now = hs_now_s();
	if (quiet || (!p->end && now - shown < (tty ? 0.5 : 5.0)))
		return;
	shown = now;
	double rate = p->done / fmax(p->elapsed_s, 1e-9);
	char eta[48] = ", ETA: after the first run"; /* no rate to go by yet */
	if (p->end)
		snprintf(eta, sizeof eta, " in %.0f s", p->elapsed_s);
	else if (p->done > 0)
		snprintf(eta, sizeof eta, ", ETA %.0f s", (double)(p->total - p->done) / rate);
	fprintf(stderr, "%scampaign: %zu/%zu done, %zu failed, %.1f runs/s%s%s",
		tty ? "\r\033[K" : "", p->done, p->total, p->failed, rate, eta,
		tty && !p->end ? "" : "\n");
}

static void on_stop(int sig)
{
	(void)sig;
	hs_campaign_stop();
}

/* ---- sub-commands ---- */

static int cmd_expand(int argc, char **argv)
{
	if (argc != 2 || !hs_ends_with(argv[1], ".ini")) {
		fprintf(stderr, "hilsim campaign expand: one PLAN.ini\n");
		return HS_EXIT_USAGE;
	}
	hs_manifest m;
	hs_err err;
	if (hs_manifest_load(argv[1], &m, &err)) {
		fprintf(stderr, "hilsim campaign: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	char line[4096];
	for (size_t k = 0; k < m.n; k++)
		if (hs_run_line_format(&m.run[k], line, sizeof line))
			printf("%s\n", line);
	hs_manifest_free(&m);
	return HS_EXIT_OK;
}

typedef struct campaign_opts {
	hs_campaign_opts lib;
	bool quiet;
	char runner[PATH_MAX + 8];
} campaign_opts;

static int parse_run(int argc, char **argv, campaign_opts *o, const char *cmd)
{
	enum { O_ENGINE = 300, O_TIMEOUT, O_CHUNK, O_TRACE, O_RERUN, O_HELP };
	static const struct option longs[] = {{"out", required_argument, 0, 'o'},
					      {"jobs", required_argument, 0, 'j'},
					      {"engine", required_argument, 0, O_ENGINE},
					      {"timeout", required_argument, 0, O_TIMEOUT},
					      {"slurm-chunk", required_argument, 0, O_CHUNK},
					      {"trace", no_argument, 0, O_TRACE},
					      {"rerun", required_argument, 0, O_RERUN},
					      {"quiet", no_argument, 0, 'q'},
					      {"help", no_argument, 0, O_HELP},
					      {0, 0, 0, 0}};
	hs_campaign_opts *l = &o->lib;
	hs_campaign_opts_defaults(l);
	o->quiet = false;
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:j:q", longs, NULL)) != -1) {
		switch (c) {
		case 'o': l->out = optarg; break;
		case 'j':
			if (!hs_opt_u64(cmd, "--jobs", optarg, 1, 1024, &u))
				return -1;
			l->jobs = (unsigned)u;
			break;
		case O_ENGINE:
			if (hs_campaign_engine_from_name(optarg, &l->engine)) {
				fprintf(stderr,
					"hilsim %s: --engine '%s': must be local, parallel or "
					"slurm\n",
					cmd, optarg);
				return -1;
			}
			break;
		case O_TIMEOUT:
			if (!hs_opt_double(cmd, "--timeout", optarg, 0.01, 1e6, &l->timeout_s))
				return -1;
			break;
		case O_CHUNK:
			if (!hs_opt_u64(cmd, "--slurm-chunk", optarg, 1, 100000, &u))
				return -1;
			l->chunk = (unsigned)u;
			break;
		case O_TRACE: l->trace = true; break;
		case O_RERUN:
			if (strcmp(optarg, "inconclusive") != 0) {
				fprintf(stderr,
					"hilsim %s: --rerun '%s': the one kind of run to run again "
					"is 'inconclusive'\n",
					cmd, optarg);
				return -1;
			}
			l->rerun_inconclusive = true;
			break;
		case 'q': o->quiet = true; break;
		case O_HELP: usage(stdout); return 1;
		default: return -1;
		}
	}
	if (!l->out) {
		fprintf(stderr, "hilsim %s: -o OUT is required\n", cmd);
		return -1;
	}
	bool root = geteuid() == 0; /* SCHED_FIFO and locked memory when it can */
	l->rt_priority = root ? 80 : 0;
	l->lock_memory = root;
	char dir[PATH_MAX];
	if (hs_exe_dir(dir, sizeof dir))
		snprintf(o->runner, sizeof o->runner, "%s/hilsim", dir);
	l->runner = o->runner;
	l->note = on_note;
	l->progress = on_progress;
	l->ctx = &o->quiet;
	return 0;
}

/* run and run1: the options, then the manifest named first, with
 * min_args..max_args words after the options. Returns -1 (go on), or the
 * exit code (help, usage). */
static int run_setup(int argc, char **argv, const char *cmd, int min_args, int max_args,
		     const char *what, campaign_opts *o, hs_manifest *m)
{
	int rc = parse_run(argc, argv, o, cmd);
	if (rc)
		return rc > 0 ? HS_EXIT_OK : HS_EXIT_USAGE;
	if (argc - optind < min_args || argc - optind > max_args) {
		fprintf(stderr, "hilsim %s: %s\n", cmd, what);
		return HS_EXIT_USAGE;
	}
	hs_err err;
	if (hs_manifest_load(argv[optind], m, &err)) {
		fprintf(stderr, "hilsim campaign: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	struct sigaction sa = {.sa_handler = on_stop};
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	return -1;
}

static int cmd_run(int argc, char **argv)
{
	campaign_opts o;
	hs_manifest m;
	int rc = run_setup(argc, argv, "campaign run", 1, 1, "one PLAN.ini or RUNS.tsv", &o, &m);
	if (rc >= 0)
		return rc;
	hs_campaign_outcome out;
	hs_err err;
	hs_status st = hs_campaign_run(&m, &o.lib, &out, &err);
	hs_manifest_free(&m);
	if (st) {
		fprintf(stderr, "hilsim campaign: %s\n", err.msg);
		return st == HS_ERR_INVALID ? HS_EXIT_USAGE : HS_EXIT_FAIL;
	}
	if (out.stopped || out.missing) {
		fprintf(stderr,
			"hilsim campaign: %s: %zu runs not done; run the same command again to "
			"resume\n",
			out.stopped ? "stopped" : "incomplete", out.missing);
		return HS_EXIT_FAIL;
	}
	return campaign_report(o.lib.out);
}

static int cmd_run1(int argc, char **argv)
{
	campaign_opts o;
	hs_manifest m;
	int rc =
	    run_setup(argc, argv, "campaign run1", 2, argc, "RUNS.tsv and at least one ID", &o, &m);
	if (rc >= 0)
		return rc;
	o.quiet = true;
	const hs_run_line **these = calloc((size_t)argc, sizeof *these);
	size_t n = 0;
	for (int k = optind + 1; these && k < argc; k++) {
		uint64_t id;
		const hs_run_line *r =
		    hs_parse_u64(argv[k], UINT64_MAX, &id) ? NULL : hs_manifest_find(&m, id);
		if (!r) {
			fprintf(stderr, "hilsim campaign run1: no run '%s' in %s\n", argv[k],
				argv[optind]);
			free(these);
			hs_manifest_free(&m);
			return HS_EXIT_USAGE;
		}
		these[n++] = r;
	}
	bool ok = these && hs_campaign_run_these(&m, these, n, &o.lib);
	free(these);
	hs_manifest_free(&m);
	return ok ? HS_EXIT_OK : HS_EXIT_FAIL;
}

int hs_cmd_campaign(int argc, char **argv)
{
	if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
		usage(argc < 2 ? stderr : stdout);
		return argc < 2 ? HS_EXIT_USAGE : HS_EXIT_OK;
	}
	for (int k = 2; k < argc; k++)
		if (!strcmp(argv[k], "--help") || !strcmp(argv[k], "-h")) {
			usage(stdout);
			return HS_EXIT_OK;
		}
	if (!strcmp(argv[1], "expand"))
		return cmd_expand(argc - 1, argv + 1);
	if (!strcmp(argv[1], "run"))
		return cmd_run(argc - 1, argv + 1);
	if (!strcmp(argv[1], "run1"))
		return cmd_run1(argc - 1, argv + 1);
	if (!strcmp(argv[1], "report")) {
		if (argc != 3) {
			fprintf(stderr, "hilsim campaign report: one OUT folder\n");
			return HS_EXIT_USAGE;
		}
		return campaign_report(argv[2]);
	}
	fprintf(stderr, "hilsim campaign: '%s': expand, run, run1 or report\n", argv[1]);
	return HS_EXIT_USAGE;
}
