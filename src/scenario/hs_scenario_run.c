/* hs_scenario_run: one scenario, from its file's settings to judged
 * assertions. The CLI (hilsim test) only parses, prints and plots. */
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../rt/hs_rt_setup.h"
#include "../util/hs_clock.h"
#include "../util/hs_csv.h"
#include "hilsim/canlink.h"
#include "hilsim/config.h"
#include "hilsim/fmu_plant.h"
#include "hilsim/inproc_ecu.h"
#include "hilsim/pil.h"
#include "hilsim/refecu.h"
#include "hilsim/scenario.h"
#include "hilsim/socketcan.h"
#include "hilsim/units.h"

#define START_TIMEOUT_MS 10000 /* no first command in this time: the ECU is not there */

/* ---- the trace: to trace.csv and to memory, on the one drainer's thread ---- */

typedef struct run_trace {
	hs_trace_csv csv;
	bool to_file;
	const hs_scenario_opts *opts; /* its tap_row, or NULL */
	hs_trace_row *rows;
	size_t n, cap;
	bool oom;
} run_trace;

static void on_row(void *ctx, const hs_trace_row *r)
{
	run_trace *t = ctx;
	if (t->to_file)
		hs_trace_csv_row(&t->csv, r);
	if (t->opts && t->opts->tap_row)
		t->opts->tap_row(t->opts->tap_ctx, r);
	if (t->n == t->cap && !t->oom) {
		size_t cap = t->cap ? 2 * t->cap : 4096;
		hs_trace_row *p = realloc(t->rows, cap * sizeof *p);
		if (!p) {
			t->oom = true;
			return;
		}
		t->rows = p;
		t->cap = cap;
	}
	if (!t->oom)
		t->rows[t->n++] = *r;
}

static void tap_started(const hs_scenario_opts *o, hs_hil *h)
{
	if (o && o->tap_started)
		o->tap_started(o->tap_ctx, h);
}

static void tap_stopped(const hs_scenario_opts *o, hs_hil *h)
{
	if (o && o->tap_stopped)
		o->tap_stopped(o->tap_ctx, h);
}

/* ---- the ECU ---- */

static bool exe_dir(char *dir, size_t len)
{
	char path[PATH_MAX];
	ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
	if (n <= 0)
		return false;
	path[n] = '\0';
	char *slash = strrchr(path, '/');
	if (!slash)
		return false;
	*slash = '\0';
	snprintf(dir, len, "%s", path);
	return true;
}

/* [ecu] command = ...: {link}, {port}, {period_us}, {duration_s} filled in.
 * The command is the scenario author's own, run by /bin/sh like a make
 * recipe; only hilsim's own values are substituted into it. */
static void fill_command(const char *tmpl, char *cmd, size_t cap, const char *link, unsigned port,
			 const char *per, const char *dur)
{
	char portb[16];
	snprintf(portb, sizeof portb, "%u", port);
	static const char *const keys[] = {"{link}", "{port}", "{period_us}", "{duration_s}"};
	const char *vals[] = {link, portb, per, dur};
	size_t l = 0;
	cmd[0] = '\0';
	for (const char *p = tmpl; *p && l + 1 < cap;) {
		int k = 0;
		while (k < 4 && strncmp(p, keys[k], strlen(keys[k])))
			k++;
		if (k < 4) {
			l += (size_t)snprintf(cmd + l, cap - l, "%s", vals[k]);
			if (l >= cap)
				l = cap - 1;
			p += strlen(keys[k]);
		} else {
			cmd[l++] = *p++;
			cmd[l] = '\0';
		}
	}
}

/* Starts the ECU; 0 for an external one, -1 if it cannot start. */
/* link = can:IFACE (the loader allows it with ECUs on the bus only) */
static bool is_can(const hs_scenario *s)
{
	return hs_can_link_iface(s->link) != NULL;
}

