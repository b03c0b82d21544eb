/* hilsim campaign: expand a plan into runs, run them on an engine (local
 * fork pool, GNU parallel, Slurm), resume, and report. Every engine runs
 * the same unit, `hilsim campaign run1`, and the same supervisor below:
 * one child per run, a wall-time limit, a crash turned into a result. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_format.h"
#include "../util/hs_parse.h"
#include "cli.h"
#include "cli_junit.h"
#include "cli_result.h"
#include "hilsim/campaign.h"
#include "hilsim/scenario.h"

extern char **environ;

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
	    "  -q, --quiet          no progress line (the opening line stays)\n"
	    "      --help           this text\n\n"
	    "exit codes: 0 every run passed, 1 a run failed or broke, 2 usage or a bad plan\n");
}

/* ---- the manifest ---- */

typedef struct manifest {
	hs_run_line *run;
	size_t n;
	double timeout_s; /* from the plan, 0 from a runs.tsv */
} manifest;

static bool ends_with(const char *s, const char *suffix)
{
	size_t n = strlen(s), m = strlen(suffix);
	return n >= m && !strcmp(s + n - m, suffix);
}

static int cmp_id(const void *a, const void *b)
{
	const hs_run_line *x = *(const hs_run_line *const *)a, *y = *(const hs_run_line *const *)b;
	return (x->id > y->id) - (x->id < y->id);
}

/* Two runs with one id would share a folder, and one result be lost. */
static bool unique_ids(const char *path, const manifest *m, hs_err *err)
{
	const hs_run_line **by_id = malloc((m->n + 1) * sizeof *by_id);
	if (!by_id) {
		hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
		return false;
	}
	for (size_t k = 0; k < m->n; k++)
		by_id[k] = &m->run[k];
	qsort(by_id, m->n, sizeof *by_id, cmp_id);
	bool ok = true;
	for (size_t k = 1; k < m->n && ok; k++)
		if (by_id[k]->id == by_id[k - 1]->id) {
			int a = by_id[k - 1]->line, b = by_id[k]->line;
			hs_fail(err, HS_ERR_PARSE,
				"%s:%d: run id %" PRIu64 " again (line %d has it)", path,
				a > b ? a : b, by_id[k]->id, a < b ? a : b);
			ok = false;
		}
	free(by_id);
	return ok;
}

static bool manifest_read(const char *path, manifest *m, hs_err *err);

/* The manifest from a plan or a runs.tsv; on false nothing is held. */
static bool manifest_load(const char *path, manifest *m, hs_err *err)
{
	if (manifest_read(path, m, err))
		return true;
	free(m->run);
	m->run = NULL;
	m->n = 0;
	return false;
}

static bool manifest_read(const char *path, manifest *m, hs_err *err)
{
	memset(m, 0, sizeof *m);
	if (ends_with(path, ".ini")) {
		hs_plan p;
		if (hs_plan_load(path, &p, err))
			return false;
		m->n = hs_plan_count(&p);
		m->run = calloc(m->n + 1, sizeof *m->run);
		if (!m->run) {
			hs_fail(err, HS_ERR_NOMEM, "%s: out of memory for %zu runs", path, m->n);
			return false;
		}
		for (size_t k = 0; k < m->n; k++)
			hs_plan_run(&p, k + 1, &m->run[k]);
		m->timeout_s = p.run_timeout_s;
		return true;
	}
	FILE *f = fopen(path, "r");
	if (!f) {
		hs_fail(err, HS_ERR_IO, "%s: %s", path, strerror(errno));
		return false;
	}
	char line[4096];
	size_t cap = 0;
	int lineno = 0;
	while (fgets(line, sizeof line, f)) {
		lineno++;
		if (line[0] == '\n' || line[0] == '#')
			continue;
		if (m->n == cap) {
			cap = cap ? 2 * cap : 256;
			hs_run_line *p = realloc(m->run, cap * sizeof *p);
			if (!p) {
				fclose(f);
				hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
				return false;
			}
			m->run = p;
		}
		hs_err e;
		if (hs_run_line_parse(line, &m->run[m->n], &e)) {
			fclose(f);
			hs_fail(err, HS_ERR_PARSE, "%s:%d: %s", path, lineno, e.msg);
			return false;
		}
		m->run[m->n++].line = lineno;
		if (m->n > HS_PLAN_MAX_RUNS) {
			fclose(f);
			hs_fail(err, HS_ERR_INVALID, "%s:%d: more than a campaign's %d runs", path,
				lineno, HS_PLAN_MAX_RUNS);
			return false;
		}
	}
	fclose(f);
	return unique_ids(path, m, err);
}

