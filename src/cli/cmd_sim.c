/* hilsim sim: the offline (MIL) simulation to a CSV trace. */
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/hs_format.h"
#include "hilsim/profile.h"
#include "cli.h"
#include "cli_rt.h"
#include "hilsim/config.h"
#include "hilsim/plant.h"
#include "hilsim/ring.h"

#define RPM_PER_RAD_S (60.0 / 6.283185307179586)

static void sim_usage(FILE *f)
{
	fprintf(f,
		"usage: hilsim sim [OPTIONS]\n\n"
		"Simulates one motor axis offline, as fast as the machine goes, and writes a\n"
		"CSV trace with the header\n"
		"  t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts\n"
		"one row per (decimated) step from t = 0 to t = duration inclusive. Each row is\n"
		"the state at t with that row's duty applied from t to t + dt.\n\n"
		"options:\n"
		"  -m, --motor FILE|PRESET  motor config file or preset (default re30-48v)\n"
		"      --dt SECONDS         fixed step (default 1e-4)\n"
		"  -T, --duration SECONDS   simulated time (default 0.1)\n"
		"      --duty D             constant duty, 0..1 (bipolar motors -1..1) (default 1)\n"
		"      --duty-file CSV      duty profile with columns t_s,duty, held piecewise\n"
		"                           constant (duty 0 before its first row)\n"
		"      --load-torque NM     constant load torque at the output shaft (default 0)\n"
		"      --solver NAME        zoh | backward-euler | euler (default zoh)\n"
		"      --ignore-inductance  quasi-static model: take L_H as 0\n"
		"      --force              run forward Euler past its stability limit\n"
		"  -o, --out FILE           trace file, '-' for stdout (default -)\n"
		"      --every N            write every N-th step only (default 1)\n"
		"  -q, --quiet              no summary or progress on stderr\n"
		"      --realtime           pace the steps in real time with the engine: one\n"
		"                           step per period, period = dt (>= 20 us); cycles\n"
		"                           the engine skips are stepped late, so simulated\n"
		"                           time stays locked to wall time\n"
		"      --help               this text\n\n"
		"with --realtime, also:\n"
		"      --priority N, --affinity CPU, --mlockall, --require-rt, --wake MODE,\n"
		"      --margin US, --overrun count|hold|stop, --catch-up, --grace N,\n"
		"      --histogram US       as for 'hilsim latency' (see its --help)\n\n"
		"presets: re30-48v (48 V graphite-brush motor; see docs/plant.md)\n"
		"exit codes: 0 ok, 1 runtime failure (non-finite state, write error), 2 usage\n");
}

typedef struct sim_opts {
	const char *motor, *duty_file, *out;
	double dt_s, duration_s, duty, load_Nm;
	hs_solver solver;
	bool ignore_L, force, quiet, realtime;
	uint64_t every;
	hs_engine_cfg rt;
	bool rt_given;
} sim_opts;