static pid_t spawn_ecu(const hs_scenario *s, const hs_scenario_opts *o, unsigned port,
		       const hs_motor_params *mp, const char *ecu_log, char *why, size_t why_len)
{
	const bool can = is_can(s);
	char cpr[16], bits[16];
	snprintf(cpr, sizeof cpr, "%u", mp->cpr);
	snprintf(bits, sizeof bits, "%u", mp->counter_bits);
	if (s->ecu == HS_ECU_EXTERNAL || s->ecu == HS_ECU_PIL)
		return 0;
	char link[160], per[32], dur[32], axes[16], exe[PATH_MAX + 16];
	snprintf(axes, sizeof axes, "%u", s->axes ? s->axes : 1);
	snprintf(link, sizeof link, "udp:127.0.0.1:%u", port);
	if (can)
		snprintf(link, sizeof link, "%s", s->link);
	snprintf(per, sizeof per, "%.0f", s->period_s * 1e6);
	snprintf(dur, sizeof dur, "%.9g", s->duration_s);
	char cmd[2048];
	if (s->ecu == HS_ECU_COMMAND) {
		fill_command(s->ecu_command, cmd, sizeof cmd, link, port, per, dur);
	} else if (o && o->ecu_exe) {
		snprintf(exe, sizeof exe, "%s", o->ecu_exe);
	} else {
		char dir[PATH_MAX];
		if (!exe_dir(dir, sizeof dir)) {
			snprintf(why, why_len, "cannot find the folder of the running program");
			return -1;
		}
		snprintf(exe, sizeof exe, "%s/hilsim-ecu", dir);
	}
	char args[512];
	char *argv[64];
	int n = 0;
	if (s->ecu == HS_ECU_REFERENCE) {
		if (access(exe, X_OK) != 0) {
			snprintf(why, why_len, "the reference ECU %.300s: %s", exe,
				 strerror(errno));
			return -1;
		}
		argv[n++] = exe;
		argv[n++] = "-q";
		argv[n++] = "--link";
		argv[n++] = link;
		argv[n++] = "--period";
		argv[n++] = per;
		argv[n++] = "--setpoint";
		argv[n++] = (char *)s->setpoint;
		argv[n++] = "--duration";
		argv[n++] = dur;
		argv[n++] = "--axes";
		argv[n++] = axes;
		if (ecu_log) {
			argv[n++] = "--log";
			argv[n++] = (char *)ecu_log;
		}
		if (can) { /* no INFO on CAN: the encoder from the motor, the rest from the map */
			argv[n++] = "--dbc";
			argv[n++] = (char *)s->can_dbc;
			argv[n++] = "--map";
			argv[n++] = (char *)s->can_map;
			argv[n++] = "--cpr";
			argv[n++] = cpr;
			argv[n++] = "--counter-bits";
			argv[n++] = bits;
			if (mp->duty_mode == HS_DUTY_BIPOLAR)
				argv[n++] = "--bipolar";
		}
		if (!s->realtime) {
			argv[n++] = "--lockstep";
			argv[n++] = "--timeout-ms";
			argv[n++] = "20";
		}
		snprintf(args, sizeof args, "%s", s->ecu_args);
		for (char *save, *tok = strtok_r(args, " ", &save); tok && n < 62;
		     tok = strtok_r(NULL, " ", &save))
			argv[n++] = tok;
		argv[n] = NULL;
	}
	pid_t pid = fork();
	if (pid < 0) {
		snprintf(why, why_len, "fork: %s", strerror(errno));
		return -1;
	}
	if (pid > 0)
		return pid;
	if (s->ecu == HS_ECU_COMMAND) {
		if (chdir(s->dir) != 0)
			_exit(127);
		execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
		_exit(127);
	}
	execv(exe, argv);
	_exit(127);
}

/* The session on the endpoint the scenario's link names (a PIL run's:
 * the serial line on QEMU's pty), its CAN faults wired in. */
static hs_status open_session(const hs_scenario *s, const char *spec, const hs_hil_cfg *cfg,
			      hs_faults *faults, bool timed, hs_hil **h, hs_err *err)
{
	hs_endpoint_opts eo;
	hs_endpoint_opts_defaults(&eo, cfg->n_axes, cfg->dt_s);
	eo.wall_s = timed ? cfg->dt_s * (s->ecu == HS_ECU_PIL ? (double)s->time_scale : 1.0) : 0;
	eo.telemetry = cfg->telemetry;
	eo.session_reset = cfg->allow_reset;
	eo.reply_on_command = cfg->reply_on_command;
	eo.lockstep = !timed;
	eo.dbc = hs_can_link_iface(spec) ? s->can_dbc : NULL;
	eo.map = hs_can_link_iface(spec) ? s->can_map : NULL;
	eo.faults = faults;
	eo.option_prefix = "";
	hs_endpoint *ep = NULL;
	hs_status st = hs_endpoint_open(spec, &eo, &ep, err);
	if (st) {
		hs_err e2 = *err;
		return hs_fail(err, st, "%s:%d: [scenario] link = %s: %s", s->path, s->link_line,
			       s->link, e2.msg);
	}
	if ((st = hs_hil_new(cfg, ep, h, err)))
		hs_endpoint_close(ep);
	return st;
}