static const hs_run_line *manifest_find(const manifest *m, uint64_t id)
{
	for (size_t k = 0; k < m->n; k++)
		if (m->run[k].id == id)
			return &m->run[k];
	return NULL;
}

/* ---- one run: the child ---- */

/* The shell command that re-runs r (every argument single-quoted). */
static void rerun_command(const hs_run_line *r, char *buf, size_t cap)
{
	int n = snprintf(buf, cap, "hilsim test --seed %" PRIu64, r->seed);
	for (int k = 0; k <= r->n_sets && n >= 0 && (size_t)n < cap; k++) {
		const char *arg = k < r->n_sets ? r->set[k] : r->scenario;
		n += snprintf(buf + n, cap - (size_t)n, "%s'", k < r->n_sets ? " --set " : " ");
		for (const char *c = arg; *c && (size_t)n + 5 < cap; c++)
			n += *c == '\'' ? snprintf(buf + n, cap - (size_t)n, "'\\''")
					: snprintf(buf + n, cap - (size_t)n, "%c", *c);
		n += snprintf(buf + n, cap - (size_t)n, "'");
	}
}

/* DIR/result.json (cli_result_write), with the command that re-runs r; a
 * result that cannot be written is said, and the run stays not done. */
static void write_result(const char *dir, const hs_run_line *r, const char *name,
			 const char *status, double seconds, const char *error, const char *faults,
			 const hs_scenario *s, const hs_scenario_result *res)
{
	char cmd[4096];
	rerun_command(r, cmd, sizeof cmd);
	if (!cli_result_write(dir, r, name, status, seconds, error, faults, cmd, s, res))
		fprintf(stderr, "hilsim campaign: %s/result.json: cannot write it: %s\n", dir,
			strerror(errno));
}

static void write_run_junit(const char *dir, const hs_run_line *r, const char *name,
			    const char *status, const char *error, const hs_scenario *s,
			    const hs_scenario_result *res)
{
	char path[PATH_MAX], scn[128];
	snprintf(path, sizeof path, "%s/junit.xml", dir);
	snprintf(scn, sizeof scn, "%" PRIu64 " %s", r->id, name);
	hs_junit j = {0};
	if (!res || !res->ran)
		hs_junit_add(&j, scn, "run", status, false, true, error, 0.0);
	for (int k = 0; res && res->ran && k < s->n_asserts; k++)
		hs_junit_add(&j, scn, s->assertion[k].name, "assertion", res->assertion[k].pass,
			     false, res->assertion[k].detail, res->seconds / s->n_asserts);
	hs_junit_write(path, &j);
	free(j.r);
}

/* The scenario's fault kinds, comma-separated. */
static void fault_kinds(const hs_scenario *s, char *buf, size_t cap)
{
	buf[0] = '\0';
	for (int k = 0; k < s->n_faults; k++) {
		const char *kind = hs_fault_kind_name(s->fault[k].kind);
		if (!strstr(buf, kind))
			snprintf(buf + strlen(buf), cap - strlen(buf), "%s%s", buf[0] ? "," : "",
				 kind);
	}
}