static int parse(int argc, char **argv, sim_opts *o)
{
	enum { O_DT = 256, O_DUTY, O_DUTY_FILE, O_LOAD, O_SOLVER, O_NO_L, O_FORCE, O_EVERY, O_RT,
	       O_HELP };
	static const struct option longs[] = {
		{"motor", required_argument, 0, 'm'}, {"dt", required_argument, 0, O_DT},
		{"duration", required_argument, 0, 'T'}, {"duty", required_argument, 0, O_DUTY},
		{"duty-file", required_argument, 0, O_DUTY_FILE},
		{"load-torque", required_argument, 0, O_LOAD},
		{"solver", required_argument, 0, O_SOLVER},
		{"ignore-inductance", no_argument, 0, O_NO_L}, {"force", no_argument, 0, O_FORCE},
		{"out", required_argument, 0, 'o'}, {"every", required_argument, 0, O_EVERY},
		{"quiet", no_argument, 0, 'q'}, {"help", no_argument, 0, O_HELP},
		{"realtime", no_argument, 0, O_RT}, HS_RT_LONG_OPTIONS, {0, 0, 0, 0}};
	*o = (sim_opts){.motor = "re30-48v", .out = "-", .dt_s = 1e-4, .duration_s = 0.1,
			.duty = 1.0, .solver = HS_SOLVER_ZOH, .every = 1};
	hs_engine_cfg_defaults(&o->rt);
	bool duty_given = false;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "m:T:o:q", longs, NULL)) != -1) {
		switch (c) {
		case 'm': o->motor = optarg; break;
		case O_DT:
			if (!hs_opt_double("sim", "--dt", optarg, 1e-9, 10.0, &o->dt_s)) return -1;
			break;
		case 'T':
			if (!hs_opt_double("sim", "--duration", optarg, 0.0, 1e7, &o->duration_s)) return -1;
			break;
		case O_DUTY:
			if (!hs_opt_double("sim", "--duty", optarg, -1.0, 1.0, &o->duty)) return -1;
			duty_given = true;
			break;
		case O_DUTY_FILE: o->duty_file = optarg; break;
		case O_LOAD:
			if (!hs_opt_double("sim", "--load-torque", optarg, -1e6, 1e6, &o->load_Nm)) return -1;
			break;
		case O_SOLVER:
			if (hs_solver_from_name(optarg, &o->solver)) {
				fprintf(stderr, "hilsim sim: --solver '%s': must be zoh, backward-euler or euler\n",
					optarg);
				return -1;
			}
			break;
		case O_NO_L: o->ignore_L = true; break;
		case O_FORCE: o->force = true; break;
		case 'o': o->out = optarg; break;
		case O_EVERY:
			if (!hs_opt_u64("sim", "--every", optarg, 1, UINT32_MAX, &o->every)) return -1;
			break;
		case 'q': o->quiet = true; break;
		case O_HELP: sim_usage(stdout); return 1;
		case O_RT: o->realtime = true; break;
		default: {
			int r = hs_cli_rt_option("sim", c, optarg, &o->rt);
			if (r != 1)
				return -1;
			o->rt_given = true;
		}
		}
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim sim: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	if (duty_given && o->duty_file) {
		fprintf(stderr, "hilsim sim: give --duty or --duty-file, not both\n");
		return -1;
	}
	if (o->rt_given && !o->realtime) {
		fprintf(stderr, "hilsim sim: real-time options need --realtime\n");
		return -1;
	}
	if (o->realtime) {
		if (o->dt_s < 20e-6 || o->dt_s > 1.0) {
			fprintf(stderr, "hilsim sim: --realtime: --dt %g s: the period must be 20 us .. 1 s\n",
				o->dt_s);
			return -1;
		}
		o->rt.period_ns = llround(o->dt_s * 1e9);
		if (!hs_cli_rt_finish("sim", &o->rt))
			return -1;
	}
	return 0;
}

static void write_row(FILE *f, double t, const hs_axis_sample *s)
{
	char b[7][32];
	/* t = n*dt is printed to 15 digits (0.009, not 0.009000000000000001). */
	snprintf(b[0], 32, "%.15g", t);
	fprintf(f, "%s,%s,%s,%s,%s,%s,%s,%" PRId64 "\n", b[0],
		hs_format_double(b[1], 32, s->duty), hs_format_double(b[2], 32, s->voltage_V),
		hs_format_double(b[3], 32, s->current_A), hs_format_double(b[4], 32, s->torque_Nm),
		hs_format_double(b[5], 32, s->omega_rad_s), hs_format_double(b[6], 32, s->theta_rad),
		s->count);
}

/* --realtime: the engine paces the plant; rows travel to this thread
 * through an SPSC ring and are written here, never on the RT thread. */
typedef struct trace_rec {
	double t_s;
	hs_axis_sample s;
} trace_rec;

typedef struct rt_sim {
	const sim_opts *o;
	hs_plant *plant;
	const hs_profile *prof;
	size_t cursor;
	uint64_t done, n_steps; /* physics steps taken, and to take (n_steps + 1 rows) */
	bool safe;
	hs_ring trace;
	FILE *out;
	hs_axis_sample last;
} rt_sim;

