/* hilsim sim: the offline (MIL) simulation to a CSV trace. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "cli_plant.h"
#include "cli_rt.h"
#include "hilsim/config.h"
#include "hilsim/hil.h"
#include "hilsim/plant.h"
#include "hilsim/profile.h"
#include "hilsim/units.h"

static void sim_usage(FILE *f)
{
	fprintf(
	    f,
	    "usage: hilsim sim [OPTIONS]\n\n"
	    "Simulates one motor axis offline, as fast as the machine goes, and writes a\n"
	    "CSV trace with the header\n"
	    "  t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts\n"
	    "one row per (decimated) step from t = 0 to t = duration inclusive, then a\n"
	    "column winding_C for a motor with a [thermal] model and current_sampled_A\n"
	    "(what the ECU read) for a [driver] with resolve = switching. Each row is the\n"
	    "state at t with that row's duty applied from t to t + dt.\n\n"
	    "options:\n"
	    "  -m, --motor FILE|PRESET  motor config file or preset (default re30-48v)\n"
	    "      --dt SECONDS         fixed step (default 1e-4)\n"
	    "  -T, --duration SECONDS   simulated time (default 0.1)\n"
	    "      --duty D             constant duty, 0..1 (bipolar motors -1..1) (default 1)\n"
	    "      --duty-file CSV      duty profile with columns t_s,duty, held piecewise\n"
	    "                           constant (duty 0 before its first row)\n"
	    "      --load-torque NM     constant load torque at the output shaft (default 0)\n"
	    "      --load-file CSV      load torque over time, columns t_s,load_Nm (and an\n"
	    "                           optional ramp column, 1 = ramp to that row), added\n"
	    "                           to --load-torque; 0 before its first row\n"
	    "      --solver NAME        zoh | backward-euler | euler (default zoh)\n"
	    "      --ignore-inductance  quasi-static model: take L_H as 0\n"
	    "      --force              run forward Euler past its stability limit\n" HS_PLANT_HELP
	    "  -o, --out FILE           trace file, '-' for stdout (default -)\n"
	    "      --every N            write every N-th step only (default 1)\n"
	    "  -q, --quiet              no summary or progress on stderr\n"
	    "      --realtime           pace the steps in real time with the engine: one\n"
	    "                           step per period, period = dt (>= 20 us); cycles\n"
	    "                           the engine skips are stepped late, so simulated\n"
	    "                           time stays locked to wall time\n"
	    "  -h, --help               this text\n\n"
	    "with --realtime, also:\n"
	    "      --priority N, --affinity CPU, --mlockall, --require-rt, --wake MODE,\n"
	    "      --margin US, --overrun count|hold|stop, --catch-up, --grace N,\n"
	    "      --histogram US       as for 'hilsim latency' (see its --help)\n\n"
	    "presets: re30-48v (48 V graphite-brush motor), re30-48v-thermal (the same with\n"
	    "its datasheet's thermal model); see docs/plant.md\n"
	    "exit codes: 0 ok, 1 runtime failure (non-finite state, write error), 2 usage\n");
}

typedef struct sim_opts {
	const char *motor, *duty_file, *out, *load_file;
	double dt_s, duration_s, duty, load_Nm;
	hs_solver solver;
	bool ignore_L, force, quiet, realtime;
	uint64_t every;
	hs_engine_cfg rt;
	bool rt_given;
	hs_cli_plant plant;
} sim_opts;

enum {
	O_DT = 256,
	O_DUTY,
	O_DUTY_FILE,
	O_LOAD_FILE,
	O_LOAD,
	O_SOLVER,
	O_NO_L,
	O_FORCE,
	O_EVERY,
	O_RT,
	O_HELP
};

/* One option (c from getopt_long, its value in optarg): 0, 1 for --help,
 * -1 on a bad value (printed). */