static int wait_child(pid_t pid, double timeout_s)
{
	if (pid <= 0)
		return 0;
	double until = hs_mono_s() + timeout_s;
	int status;
	struct timespec nap = {0, 10 * 1000 * 1000};
	while (waitpid(pid, &status, WNOHANG) == 0) {
		if (hs_mono_s() > until) {
			kill(pid, SIGKILL);
			waitpid(pid, &status, 0);
			return -1;
		}
		nanosleep(&nap, NULL);
	}
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* ---- lockstep in a thread, so the caller's thread can watch the ECU ---- */

typedef struct lockstep_job {
	hs_hil *h;
	hs_status st;
	atomic_bool done;
} lockstep_job;

static void *lockstep_main(void *arg)
{
	lockstep_job *j = arg;
	j->st = hs_hil_lockstep(j->h, 3000, START_TIMEOUT_MS);
	atomic_store(&j->done, true);
	return NULL;
}

/* ---- kind = pil: the firmware in QEMU ---- */

/* The firmware the file names, the caller's, or the one the build made. */
static bool pil_firmware(const hs_scenario *s, const hs_scenario_opts *o, char *fw, size_t cap)
{
	if (s->ecu_firmware[0]) {
		snprintf(fw, cap, "%s", s->ecu_firmware);
		return true;
	}
	if (o && o->firmware) {
		snprintf(fw, cap, "%s", o->firmware);
		return true;
	}
	char dir[PATH_MAX];
	return exe_dir(dir, sizeof dir) && hs_pil_default_firmware(dir, fw, cap);
}

/* Starts QEMU with the scenario's setpoint, gains and duration; *link gets
 * the serial link on its pty. */
static hs_status pil_start(const hs_scenario *s, const hs_scenario_opts *o, const char *dir,
			   hs_pil **pil, char *link, size_t cap, hs_scenario_result *out,
			   hs_err *err)
{
	char fw[PATH_MAX + 64];
	if (!pil_firmware(s, o, fw, sizeof fw))
		return hs_fail(err, HS_ERR_IO,
			       "%s: [ecu] kind = pil: no firmware = given and none built beside "
			       "the running program (firmware/hilsim-fw.elf)",
			       s->path);
	hs_pil_cfg pc = {.firmware = fw, .dir = dir};
	hs_status st =
	    hs_pil_params(s->setpoint, s->ecu_args, s->duration_s, s->time_scale, &pc.params, err);
	if (!st)
		st = hs_pil_start(&pc, pil, err);
	if (st) {
		hs_err e2 = *err;
		return hs_fail(err, st, "%s: [ecu] %s", s->path, e2.msg);
	}
	snprintf(link, cap, "serial:%s:921600", hs_pil_pty(*pil));
	size_t nl = strlen(out->note); /* after the plant's, if there is one */
	snprintf(out->note + nl, sizeof out->note - nl,
		 "%skind = pil: free-run, time scale %u (each %.0f us period lasts %.0f us)%s",
		 nl ? "; " : "", s->time_scale, s->period_s * 1e6,
		 s->period_s * 1e6 * s->time_scale,
		 s->realtime ? "" : "; mode = lockstep does not apply: the firmware paces itself");
	return HS_OK;
}

/* QEMU down; its files gone if they were in a folder of our own. */
static void pil_cleanup(hs_pil *pil, const char *tmp)
{
	hs_pil_stop(pil);
	if (!tmp)
		return;
	static const char *const files[] = {"console.log", "qemu.log", "params.bin"};
	char path[PATH_MAX];
	for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
		snprintf(path, sizeof path, "%s/%s", tmp, files[k]);
		unlink(path);
	}
	rmdir(tmp);
}

/* One look at the firmware: QEMU gone, or no HELLO in time, ends the run
 * with the console's last lines. */
static bool pil_watch(hs_pil *pil, hs_hil *h, double t_start, hs_scenario_result *out)
{
	int status;
	hs_endpoint_counts lc;
	hs_endpoint_counts_get(hs_hil_endpoint(h), &lc);
	const char *why = !hs_pil_alive(pil, &status) ? "QEMU exited"
			  : lc.infos_sent == 0 && hs_mono_s() - t_start > 10.0
			      ? "no HELLO within 10 s"
			      : NULL;
	if (!why || out->error[0])
		return !why;
	char tail[384];
	hs_pil_console_tail(pil, 3, tail, sizeof tail);
	for (char *c = tail; *c; c++)
		if (*c == '\n')
			*c = '|';
	snprintf(out->error, sizeof out->error, "the firmware: %s (status %d); its console: %s",
		 why, status, tail[0] ? tail : "(nothing)");
	return false;
}

/* The firmware boots and says HELLO; the link answers with INFO here, on
 * this thread, before the engine starts: so the plant starts with the
 * firmware's loop, and the scenario's times (plant) and the assertions'
 * (firmware) agree to a period. False: it never did (out->error says). */
static bool pil_await_hello(hs_pil *pil, hs_hil *h, hs_engine_cfg *ec, hs_scenario_result *out)
{
	double t0 = hs_mono_s();
	int got = 0;
	int64_t at = 0;
	while (got == 0 && pil_watch(pil, h, t0, out))
		got = hs_hil_await_command(h, 100, &at);
	if (got != 1 || out->error[0])
		return false;
	/* cycles a tenth of a period after the commands arrive: late enough
	 * that their jitter does not push one into the next cycle, early
	 * enough that the reply (0.6 of a period on QEMU's UART at x8) reaches
	 * the firmware before its next tick */
	ec->align_ns = at + ec->period_ns / 10;
	return true;
}

/* ---- the ECU's clock ---- */

static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

bool hs_seq_offset(const double *t_s, const double *seq, size_t n, double dt_s, double *offset_s,
		   double *end_s)
{
	*offset_s = *end_s = 0.0;
	double *d = malloc((n + 1) * sizeof *d), last = 0.0;
	size_t m = 0;
	for (size_t r = 0; d && r < n; r++)
		if (seq[r] > 0) {
			d[m++] = t_s[r] - (seq[r] - 1.0) * dt_s;
			last = fmax(last, seq[r]);
		}
	if (m) {
		qsort(d, m, sizeof *d, cmp_d);
		*offset_s = d[m / 2];
		*end_s = (last - 1.0) * dt_s;
	}
	free(d);
	return m > 0;
}