static bool rt_step(void *user, const hs_cycle *c)
{
	rt_sim *r = user;
	/* Step up to cycle n inclusive: more than one step when the engine
	 * skipped cycles, so sim time t = n*dt stays on the wall clock. */
	while (r->done <= c->n && r->done <= r->n_steps) {
		double t = (double)r->done * r->o->dt_s;
		double duty = r->safe ? 0.0
			      : r->o->duty_file ? hs_profile_at(r->prof, &r->cursor, t)
						: r->o->duty;
		hs_plant_step(r->plant, &duty, &r->o->load_Nm, &r->last);
		if (r->done % r->o->every == 0 || r->done == r->n_steps) {
			trace_rec rec = {.t_s = t, .s = r->last};
			hs_ring_push(&r->trace, &rec);
		}
		r->done++;
	}
	return r->done <= r->n_steps;
}

static void rt_safe(void *user)
{
	((rt_sim *)user)->safe = true;
}

static void rt_write(void *ctx)
{
	rt_sim *r = ctx;
	trace_rec rec;
	while (hs_ring_pop(&r->trace, &rec))
		write_row(r->out, rec.t_s, &rec.s);
}

static int run_realtime(const sim_opts *o, hs_plant *plant, const hs_profile *prof, FILE *out,
			uint64_t n_steps, hs_axis_sample *last)
{
	rt_sim r = {.o = o, .plant = plant, .prof = prof, .n_steps = n_steps, .out = out};
	hs_err err;
	if (hs_ring_init(&r.trace, 1 << 16, sizeof(trace_rec), &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		return HS_EXIT_FAIL;
	}
	hs_engine_ops ops = {.step = rt_step, .safe_state = rt_safe, .user = &r};
	hs_engine *e;
	int rc = HS_EXIT_USAGE;
	if (hs_engine_new(&o->rt, &ops, &e, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		goto done;
	}
	if (!o->quiet)
		hs_cli_rt_report("sim", e, &o->rt);
	if (hs_engine_start(e, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		hs_engine_free(e);
		goto done;
	}
	hs_monitor m = {.cmd = "sim", .quiet = o->quiet, .on_drain = rt_write, .ctx = &r};
	hs_cli_monitor(e, &m);
	hs_status st = hs_engine_join(e);
	rt_write(&r);
	if (!o->quiet)
		hs_cli_summary(stderr, "hilsim sim --realtime", e, &o->rt);
	rc = st == HS_OK ? HS_EXIT_OK : HS_EXIT_FAIL;
	if (st != HS_OK)
		fprintf(stderr, "hilsim sim: stopped on an overrun (--overrun stop): safe state, duty 0\n");
	if (r.done <= n_steps && st == HS_OK) {
		fprintf(stderr, "hilsim sim: interrupted at t = %g s of %g s\n",
			(double)r.done * o->dt_s, (double)n_steps * o->dt_s);
	}
	if (hs_ring_dropped(&r.trace)) {
		fprintf(stderr, "hilsim sim: %" PRIu64 " trace rows lost: the writer fell behind "
				"(use --every or a faster disk)\n",
			hs_ring_dropped(&r.trace));
		rc = HS_EXIT_FAIL;
	}
	*last = r.last;
	hs_engine_free(e);
done:
	hs_ring_deinit(&r.trace);
	return rc;
}

int hs_cmd_sim(int argc, char **argv)
{
	sim_opts o;
	int rc = parse(argc, argv, &o);
	if (rc)
		return rc > 0 ? HS_EXIT_OK : hs_usage_error("sim");

	hs_err err;
	hs_motor_params mp;
	if (hs_motor_load(o.motor, &mp, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	if (o.ignore_L)
		mp.L_H = 0.0;
	double dmin = mp.duty_mode == HS_DUTY_BIPOLAR ? -1.0 : 0.0;
	if (!o.duty_file && o.duty < dmin) {
		fprintf(stderr, "hilsim sim: --duty %g: this motor is unipolar, duty must be 0..1\n", o.duty);
		return HS_EXIT_USAGE;
	}

	hs_profile prof = {0};
	if (o.duty_file) {
		if (hs_profile_load_csv(o.duty_file, "t_s", "duty", &prof, &err)) {
			fprintf(stderr, "hilsim sim: %s\n", err.msg);
			return HS_EXIT_USAGE;
		}
		size_t out_of_range = 0;
		for (size_t k = 0; k < prof.n; k++)
			out_of_range += prof.value[k] < dmin || prof.value[k] > 1.0;
		if (out_of_range && !o.quiet)
			fprintf(stderr, "hilsim sim: warning: %s: %zu duty values outside [%g, 1] will be clamped\n",
				o.duty_file, out_of_range, dmin);
	}

	hs_plant *plant = NULL;
	FILE *out = NULL;
	int exit_code = HS_EXIT_USAGE;
	if (hs_plant_new(1, &plant, &err) ||
	    hs_plant_configure(plant, 0, &mp, o.solver, o.dt_s, o.force, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		goto done;
	}
	out = strcmp(o.out, "-") == 0 ? stdout : fopen(o.out, "w");
	if (!out) {
		fprintf(stderr, "hilsim sim: --out %s: cannot open for writing\n", o.out);
		goto done;
	}
	static char buf[1 << 16];
	setvbuf(out, buf, _IOFBF, sizeof buf);
	fputs("t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts\n", out);

	/* Rows for t = 0 .. duration inclusive: n_steps + 1 samples. */
	uint64_t n_steps = (uint64_t)llround(o.duration_s / o.dt_s);
	bool progress = !o.quiet && isatty(STDERR_FILENO) && !o.realtime;
	double t_start = hs_now_s(), t_shown = t_start;
	size_t cursor = 0;
	hs_axis_sample s = {0};
	if (o.realtime) {
		exit_code = run_realtime(&o, plant, &prof, out, n_steps, &s);
		if (exit_code == HS_EXIT_USAGE)
			goto done;
	}
	for (uint64_t n = 0; n <= n_steps && !o.realtime; n++) {
		double t = (double)n * o.dt_s; /* t0 + n*dt, never summed */
		double duty = o.duty_file ? hs_profile_at(&prof, &cursor, t) : o.duty;
		hs_plant_step(plant, &duty, &o.load_Nm, &s);
		if (n % o.every == 0 || n == n_steps)
			write_row(out, t, &s);
		if (progress && (n & 0xffff) == 0 && hs_now_s() - t_shown > 0.5) {
			t_shown = hs_now_s();
			fprintf(stderr, "\rsim: %5.1f%%  t = %.3f s", 100.0 * (double)n / (double)n_steps, t);
		}
	}
	if (progress)
		fprintf(stderr, "\r\033[K");
	if (!o.realtime)
		exit_code = HS_EXIT_OK;
	if (fflush(out) != 0 || ferror(out)) {
		fprintf(stderr, "hilsim sim: writing %s failed\n", o.out);
		exit_code = HS_EXIT_FAIL;
	}

	hs_axis_counters ctr;
	hs_axis_sensor sen;
	hs_plant_counters(plant, 0, &ctr);
	hs_plant_sensor(plant, 0, &sen);
	if (!o.quiet) {
		double wall = hs_now_s() - t_start;
		fprintf(stderr,
			"sim: %" PRIu64 " steps of %g s (%s%s) in %.3f s wall, %.0fx real time\n"
			"sim: at t = %g s: omega %.6g rad/s (%.6g rpm), current %.6g A, counts %" PRId64 "\n"
			"sim: duty clamped %" PRIu64 ", duty NaN/inf %" PRIu64 ", encoder saturated %" PRIu64
			", non-finite steps %" PRIu64 "\n",
			n_steps, o.dt_s, hs_solver_name(o.solver), mp.L_H > 0 ? ", with L" : ", L = 0",
			wall, wall > 0 ? o.duration_s / wall : 0.0, (double)n_steps * o.dt_s,
			s.omega_rad_s, s.omega_rad_s * RPM_PER_RAD_S, s.current_A, s.count, ctr.duty_clamped,
			ctr.duty_nan, ctr.enc_saturated, ctr.nonfinite_steps);
	}
	if (sen.flags & HS_AXIS_FAULT_NONFINITE) {
		fprintf(stderr, "hilsim sim: the state went non-finite in %" PRIu64
				" steps (solver %s at dt = %g s); results are not valid\n",
			ctr.nonfinite_steps, hs_solver_name(o.solver), o.dt_s);
		exit_code = HS_EXIT_FAIL;
	}
done:
	if (out && out != stdout)
		fclose(out);
	hs_plant_free(plant);
	hs_profile_free(&prof);
	return exit_code;
}