static int parse_option(int c, sim_opts *o, bool *duty_given)
{
	switch (c) {
	case 'm':
		o->motor = optarg;
		o->plant.bank_opt = "--motor";
		break;
	case O_DT:
		if (!hs_opt_double("sim", "--dt", optarg, 1e-9, 10.0, &o->dt_s))
			return -1;
		break;
	case 'T':
		if (!hs_opt_double("sim", "--duration", optarg, 0.0, 1e7, &o->duration_s))
			return -1;
		break;
	case O_DUTY:
		if (!hs_opt_double("sim", "--duty", optarg, -1.0, 1.0, &o->duty))
			return -1;
		*duty_given = true;
		break;
	case O_DUTY_FILE: o->duty_file = optarg; break;
	case O_LOAD_FILE: o->load_file = optarg; break;
	case O_LOAD:
		if (!hs_opt_double("sim", "--load-torque", optarg, -1e6, 1e6, &o->load_Nm))
			return -1;
		break;
	case O_SOLVER:
		if (hs_solver_from_name(optarg, &o->solver)) {
			fprintf(stderr,
				"hilsim sim: --solver '%s': must be zoh, backward-euler or "
				"euler\n",
				optarg);
			return -1;
		}
		o->plant.bank_opt = "--solver";
		break;
	case O_NO_L:
		o->ignore_L = true;
		o->plant.bank_opt = "--ignore-inductance";
		break;
	case O_FORCE:
		o->force = true;
		o->plant.bank_opt = "--force";
		break;
	case 'o': o->out = optarg; break;
	case O_EVERY:
		if (!hs_opt_u64("sim", "--every", optarg, 1, UINT32_MAX, &o->every))
			return -1;
		break;
	case 'q': o->quiet = true; break;
	case O_HELP: sim_usage(stdout); return 1;
	case O_RT: o->realtime = true; break;
	default: {
		int p = hs_cli_plant_option("sim", c, optarg, &o->plant);
		if (p < 0)
			return -1;
		if (p)
			break;
		int r = hs_cli_rt_option("sim", c, optarg, &o->rt);
		if (r != 1)
			return -1;
		o->rt_given = true;
	}
	}
	return 0;
}

static int parse(int argc, char **argv, sim_opts *o)
{
	static const struct option longs[] = {{"motor", required_argument, 0, 'm'},
					      {"dt", required_argument, 0, O_DT},
					      {"duration", required_argument, 0, 'T'},
					      {"duty", required_argument, 0, O_DUTY},
					      {"duty-file", required_argument, 0, O_DUTY_FILE},
					      {"load-torque", required_argument, 0, O_LOAD},
					      {"load-file", required_argument, 0, O_LOAD_FILE},
					      {"solver", required_argument, 0, O_SOLVER},
					      {"ignore-inductance", no_argument, 0, O_NO_L},
					      {"force", no_argument, 0, O_FORCE},
					      {"out", required_argument, 0, 'o'},
					      {"every", required_argument, 0, O_EVERY},
					      {"quiet", no_argument, 0, 'q'},
					      {"help", no_argument, 0, O_HELP},
					      {"realtime", no_argument, 0, O_RT},
					      HS_RT_LONG_OPTIONS,
					      HS_PLANT_LONG_OPTIONS,
					      HS_PLANT_MAP_OPTION,
					      {0, 0, 0, 0}};
	*o = (sim_opts){.motor = "re30-48v",
			.out = "-",
			.dt_s = 1e-4,
			.duration_s = 0.1,
			.duty = 1.0,
			.solver = HS_SOLVER_ZOH,
			.every = 1};
	hs_engine_cfg_defaults(&o->rt);
	bool duty_given = false;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "m:T:o:q", longs, NULL)) != -1) {
		int rc = parse_option(c, o, &duty_given);
		if (rc)
			return rc;
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim sim: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	if (duty_given && o->duty_file) {
		fprintf(stderr, "hilsim sim: give --duty or --duty-file, not both\n");
		return -1;
	}
	if (!hs_cli_plant_check("sim", &o->plant))
		return -1;
	if (o->rt_given && !o->realtime) {
		fprintf(stderr, "hilsim sim: real-time options need --realtime\n");
		return -1;
	}
	if (o->realtime) {
		if (o->dt_s < 20e-6 || o->dt_s > 1.0) {
			fprintf(
			    stderr,
			    "hilsim sim: --realtime: --dt %g s: the period must be 20 us .. 1 s\n",
			    o->dt_s);
			return -1;
		}
		o->rt.period_ns = llround(o->dt_s * 1e9);
		if (!hs_cli_rt_finish("sim", &o->rt))
			return -1;
	}
	return 0;
}

