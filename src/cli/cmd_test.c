/* hilsim test: run scenarios against an ECU, judge them, report. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_csv.h"
#include "cli.h"
#include "cli_rt.h"
#include "hilsim/config.h"
#include "hilsim/engine.h"
#include "hilsim/scenario.h"

#define RPM_PER_RAD_S (60.0 / 6.283185307179586)

static void usage(FILE *f)
{
	fprintf(f,
		"usage: hilsim test [OPTIONS] SCENARIO.ini...\n\n"
		"Runs each scenario: starts hilsim's plant with the scenario's faults and\n"
		"events, the ECU it names, in lockstep or real time as it says, then judges\n"
		"its assertions on the recorded trace. Per scenario, OUT/NAME/ holds\n"
		"trace.csv, ecu.csv, plot.png (fault windows shaded, limits drawn) and\n"
		"summary.txt.\n\n"
		"options:\n"
		"  -o, --out DIR      output folder (default test-out)\n"
		"      --junit FILE   JUnit XML for all scenarios (one testcase per assertion)\n"
		"      --list         the fault, event and assertion kinds with their parameters\n"
		"      --no-plot      skip the PNG plots\n"
		"  -q, --quiet        only the verdicts\n"
		"      --help         this text\n\n"
		"exit codes: 0 every assertion passed, 1 an assertion failed or a run broke,\n"
		"2 usage or a malformed scenario (the message names file, line and key)\n");
}

typedef struct result {
	char scenario[64], name[64], kind[32], detail[256];
	bool pass, error;
	double seconds;
} result;

typedef struct report {
	result *r;
	size_t n, cap;
} report;

static void add(report *rep, const char *scn, const char *name, const char *kind, bool pass,
		bool error, const char *detail, double secs)
{
	if (rep->n == rep->cap) {
		rep->cap = rep->cap ? 2 * rep->cap : 32;
		rep->r = realloc(rep->r, rep->cap * sizeof *rep->r);
	}
	result *r = &rep->r[rep->n++];
	snprintf(r->scenario, sizeof r->scenario, "%s", scn);
	snprintf(r->name, sizeof r->name, "%s", name);
	snprintf(r->kind, sizeof r->kind, "%s", kind);
	snprintf(r->detail, sizeof r->detail, "%s", detail);
	r->pass = pass;
	r->error = error;
	r->seconds = secs;
}

static void xml_escaped(FILE *f, const char *s)
{
	for (; *s; s++) {
		switch (*s) {
		case '<': fputs("&lt;", f); break;
		case '>': fputs("&gt;", f); break;
		case '&': fputs("&amp;", f); break;
		case '"': fputs("&quot;", f); break;
		default: fputc(*s, f);
		}
	}
}

static int write_junit(const char *path, const report *rep)
{
	FILE *f = fopen(path, "w");
	if (!f) {
		fprintf(stderr, "hilsim test: --junit %s: cannot open\n", path);
		return -1;
	}
	size_t fails = 0, errors = 0;
	for (size_t k = 0; k < rep->n; k++) {
		fails += !rep->r[k].pass && !rep->r[k].error;
		errors += rep->r[k].error;
	}
	fprintf(f, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"hilsim\" tests=\"%zu\" "
		   "failures=\"%zu\" errors=\"%zu\">\n",
		rep->n, fails, errors);
	for (size_t k = 0; k < rep->n;) {
		size_t j = k, sf = 0, se = 0;
		while (j < rep->n && !strcmp(rep->r[j].scenario, rep->r[k].scenario)) {
			sf += !rep->r[j].pass && !rep->r[j].error;
			se += rep->r[j].error;
			j++;
		}
		fprintf(f, "  <testsuite name=\"");
		xml_escaped(f, rep->r[k].scenario);
		fprintf(f, "\" tests=\"%zu\" failures=\"%zu\" errors=\"%zu\">\n", j - k, sf, se);
		for (size_t i = k; i < j; i++) {
			const result *r = &rep->r[i];
			fprintf(f, "    <testcase classname=\"");
			xml_escaped(f, r->scenario);
			fprintf(f, "\" name=\"");
			xml_escaped(f, r->name);
			fprintf(f, "\" time=\"%.3f\">", r->seconds);
			if (!r->pass) {
				fprintf(f, "\n      <%s type=\"%s\" message=\"", r->error ? "error" : "failure", r->kind);
				xml_escaped(f, r->detail);
				fprintf(f, "\">");
				xml_escaped(f, r->detail);
				fprintf(f, "</%s>\n    ", r->error ? "error" : "failure");
			} else {
				fprintf(f, "\n      <system-out>");
				xml_escaped(f, r->detail);
				fprintf(f, "</system-out>\n    ");
			}
			fprintf(f, "</testcase>\n");
		}
		fprintf(f, "  </testsuite>\n");
		k = j;
	}
	fprintf(f, "</testsuites>\n");
	return fclose(f);
}

/* ---- one run ---- */

