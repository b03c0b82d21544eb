/* Running a campaign (see hilsim/campaign_run.h): the manifest, one run in
 * a worker, the supervisor every engine runs, and the engines. */
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "hilsim/campaign_run.h"
#include "hilsim/junit.h"
#include "hilsim/run_result.h"
#include "hilsim/scenario.h"
#include "hs_clock.h"
#include "hs_parse.h"

extern char **environ;

static volatile sig_atomic_t stopping;

void hs_campaign_stop(void)
{
	stopping = 1;
}

/* A line for the user, through o->note. */
static void note(const hs_campaign_opts *o, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));
static void note(const hs_campaign_opts *o, const char *fmt, ...)
{
	if (!o->note)
		return;
	char msg[1024];
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	o->note(o->ctx, msg);
}

void hs_campaign_opts_defaults(hs_campaign_opts *o)
{
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);
	*o = (hs_campaign_opts){
	    .engine = HS_ENGINE_LOCAL, .jobs = cpus > 0 ? (unsigned)cpus : 1, .chunk = 25};
}

static const char *const engine_names[] = {
    [HS_ENGINE_LOCAL] = "local", [HS_ENGINE_PARALLEL] = "parallel", [HS_ENGINE_SLURM] = "slurm"};

hs_status hs_campaign_engine_from_name(const char *name, hs_campaign_engine *out)
{
	for (size_t k = 0; k < sizeof engine_names / sizeof *engine_names; k++)
		if (!strcmp(name, engine_names[k])) {
			*out = (hs_campaign_engine)k;
			return HS_OK;
		}
	return HS_ERR_INVALID;
}

const char *hs_campaign_engine_name(hs_campaign_engine e)
{
	return (unsigned)e < sizeof engine_names / sizeof *engine_names ? engine_names[e] : "?";
}

/* ---- the manifest ---- */

static int cmp_id(const void *a, const void *b)
{
	const hs_run_line *x = *(const hs_run_line *const *)a, *y = *(const hs_run_line *const *)b;
	return (x->id > y->id) - (x->id < y->id);
}

/* Two runs with one id would share a folder, and one result be lost. */
static bool unique_ids(const char *path, const hs_manifest *m, hs_err *err)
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

static bool manifest_read(const char *path, hs_manifest *m, hs_err *err);

hs_status hs_manifest_load(const char *path, hs_manifest *m, hs_err *err)
{
	if (manifest_read(path, m, err))
		return HS_OK;
	hs_manifest_free(m);
	return HS_ERR_INVALID;
}

void hs_manifest_free(hs_manifest *m)
{
	free(m->run);
	m->run = NULL;
	m->n = 0;
}