hs_status hs_ecu_log_offset(const char *path, double *offset_s, double *end_s, hs_err *err)
{
	hs_csv t;
	*offset_s = 0.0;
	*end_s = 0.0;
	hs_status st = hs_csv_read(path, &t, err);
	if (st)
		return st;
	int ct = hs_csv_col(&t, "t_s"), cs = hs_csv_col(&t, "sim_t_s");
	if (ct < 0 || cs < 0) {
		hs_csv_free(&t);
		return hs_fail(err, HS_ERR_PARSE, "%s: needs columns t_s and sim_t_s", path);
	}
	double *d = malloc((t.nrows + 1) * sizeof *d);
	if (!d) {
		hs_csv_free(&t);
		return hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
	}
	size_t n = 0;
	for (size_t r = 0; r < t.nrows; r++)
		if (hs_csv_at(&t, r, (size_t)cs) >= 0.0)
			d[n++] = hs_csv_at(&t, r, (size_t)cs) - hs_csv_at(&t, r, (size_t)ct);
	*end_s = t.nrows ? hs_csv_at(&t, t.nrows - 1, (size_t)ct) : 0.0;
	qsort(d, n, sizeof *d, cmp_d);
	*offset_s = n ? d[n / 2] : 0.0;
	free(d);
	hs_csv_free(&t);
	return HS_OK;
}

/* ---- judging ---- */

static void judge(const hs_scenario *s, hs_scenario_result *out)
{
	size_t n = out->n_rows;
	double *buf = malloc(5 * (n + 1) * sizeof *buf);
	hs_profile sp;
	hs_err perr;
	bool have_sp = hs_profile_parse(s->setpoint, &sp, &perr) == HS_OK;
	for (int k = 0; k < s->n_asserts; k++) {
		const hs_assertion *a = &s->assertion[k];
		hs_assert_result *ar = &out->assertion[k];
		if (!buf || !have_sp) {
			*ar = (hs_assert_result){.pass = false, .measured = NAN};
			snprintf(ar->detail, sizeof ar->detail, "%.200s",
				 buf ? perr.msg : "out of memory");
		} else {
			double *t = buf, *rpm = buf + n, *du = buf + 2 * n, *cur = buf + 3 * n;
			double *wc = buf + 4 * n;
			bool thermal = false;
			size_t m = 0;
			for (size_t r = 0; r < n; r++) {
				const hs_trace_row *row = &out->rows[r];
				if (row->axis != a->axis)
					continue;
				t[m] = row->t_s;
				rpm[m] = row->s.omega_rad_s * HS_RPM_PER_RAD_S;
				du[m] = row->s.duty;
				cur[m] = row->s.current_A;
				wc[m] = row->s.winding_C;
				thermal |= !isnan(wc[m]);
				m++;
			}
			hs_assert_eval(s, a, t, rpm, du, cur, thermal ? wc : NULL, m, &sp,
				       out->offset_s, &out->counts, ar);
		}
		out->n_failed += !ar->pass;
	}
	if (have_sp)
		hs_profile_free(&sp);
	free(buf);
}

/* ---- the run ---- */

static void progress(const hs_scenario_opts *o, const hs_scenario *s, double f);

/* One look at a running session from the caller's thread: reap an ECU
 * that ended (one that ended before its first command ends the run with
 * an error), show progress, nap 5 ms. */
static void watch(hs_hil *h, const hs_scenario *s, const hs_scenario_opts *opts, uint64_t steps,
		  pid_t *ecu, hs_scenario_result *out, double *shown)
{
	int status;
	if (*ecu > 0 && waitpid(*ecu, &status, WNOHANG) == *ecu) {
		out->ecu_exit = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
		*ecu = -2; /* reaped */
		hs_endpoint_counts ec;
		hs_endpoint_counts_get(hs_hil_endpoint(h), &ec);
		if (ec.commands == 0) {
			snprintf(out->error, sizeof out->error,
				 "the ECU exited with %d before sending a command", out->ecu_exit);
			hs_hil_stop(h);
		}
	}
	if (hs_mono_s() - *shown > 0.25) {
		*shown = hs_mono_s();
		hs_hil_counts hc;
		hs_hil_counts_get(h, &hc);
		progress(opts, s, (double)hc.steps / (double)steps);
	}
	struct timespec nap = {0, 5 * 1000 * 1000};
	nanosleep(&nap, NULL);
}

static void progress(const hs_scenario_opts *o, const hs_scenario *s, double f)
{
	if (o && o->progress)
		o->progress(o->progress_ctx, s, f > 1.0 ? 1.0 : f);
}

/* The counts of a finished session into out; returns the trace rows lost. */
static uint64_t collect(hs_hil *h, const hs_faults *faults, hs_scenario_result *out)
{
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	out->steps = hc.steps;
	out->slipped_steps = hc.slipped_steps;
	out->deferred = hc.deferred;
	out->counts.timeouts = hc.timeouts;
	hs_faults_stats(faults, &out->faults);
	return hc.trace_dropped;
}