typedef struct lockstep_job {
	hs_hil *h;
	uint64_t steps;
	FILE *trace;
	volatile int stop;
	volatile int done;
} lockstep_job;

static void *lockstep_main(void *arg)
{
	lockstep_job *j = arg;
	hs_hil_lockstep(j->h, &j->stop, j->steps, 3000, j->trace);
	j->done = 1;
	return NULL;
}

static pid_t spawn_ecu(const hs_scenario *s, unsigned port, const char *ecu_log)
{
	char dir[PATH_MAX], ecu[PATH_MAX + 16], link[64], per[32], dur[32];
	snprintf(link, sizeof link, "udp:127.0.0.1:%u", port);
	snprintf(per, sizeof per, "%.0f", s->period_s * 1e6);
	snprintf(dur, sizeof dur, "%.9g", s->duration_s);
	if (s->ecu == HS_ECU_EXTERNAL)
		return 0;
	pid_t pid = fork();
	if (pid != 0)
		return pid;
	if (s->ecu == HS_ECU_COMMAND) {
		/* {link}, {port}, {period_us}, {duration_s} are filled in */
		char cmd[2048] = "";
		for (const char *p = s->ecu_command; *p;) {
			const char *val = NULL;
			size_t skip = 0;
			if (!strncmp(p, "{link}", 6)) val = link, skip = 6;
			else if (!strncmp(p, "{port}", 6)) { static char b[16]; snprintf(b, 16, "%u", port); val = b; skip = 6; }
			else if (!strncmp(p, "{period_us}", 11)) val = per, skip = 11;
			else if (!strncmp(p, "{duration_s}", 12)) val = dur, skip = 12;
			size_t l = strlen(cmd);
			if (val) {
				snprintf(cmd + l, sizeof cmd - l, "%s", val);
				p += skip;
			} else if (l + 1 < sizeof cmd) {
				cmd[l] = *p++;
				cmd[l + 1] = '\0';
			} else {
				p++;
			}
		}
		if (chdir(s->dir) != 0)
			_exit(127);
		execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
		_exit(127);
	}
	if (!hs_cli_exe_dir(dir, sizeof dir))
		_exit(127);
	snprintf(ecu, sizeof ecu, "%s/hilsim-ecu", dir);
	char *argv[64];
	int n = 0;
	char args[512];
	argv[n++] = ecu;
	argv[n++] = "-q";
	argv[n++] = "--link";
	argv[n++] = link;
	argv[n++] = "--period";
	argv[n++] = per;
	argv[n++] = "--setpoint";
	argv[n++] = (char *)s->setpoint;
	argv[n++] = "--duration";
	argv[n++] = dur;
	argv[n++] = "--log";
	argv[n++] = (char *)ecu_log;
	if (!s->realtime) {
		argv[n++] = "--lockstep";
		argv[n++] = "--timeout-ms";
		argv[n++] = "20";
	}
	snprintf(args, sizeof args, "%s", s->ecu_args);
	for (char *save, *tok = strtok_r(args, " ", &save); tok && n < 62; tok = strtok_r(NULL, " ", &save))
		argv[n++] = tok;
	argv[n] = NULL;
	execv(ecu, argv);
	fprintf(stderr, "hilsim test: cannot run %s: %s\n", ecu, strerror(errno));
	_exit(127);
}