/* In the child: load, run, judge, write. */
static void run_child(const hs_run_line *r, const char *dir, bool trace)
{
	const char *sets[HS_RUN_MAX_SETS + 1];
	char seed[64];
	for (int k = 0; k < r->n_sets; k++)
		sets[k] = r->set[k];
	snprintf(seed, sizeof seed, "scenario.seed=%" PRIu64, r->seed);
	sets[r->n_sets] = seed;
	hs_scenario s;
	hs_err err;
	double t0 = hs_now_s();
	if (hs_scenario_load_set(r->scenario, sets, r->n_sets + 1, &s, &err)) {
		write_result(dir, r, "?", "error", 0.0, err.msg, "", NULL, NULL);
		write_run_junit(dir, r, "?", "error", err.msg, NULL, NULL);
		return;
	}
	char faults[512];
	fault_kinds(&s, faults, sizeof faults);
	bool root = geteuid() == 0; /* SCHED_FIFO and locked memory when it can */
	hs_scenario_opts o = {
	    .out_dir = trace ? dir : NULL, .rt_priority = root ? 80 : 0, .lock_memory = root};
	hs_scenario_result res;
	if (hs_scenario_run(&s, &o, &res, &err)) {
		write_result(dir, r, s.name, "error", hs_now_s() - t0, err.msg, faults, &s, NULL);
		write_run_junit(dir, r, s.name, "error", err.msg, &s, NULL);
	} else {
		const char *status = !res.ran ? "error" : res.n_failed ? "fail" : "pass";
		write_result(dir, r, s.name, status, res.seconds, res.error, faults, &s, &res);
		write_run_junit(dir, r, s.name, status, res.error, &s, &res);
		hs_scenario_result_free(&res);
	}
	hs_scenario_free(&s);
}

/* ---- the supervisor: every engine's unit ---- */

typedef struct slot {
	pid_t pid;              /* the worker, 0: none */
	int to, from;           /* pipes: run indices in, "done" out */
	const hs_run_line *run; /* the run it has, NULL: idle */
	double started;
} slot;

static volatile sig_atomic_t stopping;
static void on_stop(int sig)
{
	(void)sig;
	stopping = 1;
}

static void run_dir(const char *out, uint64_t id, char *dir, size_t cap)
{
	snprintf(dir, cap, "%s/%" PRIu64, out, id);
}

/* r has its own, whole result (cli_result_read). */
static bool run_done(const char *out, const hs_run_line *r)
{
	char why[256];
	return cli_result_read(out, r, NULL, why, sizeof why) == CLI_RESULT_OK;
}

/* A run that ended without its own result: say how. */
static void finish_slot(const char *out, const slot *s, int status, bool timed_out,
			double timeout_s)
{
	char dir[PATH_MAX], why[256];
	run_dir(out, s->run->id, dir, sizeof dir);
	if (timed_out) {
		snprintf(why, sizeof why, "timed out after %.0f s of wall time (killed)",
			 timeout_s);
		write_result(dir, s->run, "?", "timeout", hs_now_s() - s->started, why, "", NULL,
			     NULL);
		write_run_junit(dir, s->run, "?", "timeout", why, NULL, NULL);
	} else if (!run_done(out, s->run)) {
		if (WIFSIGNALED(status))
			snprintf(why, sizeof why, "crashed: signal %d (%s)", WTERMSIG(status),
				 strsignal(WTERMSIG(status)));
		else
			snprintf(why, sizeof why, "exited %d without a result",
				 WIFEXITED(status) ? WEXITSTATUS(status) : -1);
		write_result(dir, s->run, "?", "crash", hs_now_s() - s->started, why, "", NULL,
			     NULL);
		write_run_junit(dir, s->run, "?", "crash", why, NULL, NULL);
	}
}

static void progress(size_t done, size_t failed, size_t total, double t0, bool quiet, bool end)
{
	static double shown;
	bool tty = isatty(STDERR_FILENO);
	double now = hs_now_s();
	if (quiet || (!end && now - shown < (tty ? 0.5 : 5.0)))
		return;
	shown = now;
	double rate = done / fmax(now - t0, 1e-9);
	double eta = rate > 0 ? (double)(total - done) / rate : 0.0;
	fprintf(stderr, "%scampaign: %zu/%zu done, %zu failed, %.1f runs/s, ETA %.0f s%s",
		tty ? "\r\033[K" : "", done, total, failed, rate, eta, tty && !end ? "" : "\n");
}

static bool run_failed(const char *out, const hs_run_line *r)
{
	cli_result res;
	char why[256];
	return cli_result_read(out, r, &res, why, sizeof why) != CLI_RESULT_OK ||
	       strcmp(res.status, "pass");
}