/* An in-process ECU (loaded, or the built-in one) and the plant in one
 * loop: the offline driver, the ECU as command source and reply sink. */
static hs_status run_in_process(hs_inproc_ecu *p, const hs_hil_cfg *cfg, const hs_faults *faults,
				const hs_scenario_opts *opts, hs_scenario_result *out,
				uint64_t *rows_lost, hs_err *err)
{
	hs_endpoint *ep = NULL;
	hs_hil *h = NULL;
	/* the offline driver drains the trace every 256 cycles, on this
	 * thread: a ring of 512 cycles of rows will do, and a campaign of
	 * short runs does not prefault 13 MB for each */
	hs_hil_cfg c = *cfg;
	c.trace_capacity = (size_t)1 << 13;
	while (c.trace_capacity < 512u * c.n_axes)
		c.trace_capacity <<= 1;
	hs_status st = hs_inproc_ecu_endpoint(p, &ep, err);
	if (!st && (st = hs_hil_new(&c, ep, &h, err)))
		hs_endpoint_close(ep);
	if (!st) {
		tap_started(opts, h);
		while (!hs_hil_offline(h, 1u << 10))
			if (hs_endpoint_peer_gone(ep))
				hs_hil_stop(h);
		tap_stopped(opts, h);
		*rows_lost = collect(h, faults, out);
	}
	out->ecu_bad_duties = hs_inproc_ecu_bad_duties(p);
	if (hs_inproc_ecu_error(p))
		snprintf(out->error, sizeof out->error,
			 "the ECU's step returned %d at step %" PRIu64, hs_inproc_ecu_error(p),
			 out->steps);
	hs_hil_free(h);
	return st;
}

/* [ecu] kind = builtin: the reference ECU and the plant in one loop, no
 * sockets (the offline driver), the same bytes as over lockstep UDP. */
static hs_status run_builtin(const hs_scenario *s, const hs_hil_cfg *cfg, const hs_faults *faults,
			     const hs_scenario_opts *opts, const char *ecu_log,
			     hs_scenario_result *out, uint64_t *rows_lost, hs_err *err)
{
	hs_refecu_cfg rc = {.duration_s = s->duration_s};
	hs_ctl_cfg_defaults(&rc.ctl);
	rc.ctl.period_s = s->period_s;
	rc.ctl.axes = cfg->n_axes;
	rc.ctl.cpr = cfg->motor.cpr; /* what INFO would have said */
	rc.ctl.counter_bits = cfg->motor.counter_bits;
	rc.ctl.bipolar = cfg->motor.duty_mode == HS_DUTY_BIPOLAR;
	hs_status st = hs_ctl_parse_args(s->ecu_args, &rc.ctl, err);
	if (st) {
		hs_err e2 = *err;
		return hs_fail(err, st, "%s: [ecu] args: %s", s->path, e2.msg);
	}
	hs_profile sp;
	if ((st = hs_profile_parse(s->setpoint, &sp, err)))
		return st;
	rc.setpoint = &sp;
	rc.log = ecu_log ? fopen(ecu_log, "w") : NULL;
	hs_refecu *ecu = NULL;
	hs_inproc_ecu *p = NULL;
	if (!(st = hs_refecu_new(&rc, &ecu, err)) &&
	    !(st = hs_inproc_ecu_from(hs_refecu_plugin(), ecu, cfg->n_axes, s->period_s,
				      cfg->max_steps, &p, err)))
		st = run_in_process(p, cfg, faults, opts, out, rows_lost, err);
	hs_inproc_ecu_close(p);
	hs_refecu_free(ecu);
	if (rc.log)
		fclose(rc.log);
	hs_profile_free(&sp);
	return st;
}

/* [ecu] kind = plugin: your ECU, dlopen-ed, stepped with the plant in
 * one loop. */
static hs_status run_plugin(const hs_scenario *s, const hs_hil_cfg *cfg, const hs_faults *faults,
			    const hs_scenario_opts *opts, hs_scenario_result *out,
			    uint64_t *rows_lost, hs_err *err)
{
	hs_info info;
	hs_hil_cfg_info(cfg, &info);
	info.policy = HS_POLICY_LOCKSTEP;
	hs_inproc_ecu *p;
	hs_status st = hs_inproc_ecu_open(s->ecu_plugin, &info, s->ecu_args, s->period_s,
					  cfg->max_steps, &p, err);
	if (st) {
		hs_err e2 = *err; /* the message is rewritten from a copy */
		return hs_fail(err, st, "%s: [ecu] %s", s->path, e2.msg);
	}
	st = run_in_process(p, cfg, faults, opts, out, rows_lost, err);
	hs_inproc_ecu_close(p);
	return st;
}

/* plant = FMU: opened, timed (refused in real time over the map's share of
 * the period unless forced), its INFO motor on every axis. */