static bool manifest_read(const char *path, hs_manifest *m, hs_err *err)
{
	memset(m, 0, sizeof *m);
	if (hs_ends_with(path, ".ini")) {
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

const hs_run_line *hs_manifest_find(const hs_manifest *m, uint64_t id)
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

/* DIR/result.json (hs_run_result_write), with the command that re-runs r; a
 * result that cannot be written is said, and the run stays not done. */
static void write_result(const hs_campaign_opts *o, const char *dir, const hs_run_line *r,
			 const char *name, const char *status, double seconds, const char *error,
			 const char *faults, const hs_scenario *s, const hs_scenario_result *res)
{
	char cmd[4096];
	rerun_command(r, cmd, sizeof cmd);
	if (!hs_run_result_write(dir, r, name, status, seconds, error, faults, cmd, s, res))
		note(o, "%s/result.json: cannot write it: %s", dir, strerror(errno));
}

static void write_run_junit(const hs_campaign_opts *o, const char *dir, const hs_run_line *r,
			    const char *name, const char *status, const char *error,
			    const hs_scenario *s, const hs_scenario_result *res)
{
	char path[PATH_MAX], scn[128];
	snprintf(path, sizeof path, "%s/junit.xml", dir);
	snprintf(scn, sizeof scn, "%" PRIu64 " %s", r->id, name);
	hs_junit j = {0};
	bool host = res && res->verdict == HS_VERDICT_INCONCLUSIVE;
	if (!res || !res->ran)
		hs_junit_add(&j, scn, "run", status, false, true, error, 0.0);
	/* inconclusive: the failed assertions are not the ECU's; one error
	 * of the host's says why */
	for (int k = 0; res && res->ran && k < s->n_asserts; k++)
		if (res->assertion[k].pass || !host)
			hs_junit_add(&j, scn, s->assertion[k].name, "assertion",
				     res->assertion[k].pass, false, res->assertion[k].detail,
				     res->seconds / s->n_asserts);
	if (host)
		hs_junit_add(&j, scn, "host-timing", "host-timing", false, true, error,
			     res->seconds);
	hs_err err;
	if (hs_junit_write(path, &j, &err))
		note(o, "%s", err.msg);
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
static void run_child(const hs_campaign_opts *o, const hs_run_line *r, const char *dir)
{
	const char *sets[HS_RUN_MAX_SETS + 1];
	char seed[64];
	for (int k = 0; k < r->n_sets; k++)
		sets[k] = r->set[k];
	snprintf(seed, sizeof seed, "scenario.seed=%" PRIu64, r->seed);
	sets[r->n_sets] = seed;
	hs_scenario s;
	hs_err err;
	double t0 = hs_mono_s();
	if (hs_scenario_load_set(r->scenario, sets, r->n_sets + 1, &s, &err)) {
		write_result(o, dir, r, "?", "error", 0.0, err.msg, "", NULL, NULL);
		write_run_junit(o, dir, r, "?", "error", err.msg, NULL, NULL);
		return;
	}
	char faults[512];
	fault_kinds(&s, faults, sizeof faults);
	hs_scenario_opts so = {.out_dir = o->trace ? dir : NULL,
			       .rt_priority = o->rt_priority,
			       .lock_memory = o->lock_memory};
	hs_scenario_result res;
	if (hs_scenario_run(&s, &so, &res, &err)) {
		write_result(o, dir, r, s.name, "error", hs_mono_s() - t0, err.msg, faults, &s,
			     NULL);
		write_run_junit(o, dir, r, s.name, "error", err.msg, &s, NULL);
	} else {
		const char *status = hs_verdict_name(res.verdict);
		char why[sizeof res.error];
		if (res.verdict == HS_VERDICT_INCONCLUSIVE)
			snprintf(why, sizeof why,
				 "inconclusive (host): the host did not keep time (%.200s; worst "
				 "wake-up %.0f us); %d assertions failed on it",
				 res.host.why, res.host.wake_max_us, res.n_failed);
		else
			snprintf(why, sizeof why, "%s", res.error);
		write_result(o, dir, r, s.name, status, res.seconds, why, faults, &s, &res);
		write_run_junit(o, dir, r, s.name, status, why, &s, &res);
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

static void run_dir(const char *out, uint64_t id, char *dir, size_t cap)
{
	snprintf(dir, cap, "%s/%" PRIu64, out, id);
}

/* r has its own, whole result (hs_run_result_read). */
static bool run_done(const char *out, const hs_run_line *r)
{
	char why[256];
	return hs_run_result_read(out, r, NULL, why, sizeof why) == HS_RUN_RESULT_OK;
}

/* A run that ended without its own result: say how. */
static void finish_slot(const hs_campaign_opts *o, const slot *s, int status, bool timed_out,
			double timeout_s)
{
	const char *out = o->out;
	char dir[PATH_MAX], why[256];
	run_dir(out, s->run->id, dir, sizeof dir);
	if (timed_out) {
		snprintf(why, sizeof why, "timed out after %.0f s of wall time (killed)",
			 timeout_s);
		write_result(o, dir, s->run, "?", "timeout", hs_mono_s() - s->started, why, "",
			     NULL, NULL);
		write_run_junit(o, dir, s->run, "?", "timeout", why, NULL, NULL);
	} else if (!run_done(out, s->run)) {
		if (WIFSIGNALED(status))
			snprintf(why, sizeof why, "crashed: signal %d (%s)", WTERMSIG(status),
				 strsignal(WTERMSIG(status)));
		else
			snprintf(why, sizeof why, "exited %d without a result",
				 WIFEXITED(status) ? WEXITSTATUS(status) : -1);
		write_result(o, dir, s->run, "?", "crash", hs_mono_s() - s->started, why, "", NULL,
			     NULL);
		write_run_junit(o, dir, s->run, "?", "crash", why, NULL, NULL);
	}
}

static void progress(const hs_campaign_opts *o, size_t done, size_t failed, size_t total, double t0,
		     bool end)
{
	if (o->progress)
		o->progress(o->ctx, &(hs_campaign_progress){.done = done,
							    .failed = failed,
							    .total = total,
							    .elapsed_s = hs_mono_s() - t0,
							    .end = end});
}

static bool run_failed(const char *out, const hs_run_line *r)
{
	hs_run_result res;
	char why[256];
	return hs_run_result_read(out, r, &res, why, sizeof why) != HS_RUN_RESULT_OK ||
	       strcmp(res.status, "pass");
}

/* A worker: runs what the supervisor names (an index into todo) and says
 * when each is done, until its pipe closes. Runs in process: one fork per
 * worker, not per run. */
static void worker(const hs_campaign_opts *o, int rd, int wr, const hs_run_line *const *todo)
{
	const char *out = o->out;
	uint32_t k;
	while (read(rd, &k, sizeof k) == (ssize_t)sizeof k) {
		char dir[PATH_MAX];
		run_dir(out, todo[k]->id, dir, sizeof dir);
		mkdir(dir, 0755);
		run_child(o, todo[k], dir);
		char done = 1;
		if (write(wr, &done, 1) != 1)
			break;
	}
	_exit(0);
}

static bool start_worker(const hs_campaign_opts *o, slot *sl, const hs_run_line *const *todo)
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
		worker(o, to[0], from[1], todo);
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
static bool supervise(const hs_campaign_opts *o, const hs_run_line *const *todo, size_t n,
		      unsigned jobs, double timeout_s)
{
	const char *out = o->out;
	slot *sl = calloc(jobs, sizeof *sl);
	struct pollfd *pf = calloc(jobs, sizeof *pf);
	if (!sl || !pf) {
		free(sl);
		free(pf);
		return false;
	}
	/* a worker that died leaves a pipe whose write would kill us */
	struct sigaction ign = {.sa_handler = SIG_IGN}, pipe_was;
	sigemptyset(&ign.sa_mask);
	sigaction(SIGPIPE, &ign, &pipe_was);
	size_t next = 0, done = 0, failed = 0, active = 0;
	double t0 = hs_mono_s();
	while ((next < n && !stopping) || active) {
		for (unsigned k = 0; k < jobs && next < n && !stopping; k++) {
			if (sl[k].run)
				continue;
			if (!sl[k].pid && !start_worker(o, &sl[k], todo))
				break;
			uint32_t idx = (uint32_t)next;
			if (write(sl[k].to, &idx, sizeof idx) != (ssize_t)sizeof idx) {
				stop_worker(&sl[k]);
				continue;
			}
			sl[k].run = todo[next++];
			sl[k].started = hs_mono_s();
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
			bool over = hs_mono_s() - sl[k].started > timeout_s;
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
					finish_slot(o, &sl[k], status, over, timeout_s);
			}
			if (run_done(out, sl[k].run)) {
				done++;
				failed += run_failed(out, sl[k].run);
			}
			sl[k].run = NULL;
			active--;
		}
		progress(o, done, failed, n, t0, false);
	}
	for (unsigned k = 0; k < jobs; k++)
		if (sl[k].pid)
			stop_worker(&sl[k]);
	progress(o, done, failed, n, t0, true);
	sigaction(SIGPIPE, &pipe_was, NULL);
	free(sl);
	free(pf);
	return !stopping;
}

/* ---- engines ---- */

/* Runs argv (no shell) in folder cwd (NULL: ours) and waits for it,
 * calling tick(ctx) twice a second meanwhile (when given): its exit code,
 * or -1 (err says why) when it could not be started. */
static int spawn_wait(char *const argv[], const char *cwd, void (*tick)(void *), void *ctx,
		      hs_err *err)
{
	pid_t pid;
	posix_spawn_file_actions_t fa;
	posix_spawn_file_actions_init(&fa);
	if (cwd)
		posix_spawn_file_actions_addchdir_np(&fa, cwd);
	int rc = posix_spawnp(&pid, argv[0], &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	if (rc != 0) {
		hs_fail(err, HS_ERR_IO, "cannot run %s: %s", argv[0], strerror(rc));
		return -1;
	}
	int status;
	for (;;) {
		pid_t w = waitpid(pid, &status, tick ? WNOHANG : 0);
		if (w == pid)
			break;
		if (w < 0 && errno != EINTR)
			return -1;
		if (w == 0) {
			tick(ctx);
			struct timespec nap = {0, 500 * 1000 * 1000};
			nanosleep(&nap, NULL);
		}
	}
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

/* What the engines that start `RUNNER campaign run1` are given: absolute
 * paths, since their tasks run elsewhere. */
typedef struct engine_job {
	const hs_campaign_opts *o;
	char out[PATH_MAX], runs[PATH_MAX], pending[PATH_MAX];
	size_t n;
	double timeout_s;
} engine_job;

/* GNU parallel's progress, from its job log: a line per finished run
 * (after the header), its 7th field the exit code. */
typedef struct parallel_watch {
	const engine_job *e;
	char joblog[PATH_MAX + 32];
	double t0;
	size_t done0, failed0; /* a resumed campaign's log holds the runs before */
} parallel_watch;

static void joblog_count(const char *joblog, size_t *done, size_t *failed)
{
	FILE *f = fopen(joblog, "r");
	char line[1024];
	*done = *failed = 0;
	for (bool head = true; f && fgets(line, sizeof line, f); head = false) {
		if (head)
			continue;
		int exitval = 0;
		(*done)++;
		if (sscanf(line, "%*s %*s %*s %*s %*s %*s %d", &exitval) == 1 && exitval != 0)
			(*failed)++;
	}
	if (f)
		fclose(f);
}

static void parallel_tick(void *ctx)
{
	parallel_watch *w = ctx;
	size_t done, failed;
	joblog_count(w->joblog, &done, &failed);
	done = done > w->done0 ? done - w->done0 : 0;
	failed = failed > w->failed0 ? failed - w->failed0 : 0;
	progress(w->e->o, done < w->e->n ? done : w->e->n, failed, w->e->n, w->t0, false);
}

static hs_status engine_parallel(const engine_job *e, hs_err *err)
{
	if (!on_path("parallel"))
		return hs_fail(err, HS_ERR_INVALID,
			       "--engine parallel: GNU parallel not found (scripts/install-deps.sh "
			       "installs it)");
	char j[16], t[32], joblog[PATH_MAX + 32];
	snprintf(j, sizeof j, "%u", e->o->jobs);
	snprintf(t, sizeof t, "%.3f", e->timeout_s);
	snprintf(joblog, sizeof joblog, "%s/parallel.joblog", e->out);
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
			(char *)e->o->runner,
			"campaign",
			"run1",
			"-q",
			"-o",
			(char *)e->out,
			"--timeout",
			t,
			e->o->trace ? "--trace" : "-q",
			(char *)e->runs,
			"{}",
			"::::",
			(char *)e->pending,
			NULL};
	/* its exit code counts the runs that failed: the results say which */
	parallel_watch w = {.e = e, .t0 = hs_mono_s()};
	snprintf(w.joblog, sizeof w.joblog, "%s", joblog);
	joblog_count(joblog, &w.done0, &w.failed0);
	return spawn_wait(argv, NULL, parallel_tick, &w, err) < 0 ? HS_ERR_IO : HS_OK;
}

/* Writes a single-quoted shell word. */
static void sh_word(FILE *f, const char *s)
{
	fputc('\'', f);
	for (; *s; s++)
		*s == '\'' ? fputs("'\\''", f) : fputc(*s, f);
	fputc('\'', f);
}

static hs_status engine_slurm(const engine_job *e, hs_err *err)
{
	const hs_campaign_opts *o = e->o;
	if (!on_path("sbatch"))
		return hs_fail(err, HS_ERR_INVALID,
			       "--engine slurm: sbatch not found (Debian's slurm-wlm; "
			       "scripts/slurm-local.sh start runs a one-node cluster)");
	char dir[PATH_MAX + 16], script[PATH_MAX + 32], array[64];
	snprintf(dir, sizeof dir, "%s/slurm", e->out);
	mkdir(dir, 0755);
	snprintf(script, sizeof script, "%s/array.sh", dir);
	FILE *f = fopen(script, "w");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "%s: cannot write it: %s", script, strerror(errno));
	/* each array task takes `chunk` lines of the pending list: Slurm does
	 * not want thousands of tiny jobs */
	fprintf(f, "#!/bin/sh\n# written by hilsim campaign run --engine slurm\nset -eu\nexec >>");
	sh_word(f, dir);
	fprintf(f, "/\"$SLURM_ARRAY_TASK_ID.out\" 2>&1\n");
	fprintf(f, "first=$(( (SLURM_ARRAY_TASK_ID - 1) * %u + 1 ))\n", o->chunk);
	fprintf(f, "ids=$(sed -n \"${first},$((first + %u - 1))p\" ", o->chunk);
	sh_word(f, e->pending);
	fprintf(f, ")\nexec ");
	sh_word(f, o->runner);
	fprintf(f, " campaign run1 -q -o ");
	sh_word(f, e->out);
	fprintf(f, " --timeout %.3f%s ", e->timeout_s, o->trace ? " --trace" : "");
	sh_word(f, e->runs);
	fprintf(f, " $ids\n");
	if (fclose(f) != 0)
		return hs_fail(err, HS_ERR_IO, "%s: cannot write it: %s", script, strerror(errno));
	size_t tasks = (e->n + o->chunk - 1) / o->chunk;
	snprintf(array, sizeof array, "--array=1-%zu%%%u", tasks, o->jobs);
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
	int rc = spawn_wait(argv, dir, NULL, NULL, err);
	if (rc < 0)
		return HS_ERR_IO;
	if (rc > 0)
		note(o,
		     "sbatch exited %d: a task failed or was not run; each task's output is in "
		     "%s/TASK.out",
		     rc, dir);
	return HS_OK;
}

/* OUT/runs.tsv: written once; a second run must be the same campaign. */
static hs_status keep_manifest(const char *out, const hs_manifest *m, char *path, size_t cap,
			       hs_err *err)
{
	snprintf(path, cap, "%s/runs.tsv", out);
	char tmp[PATH_MAX + 32];
	snprintf(tmp, sizeof tmp, "%s.new", path);
	FILE *f = fopen(tmp, "w");
	if (!f)
		return hs_fail(err, HS_ERR_INVALID, "-o %s: cannot write the manifest: %s", out,
			       strerror(errno));
	char line[4096];
	for (size_t k = 0; k < m->n; k++)
		if (hs_run_line_format(&m->run[k], line, sizeof line))
			fprintf(f, "%s\n", line);
	if (fclose(f) != 0)
		return hs_fail(err, HS_ERR_INVALID, "-o %s: cannot write the manifest: %s", out,
			       strerror(errno));
	if (access(path, R_OK) == 0) {
		char *a = NULL, *b = NULL;
		hs_err e;
		bool same =
		    !hs_read_file(tmp, &a, &e) && !hs_read_file(path, &b, &e) && !strcmp(a, b);
		free(a);
		free(b);
		unlink(tmp);
		return same ? HS_OK
			    : hs_fail(err, HS_ERR_INVALID,
				      "%s holds another campaign's runs.tsv: use another -o, or "
				      "remove it",
				      out);
	}
	if (rename(tmp, path) != 0)
		return hs_fail(err, HS_ERR_INVALID, "-o %s: cannot write the manifest: %s", out,
			       strerror(errno));
	return HS_OK;
}

/* On resume: r is done when its result is whole and its own. A damaged
 * one (truncated, empty, another run's) is set aside as result.json.damaged,
 * said, and the run is done again. */
static bool resume_check(const hs_campaign_opts *o, const hs_run_line *r)
{
	char why[256], path[PATH_MAX], aside[PATH_MAX + 16];
	hs_run_result res;
	hs_run_result_state st = hs_run_result_read(o->out, r, &res, why, sizeof why);
	bool again =
	    st == HS_RUN_RESULT_OK && o->rerun_inconclusive && !strcmp(res.status, "inconclusive");
	if (st != HS_RUN_RESULT_DAMAGED && !again)
		return st == HS_RUN_RESULT_OK;
	snprintf(path, sizeof path, "%s/%" PRIu64 "/result.json", o->out, r->id);
	snprintf(aside, sizeof aside, "%s.%s", path, again ? "inconclusive" : "damaged");
	rename(path, aside);
	if (again)
		note(o, "run %" PRIu64 ": inconclusive (host: %s): running it again", r->id,
		     res.error);
	else
		note(o, "run %" PRIu64 ": %s is damaged (%s): running it again", r->id, path, why);
	return false;
}

static double timeout_of(const hs_campaign_opts *o, const hs_manifest *m)
{
	return o->timeout_s > 0 ? o->timeout_s : m->timeout_s > 0 ? m->timeout_s : 120.0;
}

/* parallel or Slurm on the n runs of todo. */
static hs_status run_elsewhere(const hs_campaign_opts *o, const char *runs,
			       const hs_run_line *const *todo, size_t n, double timeout_s,
			       hs_err *err)
{
	if (!o->runner || !o->runner[0])
		return hs_fail(err, HS_ERR_INVALID,
			       "--engine %s: the program its tasks run (hilsim) is not known",
			       hs_campaign_engine_name(o->engine));
	char pending[PATH_MAX + 16];
	if (!write_pending(o->out, todo, n, pending, sizeof pending))
		return hs_fail(err, HS_ERR_IO, "%s: cannot write it: %s", pending, strerror(errno));
	engine_job e = {.o = o, .n = n, .timeout_s = timeout_s};
	if (!realpath(o->out, e.out) || !realpath(runs, e.runs) || !realpath(pending, e.pending))
		return hs_fail(err, HS_ERR_IO, "-o %s: cannot resolve its path: %s", o->out,
			       strerror(errno));
	return o->engine == HS_ENGINE_PARALLEL ? engine_parallel(&e, err) : engine_slurm(&e, err);
}

hs_status hs_campaign_run(const hs_manifest *m, const hs_campaign_opts *o, hs_campaign_outcome *out,
			  hs_err *err)
{
	*out = (hs_campaign_outcome){.runs = m->n};
	char runs[PATH_MAX + 16];
	hs_status st;
	if (mkdir(o->out, 0755) != 0 && errno != EEXIST)
		return hs_fail(err, HS_ERR_INVALID, "-o %s: cannot write the manifest: %s", o->out,
			       strerror(errno));
	if ((st = keep_manifest(o->out, m, runs, sizeof runs, err)))
		return st;
	const hs_run_line **todo = calloc(m->n + 1, sizeof *todo);
	if (!todo)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory for %zu runs", m->n);
	size_t n = 0;
	for (size_t k = 0; k < m->n; k++)
		if (!resume_check(o, &m->run[k]))
			todo[n++] = &m->run[k];
	out->done_before = m->n - n;
	double timeout_s = timeout_of(o, m);
	note(o, "%zu runs, %zu done before, %zu to run, engine %s, -j %u, %.0f s a run at most",
	     m->n, m->n - n, n, hs_campaign_engine_name(o->engine), o->jobs, timeout_s);
	stopping = 0;
	if (n && o->engine != HS_ENGINE_LOCAL)
		st = run_elsewhere(o, runs, todo, n, timeout_s, err);
	else if (n)
		out->stopped = !supervise(o, todo, n, o->jobs, timeout_s);
	free(todo);
	for (size_t k = 0; k < m->n; k++)
		out->missing += !run_done(o->out, &m->run[k]);
	return st;
}

bool hs_campaign_run_these(const hs_manifest *m, const hs_run_line *const *runs, size_t n,
			   const hs_campaign_opts *o)
{
	const hs_run_line **todo = calloc(n + 1, sizeof *todo);
	if (!todo)
		return false;
	size_t k = 0;
	for (size_t j = 0; j < n; j++)
		if (!resume_check(o, runs[j]))
			todo[k++] = runs[j];
	stopping = 0;
	bool ok = supervise(o, todo, k, 1, timeout_of(o, m));
	free(todo);
	return ok;
}
