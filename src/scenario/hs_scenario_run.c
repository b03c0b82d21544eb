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
#include "hilsim/config.h"
#include "hilsim/ecu_process.h"
#include "hilsim/endpoint.h"
#include "hilsim/inproc_ecu.h"
#include "hilsim/pil.h"
#include "hilsim/plant_file.h"
#include "hilsim/refecu.h"
#include "hilsim/scenario.h"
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

/* A link that carries the ECU's own frames through a matrix (can:IFACE;
 * the loader allows it with ECUs on the bus only) */
static bool matrix_link(const hs_scenario *s)
{
	return hs_endpoint_spec_matrix(s->link);
}

/* The words hilsim-ecu gets for this scenario; their strings live in a. */
typedef struct ecu_words {
	char exe[PATH_MAX + 16], link[160], per[32], dur[32], axes[16], cpr[16], bits[16];
	char args[512];
	char *argv[64];
} ecu_words;

static void reference_argv(const hs_scenario *s, const hs_motor_params *mp, const char *ecu_log,
			   ecu_words *a)
{
	int n = 0;
	char **v = a->argv;
	v[n++] = a->exe;
	v[n++] = "-q";
	v[n++] = "--link";
	v[n++] = a->link;
	v[n++] = "--period";
	v[n++] = a->per;
	v[n++] = "--setpoint";
	v[n++] = (char *)s->setpoint;
	v[n++] = "--duration";
	v[n++] = a->dur;
	v[n++] = "--axes";
	v[n++] = a->axes;
	if (ecu_log) {
		v[n++] = "--log";
		v[n++] = (char *)ecu_log;
	}
	if (matrix_link(
		s)) { /* no INFO on CAN: the encoder from the motor, the rest from the map */
		v[n++] = "--dbc";
		v[n++] = (char *)s->can_dbc;
		v[n++] = "--map";
		v[n++] = (char *)s->can_map;
		v[n++] = "--cpr";
		v[n++] = a->cpr;
		v[n++] = "--counter-bits";
		v[n++] = a->bits;
		if (mp->duty_mode == HS_DUTY_BIPOLAR)
			v[n++] = "--bipolar";
	}
	if (!s->realtime) {
		v[n++] = "--lockstep";
		v[n++] = "--timeout-ms";
		v[n++] = "20";
	}
	snprintf(a->args, sizeof a->args, "%s", s->ecu_args);
	for (char *save, *tok = strtok_r(a->args, " ", &save); tok && n < 62;
	     tok = strtok_r(NULL, " ", &save))
		v[n++] = tok;
	v[n] = NULL;
}

/* Starts the scenario's ECU process (the reference ECU, or [ecu] command)
 * as ep's peer; an external or PIL ECU is none. False (why says) if it
 * cannot start. */
static bool start_ecu(const hs_scenario *s, const hs_scenario_opts *o, hs_endpoint *ep,
		      const hs_motor_params *mp, const char *ecu_log, hs_ecu_process **ecu,
		      char *why, size_t why_len)
{
	*ecu = NULL;
	if (s->ecu == HS_ECU_EXTERNAL || s->ecu == HS_ECU_PIL)
		return true;
	unsigned port = hs_endpoint_local_port(ep);
	ecu_words a;
	snprintf(a.axes, sizeof a.axes, "%u", s->axes ? s->axes : 1);
	snprintf(a.link, sizeof a.link, "udp:127.0.0.1:%u", port);
	if (matrix_link(s))
		snprintf(a.link, sizeof a.link, "%s", s->link);
	snprintf(a.per, sizeof a.per, "%.0f", s->period_s * 1e6);
	snprintf(a.dur, sizeof a.dur, "%.9g", s->duration_s);
	snprintf(a.cpr, sizeof a.cpr, "%u", mp->cpr);
	snprintf(a.bits, sizeof a.bits, "%u", mp->counter_bits);
	char cmd[2048];
	if (s->ecu == HS_ECU_COMMAND) {
		fill_command(s->ecu_command, cmd, sizeof cmd, a.link, port, a.per, a.dur);
	} else {
		char dir[PATH_MAX];
		if (o && o->ecu_exe) {
			snprintf(a.exe, sizeof a.exe, "%s", o->ecu_exe);
		} else if (exe_dir(dir, sizeof dir)) {
			snprintf(a.exe, sizeof a.exe, "%s/hilsim-ecu", dir);
		} else {
			snprintf(why, why_len, "cannot find the folder of the running program");
			return false;
		}
		if (access(a.exe, X_OK) != 0) {
			snprintf(why, why_len, "the reference ECU %.300s: %s", a.exe,
				 strerror(errno));
			return false;
		}
		reference_argv(s, mp, ecu_log, &a);
	}
	hs_err e;
	if (hs_ecu_process_start(s->ecu == HS_ECU_COMMAND ? NULL : a.argv, cmd, s->dir, ecu, &e)) {
		snprintf(why, why_len, "%s", e.msg);
		return false;
	}
	hs_ecu_process_attach(*ecu, ep);
	return true;
}