static hs_status fmu_plant_open(const hs_scenario *s, const hs_scenario_opts *opts,
				hs_fmu_plant **fp, hs_motor_params *mp, hs_scenario_result *out,
				hs_err *err)
{
	hs_err e;
	hs_status st;
	if (s->n_motor_sets)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: motor.%s: the plant is an FMU (plant = %s); its parameters go "
			       "in the map's [parameters]",
			       s->path, s->motor_set[0][0], s->plant);
	hs_fmu_opts lim;
	hs_fmu_opts_defaults(&lim);
	lim.in_process = opts->fmu_in_process;
	if ((st =
		 hs_fmu_plant_new_opts(s->plant, s->plant_map, NULL, 0, s->period_s, &lim, fp, &e)))
		return hs_fail(err, st, "%s:%d: [scenario] plant = %s: %s", s->path, s->plant_line,
			       s->plant, e.msg);
	unsigned axes = hs_fmu_plant_axes(*fp);
	hs_fmu_timing t;
	if ((st = hs_fmu_plant_warmup(*fp, &t, &e)))
		st = hs_fail(err, st, "%s: plant warm-up: %s", s->path, e.msg);
	else if (s->axes != axes && s->axes != 1)
		st = hs_fail(err, HS_ERR_INVALID,
			     "%s: [scenario] axes = %u, but the plant map %s binds %u axes",
			     s->path, s->axes, s->plant_map, axes);
	else if ((s->realtime || s->ecu == HS_ECU_PIL) &&
		 t.p99_us > t.limit_fraction * s->period_s * 1e6 && !(opts && opts->force_timing))
		st =
		    hs_fail(err, HS_ERR_INVALID,
			    "%s: the FMU's warm-up doStep p99 (%.2f us) is over %.0f%% of the "
			    "period (%.0f us): it would miss deadlines (hilsim test --force-timing "
			    "starts anyway)",
			    s->path, t.p99_us, 100 * t.limit_fraction, s->period_s * 1e6);
	if (st) {
		hs_fmu_plant_free(*fp);
		*fp = NULL;
		return st;
	}
	for (unsigned k = 0; k < axes; k++)
		hs_fmu_plant_info_motor(*fp, &mp[k]);
	snprintf(out->note, sizeof out->note,
		 "plant FMU %.120s: warm-up doStep p50 %.2f us, p99 %.2f us, max %.2f us; period "
		 "%.0f us",
		 hs_fmu_model_name(hs_fmu_plant_fmu(*fp)), t.p50_us, t.p99_us, t.max_us,
		 s->period_s * 1e6);
	return HS_OK;
}