static int wait_child(pid_t pid, double timeout_s)
{
	if (pid <= 0)
		return 0;
	double until = hs_now_s() + timeout_s;
	int status;
	struct timespec nap = {0, 10 * 1000 * 1000};
	while (waitpid(pid, &status, WNOHANG) == 0) {
		if (hs_now_s() > until) {
			kill(pid, SIGKILL);
			waitpid(pid, &status, 0);
			return -1;
		}
		nanosleep(&nap, NULL);
	}
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static void plot(const char *dir, const hs_scenario *s, double offset)
{
	char script[PATH_MAX + 16], cmd[PATH_MAX + 64];
	snprintf(script, sizeof script, "%s/plot.gp", dir);
	FILE *f = fopen(script, "w");
	if (!f)
		return;
	fprintf(f, "set terminal pngcairo size 1100,900 font ',10'\nset output '%s/plot.png'\n"
		   "set datafile separator ','\nset grid\nset key top right\n",
		dir);
	/* fault windows, shaded on every panel, labelled on the first */
	for (int k = 0; k < s->n_faults; k++) {
		const hs_fault *fl = &s->fault[k];
		double t1 = isinf(fl->duration_s) ? s->duration_s : fl->at_s + fl->duration_s;
		fprintf(f, "set object %d rect from %g, graph 0 to %g, graph 1 fc rgb '#%06x' fs transparent "
			   "solid 0.18 noborder behind\n",
			k + 1, fl->at_s, t1, (unsigned)(0xd04040 + 0x102030 * (unsigned)k) & 0xffffff);
		fprintf(f, "set label %d '%s' at %g, graph 0.95 left font ',8'\n", k + 1, fl->name, fl->at_s);
	}
	fprintf(f, "set multiplot layout 3,1 title '%s: speed, duty, current (faults shaded)'\n", s->name);
	fprintf(f, "set ylabel 'speed (rpm)'\n");
	hs_profile sp;
	hs_err perr;
	bool have_sp = hs_profile_parse(s->setpoint, &sp, &perr) == HS_OK;
	int arrow = 1;
	for (int k = 0; k < s->n_asserts; k++) { /* limits and bands as lines */
		const hs_assertion *a = &s->assertion[k];
		if (a->kind == HS_A_SETTLING && have_sp) {
			for (size_t j = 1; j < sp.n; j++) {
				if (fabs(sp.t_s[j] - a->step_at_s) > 1e-6)
					continue;
				double from = sp.value[j - 1], to = sp.value[j];
				double band = a->band_pct / 100.0 * fabs(to - from);
				double t0 = a->step_at_s + offset;
				double t1 = (j + 1 < sp.n ? sp.t_s[j + 1] : s->duration_s) + offset;
				if (a->to_s < t1 - offset)
					t1 = a->to_s + offset;
				for (int side = -1; side <= 1; side += 2)
					fprintf(f, "set arrow %d from %g, first %g to %g, first %g nohead dt 2 lc rgb "
						   "'#208020'\n",
						arrow++, t0, to + side * band, t1, to + side * band);
			}
		}
	}
	if (have_sp)
		hs_profile_free(&sp);
	fprintf(f, "plot '%s/trace.csv' every ::1 using 1:($7*60/(2*pi)) with lines lw 1.5 title 'speed', "
		   "'%s/ecu.csv' every ::1 using ($1+%.6f):3 with lines dt 2 title 'setpoint'",
		dir, dir, offset);
	/* limits as constant lines, so that the autoscaled range shows them */
	for (int k = 0; k < s->n_asserts; k++)
		if (s->assertion[k].kind == HS_A_MAX_SPEED)
			fprintf(f, ", %g with lines dt 3 lc rgb 'red' title 'limit %s'", s->assertion[k].max,
				s->assertion[k].name);
	fprintf(f, "\n");
	fprintf(f, "unset arrow\nunset label\nset ylabel 'duty'\nplot '%s/trace.csv' every ::1 using 1:3 with "
		   "lines title 'duty applied'\n",
		dir);
	fprintf(f, "set ylabel 'current (A)'\nset xlabel 'time (s)'\nplot '%s/trace.csv' every ::1 using "
		   "1:5 with lines title 'current'",
		dir);
	for (int k = 0; k < s->n_asserts; k++)
		if (s->assertion[k].kind == HS_A_MAX_CURRENT)
			fprintf(f, ", %g with lines dt 3 lc rgb 'red' title 'limit %s'", s->assertion[k].max,
				s->assertion[k].name);
	fprintf(f, "\nunset multiplot\n");
	fclose(f);
	snprintf(cmd, sizeof cmd, "gnuplot '%s' 2>/dev/null", script);
	if (system(cmd) != 0)
		fprintf(stderr, "hilsim test: gnuplot failed for %s\n", dir);
}

/* Runs scenario s; appends its results. Returns false if it could not run. */
static bool run_one(const hs_scenario *s, const char *out_root, bool quiet, bool no_plot,
		    report *rep)
{
	double t_start = hs_now_s();
	char dir[PATH_MAX], trace_path[PATH_MAX + 16], ecu_log[PATH_MAX + 16], msg[PATH_MAX + 1200];
	snprintf(dir, sizeof dir, "%s/%s", out_root, s->name);
	mkdir(out_root, 0755);
	mkdir(dir, 0755);
	snprintf(trace_path, sizeof trace_path, "%s/trace.csv", dir);
	snprintf(ecu_log, sizeof ecu_log, "%s/ecu.csv", dir);
	unlink(ecu_log);

	hs_err err;
	hs_hil_cfg cfg;
	hs_hil_cfg_defaults(&cfg);
	hs_link_spec spec;
	hs_link_cfg lcfg = {.n_axes = 1};
	hs_transport *t = NULL;
	hs_link *link = NULL;
	hs_faults *faults = NULL;
	hs_hil *h = NULL;
	hs_engine *e = NULL;
	FILE *trace = NULL;
	bool ok = false;
	if (hs_motor_load(s->motor, &cfg.motor, &err) ||
	    hs_faults_new(s, &cfg.motor, s->solver, s->period_s, &faults, &err) ||
	    hs_link_spec_parse(s->link, true, &spec, &err) || hs_transport_open_server(&spec, &t, &err) ||
	    hs_link_new(t, &lcfg, &link, &err)) {
		snprintf(msg, sizeof msg, "%s: %s", s->path, err.msg);
		if (!link)
			hs_transport_close(t);
		goto fail;
	}
	cfg.solver = s->solver;
	cfg.dt_s = s->period_s;
	cfg.watchdog_periods = s->watchdog;
	cfg.hooks = hs_faults_hooks(faults);
	if (hs_hil_new(&cfg, link, &h, &err)) {
		snprintf(msg, sizeof msg, "%s: %s", s->path, err.msg);
		hs_link_free(link);
		goto fail;
	}
	trace = fopen(trace_path, "w");
	if (!trace) {
		snprintf(msg, sizeof msg, "%s: cannot write", trace_path);
		goto fail;
	}
	fprintf(trace, "%s\n", HS_TRACE_HEADER);
	unsigned port = hs_transport_local_port(hs_link_transport(link));
	uint64_t steps = (uint64_t)llround(s->duration_s / s->period_s) + 1;
	hs_run_counts counts = {0};

	pid_t ecu = -1;
	if (s->realtime) {
		hs_engine_cfg ec;
		hs_engine_cfg_defaults(&ec);
		ec.period_ns = llround(s->period_s * 1e9);
		ec.cycles = steps + 20; /* a margin for the ECU to start */
		ec.policy = (hs_overrun_policy)s->overrun;
		if (geteuid() == 0) {
			ec.priority = 80;
			ec.lock_memory = true;
		}
		hs_engine_ops ops = hs_hil_engine_ops(h);
		if (hs_engine_new(&ec, &ops, &e, &err) || hs_engine_start(e, &err)) {
			snprintf(msg, sizeof msg, "%s: %s", s->path, err.msg);
			goto fail;
		}
		ecu = spawn_ecu(s, port, ecu_log);
		double shown = hs_now_s();
		while (hs_engine_running(e)) {
			hs_engine_drain(e, NULL, NULL);
			hs_hil_trace_drain(h, trace);
			if (!quiet && hs_now_s() - shown > (isatty(STDERR_FILENO) ? 0.5 : 5.0)) {
				shown = hs_now_s();
				hs_engine_counts c;
				hs_engine_counts_get(e, &c);
				fprintf(stderr, "%s%s: %3.0f%%%s", isatty(STDERR_FILENO) ? "\r" : "", s->name,
					100.0 * (double)c.cycles / (double)ec.cycles, isatty(STDERR_FILENO) ? "" : "\n");
			}
			struct timespec nap = {0, 5 * 1000 * 1000};
			nanosleep(&nap, NULL);
		}
		hs_engine_join(e);
		hs_hil_trace_drain(h, trace);
		hs_engine_counts c;
		hs_engine_counts_get(e, &c);
		counts.overruns = c.overruns;
		counts.missed = c.missed;
	} else {
		ecu = spawn_ecu(s, port, ecu_log);
		lockstep_job job = {.h = h, .steps = steps, .trace = trace};
		pthread_t th;
		pthread_create(&th, NULL, lockstep_main, &job);
		double shown = hs_now_s();
		while (!job.done) {
			if (ecu > 0 && waitpid(ecu, NULL, WNOHANG) == ecu) {
				ecu = -1; /* ended early: the loop times out on idle */
			}
			if (!quiet && hs_now_s() - shown > (isatty(STDERR_FILENO) ? 0.5 : 5.0)) {
				shown = hs_now_s();
				hs_hil_counts hc;
				hs_hil_counts_get(h, &hc);
				fprintf(stderr, "%s%s: %3.0f%% (t = %.2f of %.2f s)%s", isatty(STDERR_FILENO) ? "\r" : "",
					s->name, 100.0 * (double)hc.steps / (double)steps, (double)hc.steps * s->period_s,
					s->duration_s, isatty(STDERR_FILENO) ? "" : "\n");
			}
			struct timespec nap = {0, 5 * 1000 * 1000};
			nanosleep(&nap, NULL);
		}
		pthread_join(th, NULL);
	}
	if (!quiet && isatty(STDERR_FILENO))
		fprintf(stderr, "\r\033[K");
	int ecu_rc = wait_child(ecu, 10.0);
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	counts.timeouts = hc.timeouts;
	fclose(trace);
	trace = NULL;
	if (s->ecu != HS_ECU_EXTERNAL && ecu_rc != 0) {
		snprintf(msg, sizeof msg, "the ECU exited with %d", ecu_rc);
		goto fail;
	}

	/* the trace, and the setpoint in trace time */
	hs_csv tr;
	if (hs_csv_read(trace_path, &tr, &err)) {
		snprintf(msg, sizeof msg, "%s", err.msg);
		goto fail;
	}
	size_t n = tr.nrows;
	double *tt = malloc(n * sizeof *tt), *rpm = malloc(n * sizeof *rpm), *du = malloc(n * sizeof *du),
	       *cur = malloc(n * sizeof *cur);
	int ct = hs_csv_col(&tr, "t_s"), cw = hs_csv_col(&tr, "omega_rad_s"), cd = hs_csv_col(&tr, "duty"),
	    cc = hs_csv_col(&tr, "current_A");
	for (size_t r = 0; r < n; r++) {
		tt[r] = hs_csv_at(&tr, r, (size_t)ct);
		rpm[r] = hs_csv_at(&tr, r, (size_t)cw) * RPM_PER_RAD_S;
		du[r] = hs_csv_at(&tr, r, (size_t)cd);
		cur[r] = hs_csv_at(&tr, r, (size_t)cc);
	}
	hs_csv_free(&tr);
	double offset = 0.0, ecu_end;
	if (s->realtime && s->ecu == HS_ECU_REFERENCE)
		offset = hs_cli_ecu_offset(ecu_log, &ecu_end);
	hs_profile sp;
	hs_profile_parse(s->setpoint, &sp, &err);

	char sum_path[PATH_MAX + 16];
	snprintf(sum_path, sizeof sum_path, "%s/summary.txt", dir);
	FILE *sum = fopen(sum_path, "w");
	hs_fault_stats fs;
	hs_faults_stats(faults, &fs);
	if (sum) {
		fprintf(sum, "scenario %s (%s), %s, %" PRIu64 " steps of %g s, seed %" PRIu64 "\n", s->name, s->path,
			s->realtime ? "real time" : "lockstep", hc.steps, s->period_s, s->seed);
		for (int k = 0; k < s->n_faults; k++)
			fprintf(sum, "fault %s (%s) at %g s for %g s: active %" PRIu64 " steps\n", s->fault[k].name,
				hs_fault_kind_name(s->fault[k].kind), s->fault[k].at_s, s->fault[k].duration_s,
				fs.active_steps[k]);
		fprintf(sum, "replies dropped %" PRIu64 ", corrupted %" PRIu64 ", duplicated %" PRIu64
			     ", reordered %" PRIu64 "; encoder updates dropped %" PRIu64 "\n",
			fs.replies_dropped, fs.replies_corrupted, fs.replies_duplicated, fs.replies_reordered,
			fs.encoder_dropped);
		fprintf(sum, "overruns %" PRIu64 ", skipped cycles %" PRIu64 ", command timeouts %" PRIu64 "\n",
			counts.overruns, counts.missed, counts.timeouts);
	}
	double secs = hs_now_s() - t_start;
	int failed = 0;
	for (int k = 0; k < s->n_asserts; k++) {
		hs_assert_result ar;
		hs_assert_eval(s, &s->assertion[k], tt, rpm, du, cur, n, &sp, offset, &counts, &ar);
		add(rep, s->name, s->assertion[k].name, "assertion", ar.pass, false, ar.detail,
		    secs / s->n_asserts);
		failed += !ar.pass;
		if (sum)
			fprintf(sum, "%s %s: %s\n", ar.pass ? "PASS" : "FAIL", s->assertion[k].name, ar.detail);
		if (!quiet || !ar.pass)
			printf("  %s %s/%s: %s\n", ar.pass ? "PASS" : "FAIL", s->name, s->assertion[k].name, ar.detail);
	}
	if (s->n_asserts == 0)
		add(rep, s->name, "run", "run", true, false, "ran; no assertions", secs);
	if (sum)
		fclose(sum);
	hs_profile_free(&sp);
	if (!no_plot)
		plot(dir, s, offset);
	printf("%s %s (%.1f s, %d/%d assertions passed) -> %s/\n", failed ? "FAIL" : "PASS", s->name, secs,
	       s->n_asserts - failed, s->n_asserts, dir);
	free(tt), free(rpm), free(du), free(cur);
	ok = true;
	goto done;
fail:
	add(rep, s->name, "run", "run", false, true, msg, hs_now_s() - t_start);
	printf("ERROR %s: %s\n", s->name, msg);
done:
	if (trace)
		fclose(trace);
	hs_engine_free(e);
	hs_hil_free(h);
	hs_faults_free(faults);
	return ok;
}

int hs_cmd_test(int argc, char **argv)
{
	enum { O_JUNIT = 300, O_LIST, O_NOPLOT, O_HELP };
	static const struct option longs[] = {
		{"out", required_argument, 0, 'o'}, {"junit", required_argument, 0, O_JUNIT},
		{"list", no_argument, 0, O_LIST}, {"no-plot", no_argument, 0, O_NOPLOT},
		{"quiet", no_argument, 0, 'q'}, {"help", no_argument, 0, O_HELP}, {0, 0, 0, 0}};
	const char *out = "test-out", *junit = NULL;
	bool quiet = false, no_plot = false;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:q", longs, NULL)) != -1) {
		switch (c) {
		case 'o': out = optarg; break;
		case O_JUNIT: junit = optarg; break;
		case O_LIST: hs_scenario_list(stdout); return HS_EXIT_OK;
		case O_NOPLOT: no_plot = true; break;
		case 'q': quiet = true; break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("test");
		}
	}
	if (optind >= argc) {
		fprintf(stderr, "hilsim test: no scenario given\n");
		return hs_usage_error("test");
	}
	signal(SIGPIPE, SIG_IGN);
	report rep = {0};
	bool config_error = false;
	for (int k = optind; k < argc; k++) {
		hs_scenario s;
		hs_err err;
		if (hs_scenario_load(argv[k], &s, &err)) {
			fprintf(stderr, "hilsim test: %s\n", err.msg);
			add(&rep, argv[k], "load", "scenario", false, true, err.msg, 0.0);
			config_error = true;
			continue;
		}
		run_one(&s, out, quiet, no_plot, &rep);
		hs_scenario_free(&s);
	}
	size_t failed = 0;
	for (size_t k = 0; k < rep.n; k++)
		failed += !rep.r[k].pass;
	printf("hilsim test: %zu passed, %zu failed\n", rep.n - failed, failed);
	if (junit && write_junit(junit, &rep) != 0)
		failed++;
	free(rep.r);
	return config_error ? HS_EXIT_USAGE : failed ? HS_EXIT_FAIL : HS_EXIT_OK;
}