/* The session on the endpoint the scenario's link names, its CAN faults
 * wired in; for kind = pil, the firmware in QEMU on its pty. */
static hs_status open_session(const hs_scenario *s, const hs_pil_cfg *pc, const hs_hil_cfg *cfg,
			      hs_faults *faults, bool timed, hs_hil **h, hs_pil **pil, hs_err *err)
{
	hs_endpoint_opts eo;
	hs_endpoint_opts_defaults(&eo, cfg->n_axes, cfg->dt_s);
	eo.wall_s = timed ? cfg->dt_s * (pc ? (double)s->time_scale : 1.0) : 0;
	eo.telemetry = cfg->telemetry;
	eo.session_reset = cfg->allow_reset;
	eo.reply_on_command = cfg->reply_on_command;
	eo.lockstep = !timed;
	eo.dbc = matrix_link(s) ? s->can_dbc : NULL;
	eo.map = matrix_link(s) ? s->can_map : NULL;
	hs_frame_faults ff = hs_faults_frames(faults);
	eo.frame_faults = faults ? &ff : NULL;
	eo.option_prefix = "";
	hs_endpoint *ep = NULL;
	hs_status st = pc ? hs_pil_endpoint_open(pc, &eo, &ep, pil, err)
			  : hs_endpoint_open(s->link, &eo, &ep, err);
	if (st) {
		hs_err e2 = *err;
		if (pc)
			return hs_fail(err, st, "%s: [ecu] %s", s->path, e2.msg);
		return hs_fail(err, st, "%s:%d: [scenario] link = %s: %s", s->path, s->link_line,
			       s->link, e2.msg);
	}
	if ((st = hs_hil_new(cfg, ep, h, err)))
		hs_endpoint_close(ep);
	return st;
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

/* What QEMU runs: the scenario's setpoint, gains and duration, the
 * firmware into fw. */
static hs_status pil_cfg(const hs_scenario *s, const hs_scenario_opts *o, const char *dir, char *fw,
			 size_t cap, hs_pil_cfg *pc, hs_scenario_result *out, hs_err *err)
{
	if (!pil_firmware(s, o, fw, cap))
		return hs_fail(err, HS_ERR_IO,
			       "%s: [ecu] kind = pil: no firmware = given and none built beside "
			       "the running program (firmware/hilsim-fw.elf)",
			       s->path);
	*pc = (hs_pil_cfg){.firmware = fw, .dir = dir};
	hs_status st =
	    hs_pil_params(s->setpoint, s->ecu_args, s->duration_s, s->time_scale, &pc->params, err);
	if (st) {
		hs_err e2 = *err;
		return hs_fail(err, st, "%s: [ecu] %s", s->path, e2.msg);
	}
	size_t nl = strlen(out->note); /* after the plant's, if there is one */
	snprintf(out->note + nl, sizeof out->note - nl,
		 "%skind = pil: free-run, time scale %u (each %.0f us period lasts %.0f us)%s",
		 nl ? "; " : "", s->time_scale, s->period_s * 1e6,
		 s->period_s * 1e6 * s->time_scale,
		 s->realtime ? "" : "; mode = lockstep does not apply: the firmware paces itself");
	return HS_OK;
}

/* QEMU's files gone, if they were in a folder of our own. */
static void pil_cleanup(const char *tmp)
{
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

/* The firmware boots and says HELLO; the link answers with INFO here, on
 * this thread, before the engine starts: so the plant starts with the
 * firmware's loop, and the scenario's times (plant) and the assertions'
 * (firmware) agree to a period. False: it never did (out->error says). */
static bool pil_await_hello(hs_hil *h, hs_engine_cfg *ec, hs_scenario_result *out)
{
	int got = 0;
	int64_t at = 0;
	const char *gone = NULL;
	while (got == 0 && !(gone = hs_endpoint_peer_gone(hs_hil_endpoint(h))))
		got = hs_hil_await_command(h, 100, &at);
	if (gone)
		snprintf(out->error, sizeof out->error, "%s", gone);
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

/* One run's state across its phases. */
typedef struct run_state {
	const hs_scenario *s;
	const hs_scenario_opts *opts;
	hs_scenario_result *out;
	double t_start;
	hs_motor_params mp[HS_PROTO_MAX_AXES];
	unsigned axes;
	const hs_plant_file_kind *pk; /* plant = FILE: its kind, and it open in fp */
	void *fp;
	const char *dir; /* opts->out_dir, or NULL */
	char trace_path[PATH_MAX], ecu_log[PATH_MAX];
	run_trace tr;
	FILE *tf;
	hs_hil_cfg cfg;
	hs_faults *faults;
	hs_hil *h;
	hs_engine *e;
	hs_ecu_process *ecu; /* the endpoint's peer: h frees it */
	bool ecu_exit_seen;
	bool is_pil, timed;
	hs_pil_cfg pc;
	char fw[PATH_MAX + 64];
	char pil_tmp[32];
	bool pil_tmp_made;
	uint64_t rows_lost;
	bool tap_on; /* tap_started said, tap_stopped not yet */
} run_state;

static void progress(const hs_scenario_opts *o, const hs_scenario *s, double f)
{
	if (o && o->progress)
		o->progress(o->progress_ctx, s, f > 1.0 ? 1.0 : f);
}

/* One look at a running session from the caller's thread: an ECU that
 * ended before its first command ends the run with an error; progress
 * shown; a nap of 5 ms. */
static void watch(run_state *r, double *shown)
{
	int code;
	if (r->ecu && !r->ecu_exit_seen && hs_ecu_process_exited(r->ecu, &code)) {
		r->ecu_exit_seen = true;
		r->out->ecu_exit = code;
		hs_endpoint_counts ec;
		hs_endpoint_counts_get(hs_hil_endpoint(r->h), &ec);
		if (ec.commands == 0) {
			snprintf(r->out->error, sizeof r->out->error,
				 "the ECU exited with %d before sending a command", code);
			hs_hil_stop(r->h);
		}
	}
	if (hs_mono_s() - *shown > 0.25) {
		*shown = hs_mono_s();
		hs_hil_counts hc;
		hs_hil_counts_get(r->h, &hc);
		progress(r->opts, r->s, (double)hc.steps / (double)r->cfg.max_steps);
	}
	struct timespec nap = {0, 5 * 1000 * 1000};
	nanosleep(&nap, NULL);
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

/* plant = FILE (an FMU): opened through its kind, timed (refused in real
 * time over the map's share of the period unless forced), its INFO motor on
 * every axis. */
static hs_status plant_file_open(const hs_scenario *s, const hs_scenario_opts *opts,
				 const hs_plant_file_kind **kind, void **fp, hs_motor_params *mp,
				 hs_scenario_result *out, hs_err *err)
{
	hs_err e;
	hs_status st;
	const hs_plant_file_kind *pk = hs_plant_file_find(s->plant, &e);
	if (!pk)
		return hs_fail(err, HS_ERR_INVALID, "%s:%d: [scenario] plant = %s: %s", s->path,
			       s->plant_line, s->plant, e.msg);
	if (s->n_motor_sets)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: motor.%s: the plant is an %s (plant = %s); its parameters go "
			       "in the map's [parameters]",
			       s->path, s->motor_set[0][0], pk->what, s->plant);
	if ((st = pk->open(s->plant, s->plant_map, s->period_s, opts && opts->fmu_in_process, fp,
			   &e)))
		return hs_fail(err, st, "%s:%d: [scenario] plant = %s: %s", s->path, s->plant_line,
			       s->plant, e.msg);
	*kind = pk;
	unsigned axes = pk->axes(*fp);
	hs_plant_file_timing t;
	if ((st = pk->warmup(*fp, &t, &e)))
		st = hs_fail(err, st, "%s: plant warm-up: %s", s->path, e.msg);
	else if (s->axes != axes && s->axes != 1)
		st = hs_fail(err, HS_ERR_INVALID,
			     "%s: [scenario] axes = %u, but the plant map %s binds %u axes",
			     s->path, s->axes, s->plant_map, axes);
	else if ((s->realtime || s->ecu == HS_ECU_PIL) &&
		 t.p99_us > t.limit_fraction * s->period_s * 1e6 && !(opts && opts->force_timing))
		st =
		    hs_fail(err, HS_ERR_INVALID,
			    "%s: the %s's warm-up %s p99 (%.2f us) is over %.0f%% of the "
			    "period (%.0f us): it would miss deadlines (hilsim test --force-timing "
			    "starts anyway)",
			    s->path, pk->what, pk->step, t.p99_us, 100 * t.limit_fraction,
			    s->period_s * 1e6);
	if (st) {
		pk->close(*fp);
		*fp = NULL;
		return st;
	}
	for (unsigned k = 0; k < axes; k++)
		pk->info_motor(*fp, &mp[k]);
	snprintf(out->note, sizeof out->note,
		 "plant %s %.120s: warm-up %s p50 %.2f us, p99 %.2f us, max %.2f us; period "
		 "%.0f us",
		 pk->what, pk->model_name(*fp), pk->step, t.p50_us, t.p99_us, t.max_us,
		 s->period_s * 1e6);
	return HS_OK;
}

/* The plant: the FMU, or each axis's motor with the file's motor.KEY
 * settings; a winding temperature asserted needs a motor that has one. */
static hs_status load_plant(run_state *r, hs_err *err)
{
	const hs_scenario *s = r->s;
	hs_status st = HS_OK;
	r->axes = s->axes ? s->axes : 1;
	if (s->plant[0]) {
		if ((st = plant_file_open(s, r->opts, &r->pk, &r->fp, r->mp, r->out, err)))
			return st;
		r->axes = r->pk->axes(r->fp);
	}
	for (unsigned k = 0; !r->fp && k < r->axes; k++) {
		const char *name = s->axis_motor[k][0] ? s->axis_motor[k] : s->motor;
		if ((st = hs_motor_load(name, &r->mp[k], err))) {
			hs_err e2 = *err;
			if (s->axis_motor[k][0])
				return hs_fail(err, st, "%s:%d: [scenario] motor_%u = %s: %s",
					       s->path, s->axis_motor_line[k], k, name, e2.msg);
			return hs_fail(err, st, "%s:%d: [scenario] motor = %s: %s", s->path,
				       s->motor_line, name, e2.msg);
		}
		for (int j = 0; j < s->n_motor_sets; j++)
			if ((st = hs_motor_set_key(&r->mp[k], s->motor_set[j][0],
						   s->motor_set[j][1], err))) {
				hs_err e2 = *err;
				return hs_fail(err, st, "%s: --set %s", s->path, e2.msg);
			}
	}
	for (int k = 0; k < s->n_asserts; k++) {
		const hs_assertion *a = &s->assertion[k];
		if (a->kind == HS_A_MAX_WINDING &&
		    (r->fp || (a->axis < r->axes && !hs_motor_has_thermal(&r->mp[a->axis]))))
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "%s:%d: [assert %s] type = max_winding_temp: axis %u's %s "
			    "has no [thermal] model (Rth_winding_housing_K_per_W and the "
			    "rest: docs/plant.md)",
			    s->path, a->line, a->name, a->axis, r->fp ? "FMU plant" : "motor");
	}
	return HS_OK;
}

/* trace.csv and ecu.csv in the output folder, if there is one. */
static hs_status open_files(run_state *r, hs_err *err)
{
	r->tr.opts = r->opts;
	r->dir = r->opts ? r->opts->out_dir : NULL;
	if (!r->dir)
		return HS_OK;
	snprintf(r->trace_path, sizeof r->trace_path, "%s/trace.csv", r->dir);
	snprintf(r->ecu_log, sizeof r->ecu_log, "%s/ecu.csv", r->dir);
	unlink(r->ecu_log);
	if (!(r->tf = fopen(r->trace_path, "w")))
		return hs_fail(err, HS_ERR_IO, "%s: cannot write: %s", r->trace_path,
			       strerror(errno));
	hs_trace_csv_init(&r->tr.csv, r->tf, hs_trace_cols_for(HS_TRACE_COLS_HIL, r->mp, r->axes));
	r->tr.to_file = true;
	return HS_OK;
}

/* The cycle's settings, its fault hooks, and for kind = pil what QEMU runs. */
static hs_status configure(run_state *r, hs_err *err)
{
	const hs_scenario *s = r->s;
	hs_hil_cfg *c = &r->cfg;
	hs_hil_cfg_defaults(c);
	c->motor = r->mp[0];
	c->axis_motor = r->mp;
	c->n_axes = r->axes;
	c->solver = s->solver;
	c->dt_s = s->period_s;
	c->watchdog_periods = s->watchdog;
	c->max_steps = (uint64_t)llround(s->duration_s / s->period_s) + 1;
	c->trace_sink = (hs_trace_sink){.fn = on_row, .ctx = &r->tr};
	if (r->fp)
		c->plant_model = r->pk->model(r->fp);
	hs_status st = hs_faults_new(s, r->mp, s->solver, s->period_s, &r->faults, err);
	if (st) {
		hs_err e2 = *err; /* its messages that name a line name the file */
		if (strncmp(e2.msg, s->path, strlen(s->path)) != 0)
			hs_fail(err, st, "%s: %s", s->path, e2.msg);
		return st;
	}
	c->hooks = hs_faults_hooks(r->faults);
	r->is_pil = s->ecu == HS_ECU_PIL;
	r->timed = s->realtime || r->is_pil;
	if (!r->is_pil)
		return HS_OK;
	hs_faults_set_time_scale(r->faults, s->time_scale);
	/* the emulated UART is the bottleneck: replies without telemetry
	 * (12 bytes an axis less) unless the law's current limit reads it */
	c->telemetry = hs_pil_needs_telemetry(s->ecu_args);
	/* room for QEMU's boot and the HELLO (5 s of wall time); the run
	 * ends once the firmware has stopped commanding */
	c->max_steps += (uint64_t)llround(5.0 / (s->period_s * s->time_scale));
	snprintf(r->pil_tmp, sizeof r->pil_tmp, "/tmp/hilsim-pil-XXXXXX");
	if (!r->dir && !(r->pil_tmp_made = mkdtemp(r->pil_tmp) != NULL))
		return hs_fail(err, HS_ERR_IO, "%s: a folder for QEMU: %s", s->path,
			       strerror(errno));
	return pil_cfg(s, r->opts, r->dir ? r->dir : r->pil_tmp, r->fw, sizeof r->fw, &r->pc,
		       r->out, err);
}

/* Free-run (realtime = true, and every PIL run): the engine paces the
 * cycle, this thread drains it and watches the ECU. */
static hs_status run_timed(run_state *r, hs_err *err)
{
	const hs_scenario *s = r->s;
	const hs_scenario_opts *o = r->opts;
	hs_engine_cfg ec;
	hs_engine_cfg_defaults(&ec);
	ec.period_ns = llround(s->period_s * 1e9) * (r->is_pil ? (int64_t)s->time_scale : 1);
	ec.policy = (hs_overrun_policy)s->overrun;
	if (o) {
		ec.priority = o->rt_priority;
		ec.lock_memory = o->lock_memory;
	}
	hs_engine_ops ops = hs_hil_engine_ops(r->h);
	/* locking memory can take seconds: before the firmware's loop
	 * starts, not between its first command and the first cycle */
	char rt_line[128];
	if (r->is_pil && ec.lock_memory)
		(void)hs_rt_lock_memory(rt_line, sizeof rt_line); /* the engine reports it */
	if (r->is_pil && !pil_await_hello(r->h, &ec, r->out))
		return HS_OK; /* a run that did not start: out->error says why */
	hs_status st;
	if ((st = hs_engine_new(&ec, &ops, &r->e, err)) || (st = hs_engine_start(r->e, err)))
		return st;
	hs_endpoint *ep = hs_hil_endpoint(r->h);
	if (!start_ecu(s, o, ep, &r->mp[0], r->dir ? r->ecu_log : NULL, &r->ecu, r->out->error,
		       sizeof r->out->error))
		hs_engine_stop(r->e);
	double shown = hs_mono_s(), last_cmd_s = shown;
	uint64_t last_cmds = 0;
	while (hs_engine_running(r->e)) {
		hs_engine_drain(r->e, o ? o->tap_cycle : NULL, o ? o->tap_ctx : NULL);
		hs_hil_trace_drain(r->h);
		watch(r, &shown);
		if (!r->is_pil)
			continue;
		hs_endpoint_counts c;
		hs_endpoint_counts_get(ep, &c);
		if (c.commands != last_cmds) {
			last_cmds = c.commands;
			last_cmd_s = hs_mono_s();
		}
		/* the firmware has finished (or gone): 100 periods of quiet */
		const char *gone = hs_endpoint_peer_gone(ep);
		if (gone && !r->out->error[0])
			snprintf(r->out->error, sizeof r->out->error, "%s", gone);
		if (gone || (last_cmds > 0 && hs_mono_s() - last_cmd_s > 0.1 * s->time_scale))
			hs_engine_stop(r->e);
	}
	hs_engine_join(r->e);
	hs_engine_drain(r->e, o ? o->tap_cycle : NULL, o ? o->tap_ctx : NULL);
	hs_hil_trace_drain(r->h);
	hs_engine_counts c;
	hs_engine_counts_get(r->e, &c);
	r->out->counts.overruns = c.overruns;
	r->out->counts.missed = c.missed;
	return HS_OK;
}

/* Lockstep in a thread of its own; this one watches the ECU. */
static void run_lockstep(run_state *r)
{
	bool ok =
	    start_ecu(r->s, r->opts, hs_hil_endpoint(r->h), &r->mp[0], r->dir ? r->ecu_log : NULL,
		      &r->ecu, r->out->error, sizeof r->out->error);
	lockstep_job job = {.h = r->h};
	pthread_t th;
	bool started = ok && pthread_create(&th, NULL, lockstep_main, &job) == 0;
	double shown = hs_mono_s();
	while (started && !atomic_load(&job.done))
		watch(r, &shown);
	if (!started)
		return;
	pthread_join(th, NULL);
	if (job.st == HS_ERR_TIMEOUT && !r->out->error[0])
		snprintf(r->out->error, sizeof r->out->error, "no command from the ECU within %d s",
			 START_TIMEOUT_MS / 1000);
}

/* The ECU on its endpoint: the session opened, run by the engine or in
 * lockstep, the ECU's exit awaited, the counts collected. */
static hs_status run_on_endpoint(run_state *r, hs_err *err)
{
	hs_pil *pil = NULL;
	hs_status st = open_session(r->s, r->is_pil ? &r->pc : NULL, &r->cfg, r->faults, r->timed,
				    &r->h, &pil, err);
	if (st)
		return st;
	tap_started(r->opts, r->h);
	r->tap_on = true;
	if (r->timed) {
		if ((st = run_timed(r, err)))
			return st;
		if (!r->e)
			return HS_OK; /* PIL that never started: judged as it is */
	} else {
		run_lockstep(r);
	}
	if (r->ecu)
		r->out->ecu_exit = hs_ecu_process_wait(r->ecu, 10.0);
	tap_stopped(r->opts, r->h);
	r->tap_on = false;
	r->rows_lost = collect(r->h, r->faults, r->out);
	hs_engine_free(r->e);
	r->e = NULL;
	hs_hil_free(r->h); /* the endpoint with it: QEMU stopped, the ECU reaped */
	r->h = NULL;
	return HS_OK;
}

/* The firmware's commands' numbers against plant time: the offset that
 * puts the assertions' times on the firmware's clock. */
static void seq_clock(run_state *r)
{
	hs_scenario_result *out = r->out;
	size_t n = r->tr.n;
	double *ts = malloc((n + 1) * sizeof *ts), *seq = malloc((n + 1) * sizeof *seq), end;
	size_t m = 0;
	for (size_t k = 0; ts && seq && k < n; k++)
		if (out->rows[k].axis == 0) {
			ts[m] = out->rows[k].t_s;
			seq[m++] = out->rows[k].cmd_seq;
		}
	if (!ts || !seq || !hs_seq_offset(ts, seq, m, r->s->period_s, &out->offset_s, &end))
		snprintf(out->error, sizeof out->error, "the firmware sent no command");
	free(ts);
	free(seq);
}

/* After the run: the trace closed and handed over, what went wrong said,
 * the ECU's clock found, the assertions judged. */
static void conclude(run_state *r)
{
	const hs_scenario *s = r->s;
	hs_scenario_result *out = r->out;
	if (r->tap_on) /* a PIL run that never started */
		tap_stopped(r->opts, r->h);
	r->tap_on = false;
	if (r->tf) {
		if (fclose(r->tf) != 0 && !out->error[0])
			snprintf(out->error, sizeof out->error, "%.400s: write failed",
				 r->trace_path);
		r->tf = NULL;
	}
	out->rows = r->tr.rows;
	out->n_rows = r->tr.n;
	r->tr.rows = NULL;
	if (!out->error[0] && r->tr.oom)
		snprintf(out->error, sizeof out->error, "out of memory for the trace rows");
	if (!out->error[0] && r->rows_lost)
		snprintf(out->error, sizeof out->error, "%" PRIu64 " trace rows lost",
			 r->rows_lost);
	if (!out->error[0] && r->fp && r->pk->error(r->fp))
		snprintf(out->error, sizeof out->error, "the plant stopped: %.480s",
			 r->pk->error(r->fp));
	if (!out->error[0] && s->ecu != HS_ECU_EXTERNAL && out->ecu_exit != 0)
		snprintf(out->error, sizeof out->error, "the ECU exited with %d", out->ecu_exit);
	if (!out->error[0] && (r->is_pil || (matrix_link(s) && s->realtime)))
		seq_clock(r);
	if (!out->error[0] && s->realtime && s->ecu == HS_ECU_REFERENCE && r->dir &&
	    !matrix_link(s)) {
		double end;
		hs_err oe;
		if (hs_ecu_log_offset(r->ecu_log, &out->offset_s, &end, &oe))
			snprintf(out->error, sizeof out->error, "%s", oe.msg);
	}
	out->ran = !out->error[0];
	if (out->ran)
		judge(s, out);
	out->seconds = hs_mono_s() - r->t_start;
	progress(r->opts, s, 1.0);
}

static void release(run_state *r)
{
	if (r->tap_on)
		tap_stopped(r->opts, r->h);
	hs_engine_free(r->e);
	hs_hil_free(r->h);
	if (r->tf)
		fclose(r->tf);
	free(r->tr.rows);
	hs_faults_free(r->faults);
	if (r->fp)
		r->pk->close(r->fp);
	pil_cleanup(r->pil_tmp_made ? r->pil_tmp : NULL);
}

hs_status hs_scenario_run(const hs_scenario *s, const hs_scenario_opts *opts,
			  hs_scenario_result *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	run_state *r = calloc(1, sizeof *r);
	if (!r)
		return hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", s->path);
	*r = (run_state){.s = s, .opts = opts, .out = out, .t_start = hs_mono_s()};
	hs_status st;
	if (!(st = load_plant(r, err)) && !(st = open_files(r, err)) && !(st = configure(r, err))) {
		const char *log = r->dir ? r->ecu_log : NULL;
		if (s->ecu == HS_ECU_BUILTIN)
			st = run_builtin(s, &r->cfg, r->faults, opts, log, out, &r->rows_lost, err);
		else if (s->ecu == HS_ECU_PLUGIN)
			st = run_plugin(s, &r->cfg, r->faults, opts, out, &r->rows_lost, err);
		else
			st = run_on_endpoint(r, err);
	}
	if (!st)
		conclude(r);
	release(r);
	free(r);
	return st;
}

void hs_scenario_result_free(hs_scenario_result *r)
{
	free(r->rows);
	r->rows = NULL;
	r->n_rows = 0;
}