hs_status hs_scenario_run(const hs_scenario *s, const hs_scenario_opts *opts,
			  hs_scenario_result *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	double t_start = hs_mono_s();
	unsigned axes = s->axes ? s->axes : 1;
	hs_motor_params mp[HS_PROTO_MAX_AXES];
	hs_status st = HS_OK;
	hs_fmu_plant *fp = NULL;
	if (s->plant[0]) {
		if ((st = fmu_plant_open(s, opts, &fp, mp, out, err)))
			return st;
		axes = hs_fmu_plant_axes(fp);
	}
	for (unsigned k = 0; !fp && !st && k < axes; k++) {
		const char *name = s->axis_motor[k][0] ? s->axis_motor[k] : s->motor;
		if (!(st = hs_motor_load(name, &mp[k], err)))
			for (int j = 0; !st && j < s->n_motor_sets; j++)
				if ((st = hs_motor_set_key(&mp[k], s->motor_set[j][0],
							   s->motor_set[j][1], err))) {
					hs_err e2 = *err;
					return hs_fail(err, st, "%s: --set %s", s->path, e2.msg);
				}
		if (st) {
			hs_err e2 = *err;
			if (s->axis_motor[k][0])
				return hs_fail(err, st, "%s:%d: [scenario] motor_%u = %s: %s",
					       s->path, s->axis_motor_line[k], k, name, e2.msg);
			return hs_fail(err, st, "%s:%d: [scenario] motor = %s: %s", s->path,
				       s->motor_line, name, e2.msg);
		}
	}
	/* a winding temperature needs a motor that has one */
	for (int k = 0; k < s->n_asserts; k++) {
		const hs_assertion *a = &s->assertion[k];
		if (a->kind == HS_A_MAX_WINDING &&
		    (fp || (a->axis < axes && !hs_motor_has_thermal(&mp[a->axis])))) {
			hs_fmu_plant_free(fp);
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "%s:%d: [assert %s] type = max_winding_temp: axis %u's %s "
			    "has no [thermal] model (Rth_winding_housing_K_per_W and the "
			    "rest: docs/plant.md)",
			    s->path, a->line, a->name, a->axis, fp ? "FMU plant" : "motor");
		}
	}

	char trace_path[PATH_MAX], ecu_log[PATH_MAX];
	const char *dir = opts ? opts->out_dir : NULL;
	run_trace tr = {.opts = opts};
	FILE *tf = NULL;
	if (dir) {
		snprintf(trace_path, sizeof trace_path, "%s/trace.csv", dir);
		snprintf(ecu_log, sizeof ecu_log, "%s/ecu.csv", dir);
		unlink(ecu_log);
		tf = fopen(trace_path, "w");
		if (!tf) {
			hs_fmu_plant_free(fp);
			return hs_fail(err, HS_ERR_IO, "%s: cannot write: %s", trace_path,
				       strerror(errno));
		}
		hs_trace_csv_init(&tr.csv, tf, hs_trace_cols_for(HS_TRACE_COLS_HIL, mp, axes));
		tr.to_file = true;
	}

	hs_hil_cfg cfg;
	hs_hil_cfg_defaults(&cfg);
	cfg.motor = mp[0];
	cfg.axis_motor = mp;
	cfg.n_axes = axes;
	cfg.solver = s->solver;
	cfg.dt_s = s->period_s;
	cfg.watchdog_periods = s->watchdog;
	cfg.max_steps = (uint64_t)llround(s->duration_s / s->period_s) + 1;
	cfg.trace_sink = (hs_trace_sink){.fn = on_row, .ctx = &tr};
	if (fp)
		cfg.plant_model = hs_fmu_plant_model(fp);

	hs_faults *faults = NULL;
	hs_hil *h = NULL;
	hs_engine *e = NULL;
	pid_t ecu = -1;
	hs_pil *pil = NULL;
	const bool is_pil = s->ecu == HS_ECU_PIL;
	const char *link_spec = s->link;
	char pil_link[128], pil_tmp[] = "/tmp/hilsim-pil-XXXXXX";
	bool pil_tmp_made = false;
	uint64_t rows_lost = 0;
	bool tap_on = false; /* tap_started said, tap_stopped not yet */
	if ((st = hs_faults_new(s, mp, s->solver, s->period_s, &faults, err))) {
		hs_err e2 = *err; /* its messages that name a line name the file */
		if (strncmp(e2.msg, s->path, strlen(s->path)) != 0)
			hs_fail(err, st, "%s: %s", s->path, e2.msg);
		goto config_fail;
	}
	cfg.hooks = hs_faults_hooks(faults);
	if (is_pil) {
		hs_faults_set_time_scale(faults, s->time_scale);
		/* the emulated UART is the bottleneck: replies without telemetry
		 * (12 bytes an axis less) unless the law's current limit reads it */
		cfg.telemetry = hs_pil_needs_telemetry(s->ecu_args);
		/* room for QEMU's boot and the HELLO (5 s of wall time); the run
		 * ends once the firmware has stopped commanding */
		cfg.max_steps += (uint64_t)llround(5.0 / (s->period_s * s->time_scale));
		if (!dir && !(pil_tmp_made = mkdtemp(pil_tmp) != NULL)) {
			st = hs_fail(err, HS_ERR_IO, "%s: a folder for QEMU: %s", s->path,
				     strerror(errno));
			goto config_fail;
		}
		if ((st = pil_start(s, opts, dir ? dir : pil_tmp, &pil, pil_link, sizeof pil_link,
				    out, err)))
			goto config_fail;
		link_spec = pil_link;
	}
	if (s->ecu == HS_ECU_BUILTIN || s->ecu == HS_ECU_PLUGIN) {
		st = s->ecu == HS_ECU_BUILTIN
			 ? run_builtin(s, &cfg, faults, opts, dir ? ecu_log : NULL, out, &rows_lost,
				       err)
			 : run_plugin(s, &cfg, faults, opts, out, &rows_lost, err);
		if (st)
			goto config_fail;
		goto judge_it;
	}
	if ((st = open_session(s, link_spec, &cfg, faults, s->realtime || is_pil, &h, err)))
		goto config_fail;
	unsigned port = hs_endpoint_local_port(hs_hil_endpoint(h));
	uint64_t steps = cfg.max_steps;
	tap_started(opts, h);
	tap_on = true;

	if (s->realtime || is_pil) {
		hs_engine_cfg ec;
		hs_engine_cfg_defaults(&ec);
		ec.period_ns = llround(s->period_s * 1e9) * (is_pil ? (int64_t)s->time_scale : 1);
		ec.policy = (hs_overrun_policy)s->overrun;
		if (geteuid() == 0) {
			ec.priority = 80;
			ec.lock_memory = true;
		}
		hs_engine_ops ops = hs_hil_engine_ops(h);
		/* locking memory can take seconds: before the firmware's loop
		 * starts, not between its first command and the first cycle */
		char rt_line[128];
		if (is_pil && ec.lock_memory)
			(void)hs_rt_lock_memory(rt_line,
						sizeof rt_line); /* the engine reports it */
		if (is_pil && !pil_await_hello(pil, h, &ec, out))
			goto judge_it;
		if ((st = hs_engine_new(&ec, &ops, &e, err)) || (st = hs_engine_start(e, err)))
			goto config_fail;
		ecu = spawn_ecu(s, opts, port, &mp[0], dir ? ecu_log : NULL, out->error,
				sizeof out->error);
		if (ecu < 0) {
			hs_engine_stop(e);
		}
		double shown = hs_mono_s(), pil_t0 = shown, last_cmd_s = shown;
		uint64_t last_cmds = 0;
		while (hs_engine_running(e)) {
			hs_engine_drain(e, opts ? opts->tap_cycle : NULL,
					opts ? opts->tap_ctx : NULL);
			hs_hil_trace_drain(h);
			watch(h, s, opts, steps, &ecu, out, &shown);
			if (is_pil) {
				hs_endpoint_counts lc;
				hs_endpoint_counts_get(hs_hil_endpoint(h), &lc);
				if (lc.commands != last_cmds) {
					last_cmds = lc.commands;
					last_cmd_s = hs_mono_s();
				}
				/* the firmware has finished (or gone): 100 periods of quiet */
				bool quiet =
				    last_cmds > 0 && hs_mono_s() - last_cmd_s > 0.1 * s->time_scale;
				if (!pil_watch(pil, h, pil_t0, out) || quiet)
					hs_engine_stop(e);
			}
		}
		hs_engine_join(e);
		hs_engine_drain(e, opts ? opts->tap_cycle : NULL, opts ? opts->tap_ctx : NULL);
		hs_hil_trace_drain(h);
		hs_engine_counts c;
		hs_engine_counts_get(e, &c);
		out->counts.overruns = c.overruns;
		out->counts.missed = c.missed;
	} else {
		ecu = spawn_ecu(s, opts, port, &mp[0], dir ? ecu_log : NULL, out->error,
				sizeof out->error);
		lockstep_job job = {.h = h};
		pthread_t th;
		bool started = ecu >= 0 && pthread_create(&th, NULL, lockstep_main, &job) == 0;
		double shown = hs_mono_s();
		while (started && !atomic_load(&job.done)) {
			watch(h, s, opts, steps, &ecu, out, &shown);
		}
		if (started) {
			pthread_join(th, NULL);
			if (job.st == HS_ERR_TIMEOUT && !out->error[0])
				snprintf(out->error, sizeof out->error,
					 "no command from the ECU within %d s",
					 START_TIMEOUT_MS / 1000);
		}
	}
	if (ecu > 0)
		out->ecu_exit = wait_child(ecu, 10.0);
	tap_stopped(opts, h);
	tap_on = false;
	rows_lost = collect(h, faults, out);
	hs_engine_free(e);
	e = NULL;
	hs_hil_free(h);
	h = NULL;