/* The trace writer, keeping the last row for the summary. */
/* --realtime: the engine drives the cycle; rows are written on this
 * thread, never on the RT one. The exit code. */
static int run_realtime(const sim_opts *o, hs_cli_bench *w, hs_bench *b)
{
	if (!hs_cli_bench_start(w, b))
		return HS_EXIT_USAGE;
	hs_err err;
	hs_status st = hs_cli_bench_run(w, b, 0, &err);
	if (!o->quiet)
		hs_cli_summary(stderr, "hilsim sim --realtime", hs_bench_engine(b), &o->rt);
	if (st != HS_OK)
		fprintf(stderr,
			"hilsim sim: stopped on an overrun (--overrun stop): safe state, duty 0\n");
	return st == HS_OK ? HS_EXIT_OK : HS_EXIT_FAIL;
}

/* The plant (the motor, or an FMU into cfg) and the duty and load
 * profiles. 0, or the exit code (printed; nothing left to free). */
static int load_inputs(sim_opts *o, hs_hil_cfg *cfg, hs_motor_params *mp, hs_profile *prof,
		       hs_profile *load_prof)
{
	hs_err err;
	int rc;
	hs_hil_cfg_defaults(cfg);
	if (o->plant.fmu) { /* an FMU: the map gives the duty range and the encoder */
		o->plant.quiet = o->quiet;
		if ((rc = hs_cli_plant_setup("sim", &o->plant, o->dt_s, o->realtime, cfg))) {
			hs_cli_plant_free(&o->plant);
			return rc;
		}
		*mp = cfg->motor;
	} else if (hs_motor_load(o->motor, mp, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	char note[256];
	if (!o->plant.fmu && hs_motor_energy_note(mp, note, sizeof note))
		fprintf(stderr, "hilsim sim: warning: %s\n", note);
	if (o->ignore_L)
		mp->L_H = 0.0;
	double dmin = mp->duty_mode == HS_DUTY_BIPOLAR ? -1.0 : 0.0;
	if (!o->duty_file && o->duty < dmin) {
		fprintf(stderr,
			"hilsim sim: --duty %g: this motor is unipolar, duty must be 0..1\n",
			o->duty);
		hs_cli_plant_free(&o->plant);
		return HS_EXIT_USAGE;
	}
	if (o->load_file && hs_profile_load_csv(o->load_file, "t_s", "load_Nm", load_prof, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		hs_cli_plant_free(&o->plant);
		return HS_EXIT_USAGE;
	}
	if (!o->duty_file)
		return 0;
	if (hs_profile_load_csv(o->duty_file, "t_s", "duty", prof, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		hs_profile_free(load_prof);
		hs_cli_plant_free(&o->plant);
		return HS_EXIT_USAGE;
	}
	size_t out_of_range = 0;
	for (size_t k = 0; k < prof->n; k++)
		out_of_range += prof->value[k] < dmin || prof->value[k] > 1.0;
	if (out_of_range && !o->quiet)
		fprintf(
		    stderr,
		    "hilsim sim: warning: %s: %zu duty values outside [%g, 1] will be clamped\n",
		    o->duty_file, out_of_range, dmin);
	return 0;
}

/* Offline, progress on long runs: a line every 0.5 s on a terminal, 5 s
 * otherwise (the bench's tick, between chunks of cycles). */
typedef struct sim_progress {
	const sim_opts *o;
	uint64_t n_steps;
	bool tty;
	double t_start, t_shown;
} sim_progress;

static void progress(void *ctx, hs_bench *b)
{
	sim_progress *p = ctx;
	double now = hs_now_s();
	if (p->o->quiet || now - p->t_shown <= (p->tty ? 0.5 : 5.0))
		return;
	p->t_shown = now;
	uint64_t n = hs_hil_steps(hs_bench_hil(b));
	fprintf(stderr, "%ssim: %5.1f%%  t = %.3f s%s", p->tty ? "\r" : "",
		100.0 * (double)n / (double)(p->n_steps + 1), (double)n * p->o->dt_s,
		p->tty ? "" : "\n");
}

/* The summary of the end state and its counters; the exit code, made a
 * failure if the state went non-finite. */
static int report(const sim_opts *o, hs_hil *h, const hs_trace_row *last, const hs_motor_params *mp,
		  uint64_t n_steps /* made, one per row */, double wall, int exit_code)
{
	static const hs_trace_row none;
	const hs_axis_sample *s = last ? &last->s : &none.s;
	if (!last)
		last = &none;
	hs_axis_counters ctr;
	hs_axis_sensor sen;
	hs_hil_plant_counters(h, 0, &ctr);
	hs_hil_sensor(h, 0, &sen);
	if (!o->quiet) {
		double speed = wall > 0 ? o->duration_s / wall : 0.0;
		char xrt[32]; /* 0.48x, 3.2x, 1250x */
		snprintf(xrt, sizeof xrt, speed >= 10 ? "%.0f" : "%.2g", speed);
		/* a step starts at each t = 0, dt, .. duration (each row's t,
		 * the row at t = duration's included): the counters below count
		 * those same steps */
		fprintf(
		    stderr,
		    "sim: %" PRIu64 " steps of %g s, one from each t = 0 .. %g s (%s%s) in %.3f s "
		    "wall, %sx real time\n"
		    "sim: at t = %g s: omega %.6g rad/s (%.6g rpm), current %.6g A, counts %" PRId64
		    "\n"
		    "sim: of those %" PRIu64 " steps: duty clamped %" PRIu64
		    ", duty NaN/inf %" PRIu64 ", encoder saturated %" PRIu64 ", non-finite %" PRIu64
		    "\n",
		    n_steps, o->dt_s, last->t_s, o->plant.fmu ? "FMU " : hs_solver_name(o->solver),
		    o->plant.fmu  ? o->plant.fmu
		    : mp->L_H > 0 ? ", with L"
				  : ", L = 0",
		    wall, xrt, last->t_s, s->omega_rad_s, s->omega_rad_s * HS_RPM_PER_RAD_S,
		    s->current_A, s->count, n_steps, ctr.duty_clamped, ctr.duty_nan,
		    ctr.enc_saturated, ctr.nonfinite_steps);
		if (!isnan(s->winding_C)) /* a motor with a thermal model */
			fprintf(stderr, "sim: at t = %g s: winding %.4g C (from %.4g C ambient)\n",
				last->t_s, s->winding_C, mp->T_ambient_C);
		if (hs_motor_has_driver(mp) && !o->plant.fmu) /* the power stage */
			fprintf(stderr,
				"sim: power stage %s (%s%s), current limit acted in %" PRIu64
				" of the %" PRIu64 " steps\n",
				hs_drive_mode_name(mp->drive), hs_pwm_resolve_name(mp->resolve),
				mp->resolve == HS_RESOLVE_SWITCHING ? " PWM" : "",
				ctr.current_limited, n_steps);
	}
	/* (an FMU plant's failure is said below, with its call) */
	if ((sen.flags & HS_AXIS_FAULT_NONFINITE) && !o->plant.fmu) {
		fprintf(stderr,
			"hilsim sim: the state went non-finite in %" PRIu64
			" steps (solver %s at dt = %g s); results are not valid\n",
			ctr.nonfinite_steps, hs_solver_name(o->solver), o->dt_s);
		exit_code = HS_EXIT_FAIL;
	}
	return exit_code;
}

int hs_cmd_sim(int argc, char **argv)
{
	sim_opts o;
	int rc = parse(argc, argv, &o);
	if (rc)
		return rc > 0 ? HS_EXIT_OK : hs_usage_error("sim");

	hs_err err;
	hs_motor_params mp;
	hs_hil_cfg cfg;
	hs_profile prof = {0}, load_prof = {0};
	if ((rc = load_inputs(&o, &cfg, &mp, &prof, &load_prof)))
		return rc;

	FILE *out = strcmp(o.out, "-") == 0 ? stdout : fopen(o.out, "w");
	if (!out) {
		fprintf(stderr, "hilsim sim: --out %s: cannot open for writing: %s\n", o.out,
			strerror(errno));
		hs_profile_free(&prof);
		hs_profile_free(&load_prof);
		hs_cli_plant_free(&o.plant);
		return HS_EXIT_USAGE;
	}
	static char buf[1 << 16];
	setvbuf(out, buf, _IOFBF, sizeof buf);

	/* One axis of the motor, fed by the profile: the HIL session's cycle,
	 * with no link. Rows for t = 0 .. duration inclusive: n_steps + 1. */
	uint64_t n_steps = (uint64_t)llround(o.duration_s / o.dt_s);
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	cfg.motor = mp;
	cfg.solver = o.solver;
	cfg.dt_s = o.dt_s;
	cfg.force = o.force;
	cfg.load_Nm = o.load_Nm;
	cfg.load_profile = o.load_file ? &load_prof : NULL;
	cfg.max_steps = n_steps + 1;
	cfg.trace_every = o.every;
	bc.hil = cfg;
	bc.clock = o.realtime ? HS_BENCH_REALTIME : HS_BENCH_OFFLINE;
	bc.engine = o.rt;
	bc.offline_chunk = 1u << 16;
	bc.trace_csv = out;
	bc.cols = hs_trace_cols_for(HS_TRACE_COLS_SIM, &mp, 1);
	sim_progress pr = {.o = &o, .n_steps = n_steps, .tty = isatty(STDERR_FILENO)};
	if (!o.realtime) {
		bc.tick = progress;
		bc.ctx = &pr;
	}
	hs_cli_bench w;
	hs_cli_bench_watch(&w, "sim", o.quiet, &bc);
	hs_profile_source ps;
	hs_profile_source_init(&ps, o.duty_file ? &prof : NULL, o.duty, 1);
	hs_cmd_source src = hs_profile_source_ops(&ps);
	hs_bench *b = NULL;
	hs_hil *h = NULL;
	int exit_code = HS_EXIT_USAGE;
	if (hs_bench_new_io(&bc, &src, NULL, &b, &err)) {
		fprintf(stderr, "hilsim sim: %s\n", err.msg);
		goto done;
	}
	h = hs_bench_hil(b);
	pr.t_start = pr.t_shown = hs_now_s();
	if (o.realtime) {
		exit_code = run_realtime(&o, &w, b);
		if (exit_code == HS_EXIT_USAGE)
			goto done;
	} else {
		exit_code = HS_EXIT_OK;
		hs_cli_bench_run(&w, b, 0, &err);
		if (!o.quiet && pr.tty && pr.t_shown > pr.t_start)
			fprintf(stderr, "\r\033[K");
	}
	if (fflush(out) != 0 || ferror(out)) {
		fprintf(stderr, "hilsim sim: writing %s failed\n", o.out);
		exit_code = HS_EXIT_FAIL;
	}
	uint64_t done_steps = hs_hil_steps(h);
	bool plant_failed = o.plant.fp && hs_fmu_plant_error(o.plant.fp); /* said below */
	if (done_steps < n_steps + 1 && exit_code == HS_EXIT_OK && !plant_failed)
		fprintf(
		    stderr,
		    "hilsim sim: interrupted at t = %g s of %g s; the trace holds the steps made\n",
		    (double)done_steps * o.dt_s, (double)n_steps * o.dt_s);
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	if (hc.trace_dropped) {
		fprintf(stderr,
			"hilsim sim: %" PRIu64 " trace rows lost: the writer fell behind "
			"(use --every or a faster disk)\n",
			hc.trace_dropped);
		exit_code = HS_EXIT_FAIL;
	}
	if (hc.slipped_steps)
		fprintf(stderr,
			"hilsim sim: %" PRIu64 " late steps were made later than their cycle "
			"(stalls over %d periods)\n",
			hc.slipped_steps, HS_HIL_MAX_CATCHUP);

	exit_code = report(&o, h, hs_bench_last_row(b), &mp, done_steps, hs_now_s() - pr.t_start,
			   exit_code);
done:
	if (out != stdout)
		fclose(out);
	hs_bench_free(b);
	if (hs_cli_plant_failed("sim", &o.plant))
		exit_code = HS_EXIT_FAIL;
	hs_cli_plant_free(&o.plant);
	hs_profile_free(&prof);
	hs_profile_free(&load_prof);
	return exit_code;
}