/* A worker: runs what the supervisor names (an index into todo) and says
 * when each is done, until its pipe closes. Runs in process: one fork per
 * worker, not per run. */
static void worker(int rd, int wr, const char *out, const hs_run_line *const *todo, bool trace)
{
	uint32_t k;
	while (read(rd, &k, sizeof k) == (ssize_t)sizeof k) {
		char dir[PATH_MAX];
		run_dir(out, todo[k]->id, dir, sizeof dir);
		mkdir(dir, 0755);
		run_child(todo[k], dir, trace);
		char done = 1;
		if (write(wr, &done, 1) != 1)
			break;
	}
	_exit(0);
}

static bool start_worker(slot *sl, const char *out, const hs_run_line *const *todo, bool trace)
{
	int to[2], from[2];
	if (pipe(to) != 0)
		return false;
	if (pipe(from) != 0) {
		close(to[0]);
		close(to[1]);
		return false;
	}
	pid_t pid = fork();
	if (pid == 0) {
		signal(SIGINT, SIG_DFL);
		signal(SIGTERM, SIG_DFL);
		close(to[1]);
		close(from[0]);
		worker(to[0], from[1], out, todo, trace);
	}
	close(to[0]);
	close(from[1]);
	if (pid < 0) {
		close(to[1]);
		close(from[0]);
		return false;
	}
	*sl = (slot){.pid = pid, .to = to[1], .from = from[0]};
	return true;
}

static void stop_worker(slot *sl)
{
	kill(sl->pid, SIGKILL);
	close(sl->to);
	close(sl->from);
	int st;
	waitpid(sl->pid, &st, 0);
	sl->pid = 0;
}

/* Runs todo[0..n) (runs not done yet) on `jobs` workers. A run that
 * outlives timeout_s is killed with its worker, a worker that dies takes
 * its run with it as a crash; either way the run gets its result and a
 * new worker takes over. Returns false when stopped by a signal (what is
 * done stays done; run again to resume). */
static bool supervise(const char *out, const hs_run_line *const *todo, size_t n, unsigned jobs,
		      double timeout_s, bool trace, bool quiet)
{
	slot *sl = calloc(jobs, sizeof *sl);
	struct pollfd *pf = calloc(jobs, sizeof *pf);
	if (!sl || !pf) {
		free(sl);
		free(pf);
		return false;
	}
	struct sigaction sa = {.sa_handler = on_stop};
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	size_t next = 0, done = 0, failed = 0, active = 0;
	double t0 = hs_now_s();
	while ((next < n && !stopping) || active) {
		for (unsigned k = 0; k < jobs && next < n && !stopping; k++) {
			if (sl[k].run)
				continue;
			if (!sl[k].pid && !start_worker(&sl[k], out, todo, trace))
				break;
			uint32_t idx = (uint32_t)next;
			if (write(sl[k].to, &idx, sizeof idx) != (ssize_t)sizeof idx) {
				stop_worker(&sl[k]);
				continue;
			}
			sl[k].run = todo[next++];
			sl[k].started = hs_now_s();
			active++;
		}
		for (unsigned k = 0; k < jobs; k++)
			pf[k] =
			    (struct pollfd){.fd = sl[k].run ? sl[k].from : -1, .events = POLLIN};
		poll(pf, jobs, 20);
		for (unsigned k = 0; k < jobs; k++) {
			if (!sl[k].run)
				continue;
			char b;
			bool over = hs_now_s() - sl[k].started > timeout_s;
			bool finished = (pf[k].revents & POLLIN) && read(sl[k].from, &b, 1) == 1;
			if (!finished && !over && !stopping &&
			    !(pf[k].revents & (POLLHUP | POLLERR)))
				continue;
			int status = 0;
			if (!finished) { /* timed out, died, or we are stopping */
				kill(sl[k].pid, SIGKILL);
				waitpid(sl[k].pid, &status, 0);
				close(sl[k].to);
				close(sl[k].from);
				sl[k].pid = 0;
				if (!stopping || over)
					finish_slot(out, &sl[k], status, over, timeout_s);
			}
			if (run_done(out, sl[k].run)) {
				done++;
				failed += run_failed(out, sl[k].run);
			}
			sl[k].run = NULL;
			active--;
		}
		progress(done, failed, n, t0, quiet, false);
	}
	for (unsigned k = 0; k < jobs; k++)
		if (sl[k].pid)
			stop_worker(&sl[k]);
	progress(done, failed, n, t0, quiet, true);
	free(sl);
	free(pf);
	return !stopping;
}