judge_it:
	if (tap_on) /* a PIL run that never started */
		tap_stopped(opts, h);
	tap_on = false;
	if (tf) {
		if (fclose(tf) != 0 && !out->error[0])
			snprintf(out->error, sizeof out->error, "%.400s: write failed", trace_path);
		tf = NULL;
	}
	out->rows = tr.rows;
	out->n_rows = tr.n;
	tr.rows = NULL;
	if (!out->error[0] && tr.oom)
		snprintf(out->error, sizeof out->error, "out of memory for the trace rows");
	if (!out->error[0] && rows_lost)
		snprintf(out->error, sizeof out->error, "%" PRIu64 " trace rows lost", rows_lost);
	if (!out->error[0] && fp && hs_fmu_plant_error(fp))
		snprintf(out->error, sizeof out->error, "the plant stopped: %.480s",
			 hs_fmu_plant_error(fp));
	if (!out->error[0] && s->ecu != HS_ECU_EXTERNAL && out->ecu_exit != 0)
		snprintf(out->error, sizeof out->error, "the ECU exited with %d", out->ecu_exit);
	if (!out->error[0] && (is_pil || (is_can(s) && s->realtime))) {
		double *ts = malloc((tr.n + 1) * sizeof *ts),
		       *seq = malloc((tr.n + 1) * sizeof *seq), end;
		size_t m = 0;
		for (size_t r = 0; ts && seq && r < tr.n; r++)
			if (out->rows[r].axis == 0) {
				ts[m] = out->rows[r].t_s;
				seq[m++] = out->rows[r].cmd_seq;
			}
		if (!ts || !seq || !hs_seq_offset(ts, seq, m, s->period_s, &out->offset_s, &end))
			snprintf(out->error, sizeof out->error, "the firmware sent no command");
		free(ts);
		free(seq);
	}
	if (!out->error[0] && s->realtime && s->ecu == HS_ECU_REFERENCE && dir && !is_can(s)) {
		double end;
		hs_err oe;
		if (hs_ecu_log_offset(ecu_log, &out->offset_s, &end, &oe))
			snprintf(out->error, sizeof out->error, "%s", oe.msg);
	}
	out->ran = !out->error[0];
	if (out->ran)
		judge(s, out);
	out->seconds = hs_mono_s() - t_start;
	progress(opts, s, 1.0);
	hs_engine_free(e);
	hs_hil_free(h);
	hs_faults_free(faults);
	hs_fmu_plant_free(fp);
	pil_cleanup(pil, pil_tmp_made ? pil_tmp : NULL);
	return HS_OK;

config_fail:
	if (tap_on)
		tap_stopped(opts, h);
	pil_cleanup(pil, pil_tmp_made ? pil_tmp : NULL);
	hs_hil_free(h);
	h = NULL;
	if (tf)
		fclose(tf);
	free(tr.rows);
	hs_engine_free(e);
	hs_hil_free(h);
	hs_faults_free(faults);
	hs_fmu_plant_free(fp);
	return st;
}

void hs_scenario_result_free(hs_scenario_result *r)
{
	free(r->rows);
	r->rows = NULL;
	r->n_rows = 0;
}