/* ---- engines ---- */

/* Runs argv (no shell) in folder cwd (NULL: ours) and waits for it. */
static int spawn_wait(char *const argv[], const char *cwd)
{
	pid_t pid;
	posix_spawn_file_actions_t fa;
	posix_spawn_file_actions_init(&fa);
	if (cwd)
		posix_spawn_file_actions_addchdir_np(&fa, cwd);
	int rc = posix_spawnp(&pid, argv[0], &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	if (rc != 0) {
		fprintf(stderr, "hilsim campaign: cannot run %s: %s\n", argv[0], strerror(rc));
		return -1;
	}
	int status;
	while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
		;
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/* An executable named prog in a $PATH folder (no shell asked). */
static bool on_path(const char *prog)
{
	const char *path = getenv("PATH");
	char dirs[4096], file[PATH_MAX];
	snprintf(dirs, sizeof dirs, "%s", path && *path ? path : "/usr/bin:/bin");
	for (char *save, *d = strtok_r(dirs, ":", &save); d; d = strtok_r(NULL, ":", &save))
		if ((size_t)snprintf(file, sizeof file, "%s/%s", d, prog) < sizeof file &&
		    access(file, X_OK) == 0)
			return true;
	return false;
}

/* The ids of the runs not yet done, one a line, into OUT/pending.txt. */
static bool write_pending(const char *out, const hs_run_line *const *todo, size_t n, char *path,
			  size_t cap)
{
	snprintf(path, cap, "%s/pending.txt", out);
	FILE *f = fopen(path, "w");
	if (!f)
		return false;
	for (size_t k = 0; k < n; k++)
		fprintf(f, "%" PRIu64 "\n", todo[k]->id);
	return fclose(f) == 0;
}

static int engine_parallel(const char *self, const char *out, const char *runs, const char *pending,
			   unsigned jobs, double timeout_s, bool trace)
{
	if (!on_path("parallel")) {
		fprintf(stderr, "hilsim campaign: --engine parallel: GNU parallel not found "
				"(scripts/install-deps.sh installs it)\n");
		return -1;
	}
	char j[16], t[32], joblog[PATH_MAX + 32];
	snprintf(j, sizeof j, "%u", jobs);
	snprintf(t, sizeof t, "%.3f", timeout_s);
	snprintf(joblog, sizeof joblog, "%s/parallel.joblog", out);
	/* -q: parallel quotes the command's words, so no folder or file name is
	 * read by its shell (without it, `-o 'a$(cmd)'` ran cmd) */
	char *argv[] = {"parallel",
			"--will-cite",
			"-q",
			"-j",
			j,
			"--joblog",
			joblog,
			"--resume-failed",
			(char *)self,
			"campaign",
			"run1",
			"-q",
			"-o",
			(char *)out,
			"--timeout",
			t,
			trace ? "--trace" : "-q",
			(char *)runs,
			"{}",
			"::::",
			(char *)pending,
			NULL};
	return spawn_wait(argv, NULL);
}

/* Writes a single-quoted shell word. */
static void sh_word(FILE *f, const char *s)
{
	fputc('\'', f);
	for (; *s; s++)
		*s == '\'' ? fputs("'\\''", f) : fputc(*s, f);
	fputc('\'', f);
}

static int engine_slurm(const char *self, const char *out, const char *runs, const char *pending,
			size_t n, unsigned jobs, unsigned chunk, double timeout_s, bool trace)
{
	if (!on_path("sbatch")) {
		fprintf(stderr,
			"hilsim campaign: --engine slurm: sbatch not found (Debian's "
			"slurm-wlm; scripts/slurm-local.sh start runs a one-node cluster)\n");
		return -1;
	}
	char dir[PATH_MAX + 16], script[PATH_MAX + 32], array[64];
	snprintf(dir, sizeof dir, "%s/slurm", out);
	mkdir(dir, 0755);
	snprintf(script, sizeof script, "%s/array.sh", dir);
	FILE *f = fopen(script, "w");
	if (!f)
		return -1;
	/* each array task takes `chunk` lines of the pending list: Slurm does
	 * not want thousands of tiny jobs */
	fprintf(f, "#!/bin/sh\n# written by hilsim campaign run --engine slurm\nset -eu\nexec >>");
	sh_word(f, dir);
	fprintf(f, "/\"$SLURM_ARRAY_TASK_ID.out\" 2>&1\n");
	fprintf(f, "first=$(( (SLURM_ARRAY_TASK_ID - 1) * %u + 1 ))\n", chunk);
	fprintf(f, "ids=$(sed -n \"${first},$((first + %u - 1))p\" ", chunk);
	sh_word(f, pending);
	fprintf(f, ")\nexec ");
	sh_word(f, self);
	fprintf(f, " campaign run1 -q -o ");
	sh_word(f, out);
	fprintf(f, " --timeout %.3f%s ", timeout_s, trace ? " --trace" : "");
	sh_word(f, runs);
	fprintf(f, " $ids\n");
	if (fclose(f) != 0)
		return -1;
	size_t tasks = (n + chunk - 1) / chunk;
	snprintf(array, sizeof array, "--array=1-%zu%%%u", tasks, jobs);
	/* sbatch is given no name of the user's: its --output and --chdir are
	 * patterns (%a, %j, and a backslash that turns them all off) that a
	 * folder's name must never be read as, so each task's log is the
	 * script's own redirection above, and the script is read from OUT/slurm */
	char *argv[] = {"sbatch",
			"--wait",
			"--quiet",
			"--job-name=hilsim-campaign",
			array,
			"--chdir=/",
			"--output=/dev/null",
			"array.sh",
			NULL};
	int rc = spawn_wait(argv, dir);
	if (rc > 0)
		fprintf(stderr,
			"hilsim campaign: sbatch exited %d: a task failed or was not run; each "
			"task's output is in %s/TASK.out\n",
			rc, dir);
	return rc;
}

/* ---- report ---- */

/* ---- sub-commands ---- */

static int cmd_expand(int argc, char **argv)
{
	if (argc != 2 || !ends_with(argv[1], ".ini")) {
		fprintf(stderr, "hilsim campaign expand: one PLAN.ini\n");
		return HS_EXIT_USAGE;
	}
	manifest m;
	hs_err err;
	if (!manifest_load(argv[1], &m, &err)) {
		fprintf(stderr, "hilsim campaign: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	char line[4096];
	for (size_t k = 0; k < m.n; k++)
		if (hs_run_line_format(&m.run[k], line, sizeof line))
			printf("%s\n", line);
	free(m.run);
	return HS_EXIT_OK;
}

typedef struct campaign_opts {
	const char *out, *engine;
	unsigned jobs, chunk;
	double timeout_s;
	bool trace, quiet;
} campaign_opts;

static int parse_run(int argc, char **argv, campaign_opts *o, const char *cmd)
{
	enum { O_ENGINE = 300, O_TIMEOUT, O_CHUNK, O_TRACE, O_HELP };
	static const struct option longs[] = {{"out", required_argument, 0, 'o'},
					      {"jobs", required_argument, 0, 'j'},
					      {"engine", required_argument, 0, O_ENGINE},
					      {"timeout", required_argument, 0, O_TIMEOUT},
					      {"slurm-chunk", required_argument, 0, O_CHUNK},
					      {"trace", no_argument, 0, O_TRACE},
					      {"quiet", no_argument, 0, 'q'},
					      {"help", no_argument, 0, O_HELP},
					      {0, 0, 0, 0}};
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);
	*o = (campaign_opts){.engine = "local", .jobs = cpus > 0 ? (unsigned)cpus : 1, .chunk = 25};
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:j:q", longs, NULL)) != -1) {
		switch (c) {
		case 'o': o->out = optarg; break;
		case 'j':
			if (!hs_opt_u64(cmd, "--jobs", optarg, 1, 1024, &u))
				return -1;
			o->jobs = (unsigned)u;
			break;
		case O_ENGINE:
			if (strcmp(optarg, "local") && strcmp(optarg, "parallel") &&
			    strcmp(optarg, "slurm")) {
				fprintf(stderr,
					"hilsim %s: --engine '%s': must be local, parallel or "
					"slurm\n",
					cmd, optarg);
				return -1;
			}
			o->engine = optarg;
			break;
		case O_TIMEOUT:
			if (!hs_opt_double(cmd, "--timeout", optarg, 0.01, 1e6, &o->timeout_s))
				return -1;
			break;
		case O_CHUNK:
			if (!hs_opt_u64(cmd, "--slurm-chunk", optarg, 1, 100000, &u))
				return -1;
			o->chunk = (unsigned)u;
			break;
		case O_TRACE: o->trace = true; break;
		case 'q': o->quiet = true; break;
		case O_HELP: usage(stdout); return 1;
		default: return -1;
		}
	}
	if (!o->out) {
		fprintf(stderr, "hilsim %s: -o OUT is required\n", cmd);
		return -1;
	}
	return 0;
}

/* OUT/runs.tsv: written once; a second run must be the same campaign. */
static bool keep_manifest(const char *out, const manifest *m, char *path, size_t cap)
{
	snprintf(path, cap, "%s/runs.tsv", out);
	char tmp[PATH_MAX + 32];
	snprintf(tmp, sizeof tmp, "%s.new", path);
	FILE *f = fopen(tmp, "w");
	if (!f)
		return false;
	char line[4096];
	for (size_t k = 0; k < m->n; k++)
		if (hs_run_line_format(&m->run[k], line, sizeof line))
			fprintf(f, "%s\n", line);
	if (fclose(f) != 0)
		return false;
	if (access(path, R_OK) == 0) {
		char *a = NULL, *b = NULL;
		hs_err err;
		bool same =
		    !hs_read_file(tmp, &a, &err) && !hs_read_file(path, &b, &err) && !strcmp(a, b);
		free(a);
		free(b);
		unlink(tmp);
		if (!same)
			fprintf(
			    stderr,
			    "hilsim campaign: %s holds another campaign's runs.tsv: use another "
			    "-o, or remove it\n",
			    out);
		return same;
	}
	return rename(tmp, path) == 0;
}

/* On resume: r is done when its result is whole and its own. A damaged
 * one (truncated, empty, another run's) is set aside as result.json.damaged,
 * said, and the run is done again. */
static bool resume_check(const char *out, const hs_run_line *r)
{
	char why[256], path[PATH_MAX], aside[PATH_MAX + 16];
	cli_result_state st = cli_result_read(out, r, NULL, why, sizeof why);
	if (st != CLI_RESULT_DAMAGED)
		return st == CLI_RESULT_OK;
	snprintf(path, sizeof path, "%s/%" PRIu64 "/result.json", out, r->id);
	snprintf(aside, sizeof aside, "%s.damaged", path);
	rename(path, aside);
	fprintf(stderr, "hilsim campaign: run %" PRIu64 ": %s is damaged (%s): running it again\n",
		r->id, path, why);
	return false;
}

/* run and run1: the options, then the manifest named first, with
 * min_args..max_args words after the options. Returns -1 (go on), or the
 * exit code (help, usage). The timeout: --timeout, the plan's, 120 s. */
static int run_setup(int argc, char **argv, const char *cmd, int min_args, int max_args,
		     const char *what, campaign_opts *o, manifest *m)
{
	int rc = parse_run(argc, argv, o, cmd);
	if (rc)
		return rc > 0 ? HS_EXIT_OK : HS_EXIT_USAGE;
	if (argc - optind < min_args || argc - optind > max_args) {
		fprintf(stderr, "hilsim %s: %s\n", cmd, what);
		return HS_EXIT_USAGE;
	}
	hs_err err;
	if (!manifest_load(argv[optind], m, &err)) {
		fprintf(stderr, "hilsim campaign: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	if (o->timeout_s <= 0)
		o->timeout_s = m->timeout_s > 0 ? m->timeout_s : 120.0;
	return -1;
}

static int cmd_run(int argc, char **argv)
{
	campaign_opts o;
	manifest m;
	int rc = run_setup(argc, argv, "campaign run", 1, 1, "one PLAN.ini or RUNS.tsv", &o, &m);
	if (rc >= 0)
		return rc;
	char runs[PATH_MAX + 16], pending[PATH_MAX + 16], self[PATH_MAX + 8], dir[PATH_MAX];
	if ((mkdir(o.out, 0755) != 0 && errno != EEXIST) ||
	    !keep_manifest(o.out, &m, runs, sizeof runs)) {
		fprintf(stderr, "hilsim campaign: -o %s: cannot write the manifest\n", o.out);
		free(m.run);
		return HS_EXIT_USAGE;
	}
	const hs_run_line **todo = calloc(m.n + 1, sizeof *todo);
	size_t n = 0;
	for (size_t k = 0; todo && k < m.n; k++)
		if (!resume_check(o.out, &m.run[k]))
			todo[n++] = &m.run[k];
	fprintf(stderr,
		"hilsim campaign: %zu runs, %zu done before, %zu to run, engine %s, "
		"-j %u, %.0f s a run at most\n",
		m.n, m.n - n, n, o.engine, o.jobs, o.timeout_s);
	bool complete = true;
	if (n && strcmp(o.engine, "local")) {
		if (!hs_cli_exe_dir(dir, sizeof dir) ||
		    !write_pending(o.out, todo, n, pending, sizeof pending)) {
			free(todo);
			free(m.run);
			return HS_EXIT_FAIL;
		}
		snprintf(self, sizeof self, "%s/hilsim", dir);
		char abs_out[PATH_MAX], abs_runs[PATH_MAX], abs_pending[PATH_MAX];
		if (!realpath(o.out, abs_out) || !realpath(runs, abs_runs) ||
		    !realpath(pending, abs_pending)) {
			free(todo);
			free(m.run);
			return HS_EXIT_FAIL;
		}
		rc = !strcmp(o.engine, "parallel")
			 ? engine_parallel(self, abs_out, abs_runs, abs_pending, o.jobs,
					   o.timeout_s, o.trace)
			 : engine_slurm(self, abs_out, abs_runs, abs_pending, n, o.jobs, o.chunk,
					o.timeout_s, o.trace);
		if (rc < 0) {
			free(todo);
			free(m.run);
			return HS_EXIT_USAGE;
		}
	} else if (n) {
		complete = supervise(o.out, todo, n, o.jobs, o.timeout_s, o.trace, o.quiet);
	}
	size_t missing = 0;
	for (size_t k = 0; k < m.n; k++)
		missing += !run_done(o.out, &m.run[k]);
	free(todo);
	free(m.run);
	if (!complete || missing) {
		fprintf(stderr,
			"hilsim campaign: %s: %zu runs not done; run the same command again to "
			"resume\n",
			complete ? "incomplete" : "stopped", missing);
		return HS_EXIT_FAIL;
	}
	return campaign_report(o.out);
}

static int cmd_run1(int argc, char **argv)
{
	campaign_opts o;
	manifest m;
	int rc =
	    run_setup(argc, argv, "campaign run1", 2, argc, "RUNS.tsv and at least one ID", &o, &m);
	if (rc >= 0)
		return rc;
	const hs_run_line **todo = calloc((size_t)argc, sizeof *todo);
	size_t n = 0;
	for (int k = optind + 1; todo && k < argc; k++) {
		uint64_t id;
		const hs_run_line *r =
		    hs_parse_u64(argv[k], UINT64_MAX, &id) ? NULL : manifest_find(&m, id);
		if (!r) {
			fprintf(stderr, "hilsim campaign run1: no run '%s' in %s\n", argv[k],
				argv[optind]);
			free(todo);
			free(m.run);
			return HS_EXIT_USAGE;
		}
		if (!resume_check(o.out, r))
			todo[n++] = r;
	}
	bool ok = supervise(o.out, todo, n, 1, o.timeout_s, o.trace, true);
	free(todo);
	free(m.run);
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
