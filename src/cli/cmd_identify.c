/* hilsim identify: a logged run in, motor parameters and a config out. */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/hs_csv.h"
#include "cli.h"
#include "hilsim/config.h"
#include "hilsim/ident.h"

static void usage(FILE *f)
{
	fprintf(
	    f,
	    "usage: hilsim identify [OPTIONS] LOG.csv\n\n"
	    "Estimates the motor's parameters from a logged run by least squares on the\n"
	    "exact discretised model, with standard errors and 95 %% intervals, and\n"
	    "re-simulates the result on data it did not fit. See docs/identification.md.\n\n"
	    "The log needs t_s (uniform), voltage_V (or duty with --vbat), theta_rad (or\n"
	    "counts with --cpr); current_A is used when present. hilsim sim and hilsim run\n"
	    "traces qualify.\n\n"
	    "options:\n"
	    "      --vbat V          supply voltage: turns a duty column into volts, and goes\n"
	    "                        into the config written (default: voltage_V / duty when\n"
	    "                        the log has both; else required for duty or --out)\n"
	    "      --cpr N           the encoder's counts per revolution (after x4): the\n"
	    "                        config's encoder (required for --out), and the fit reads\n"
	    "                        the counts column, as an ECU logs it\n"
	    "      --angle COLUMN    counts or theta_rad: the column the fit reads the angle\n"
	    "                        from (default counts with --cpr, else theta_rad); a\n"
	    "                        config from a sim log's exact angle: --cpr N --angle\n"
	    "                        theta_rad --out FILE\n"
	    "      --max-nrmse PCT   refuse the result (exit 1, no config) when the validation\n"
	    "                        NRMSE is over PCT %% (default 5)\n"
	    "      --ignore-current  identify from voltage and speed only\n"
	    "      --fix-R OHM       R as measured (ohmmeter): lets voltage and speed alone\n"
	    "                        give Kt, J and tau_c (b is then assumed, see --assume-b)\n"
	    "      --assume-b B      viscous friction to assume with --fix-R (default 0)\n"
	    "      --fix-L H         L as the datasheet or an LCR meter gives it: the fit takes\n"
	    "                        its share off the voltage, and the config gets it (where\n"
	    "                        L/R is far below the sample time, the log cannot tell R\n"
	    "                        from L without it: see the notes)\n"
	    "      --split F         fit the first fraction F of the log, validate on the rest\n"
	    "                        (default 0.7)\n"
	    "      --validate LOG2   fit all of LOG, validate on LOG2 instead\n"
	    "  -o, --out FILE        write a motor config (sim, run and test read it)\n"
	    "      --plot FILE.png   draw the measured speed against the identified model's,\n"
	    "                        re-simulated from rest, the validation rows shaded, and\n"
	    "                        their difference (gnuplot)\n"
	    "  -h, --help            this text\n\n"
	    "exit codes: 0 ok, 1 the fit failed or the result is refused (validation NRMSE\n"
	    "over --max-nrmse, a parameter significantly negative), 2 usage or a log that\n"
	    "cannot identify (too short, no excitation, missing columns, NaN, time not\n"
	    "increasing, no Vbat or cpr for --out)\n");
}

/* voltage_V / duty over the rows that drive (|duty| > 0.05): the supply
 * the log was made at; 0 when the log lacks either column. */
static double log_vbat(const char *path)
{
	hs_csv t;
	hs_err err;
	if (hs_csv_read(path, &t, &err))
		return 0.0;
	int cv = hs_csv_col(&t, "voltage_V"), cd = hs_csv_col(&t, "duty");
	double *q = cv >= 0 && cd >= 0 ? malloc((t.nrows + 1) * sizeof *q) : NULL;
	size_t n = 0;
	for (size_t r = 0; q && r < t.nrows; r++) {
		double d = hs_csv_at(&t, r, (size_t)cd), v = hs_csv_at(&t, r, (size_t)cv);
		if (fabs(d) > 0.05 && isfinite(v))
			q[n++] = v / d;
	}
	double med = 0.0;
	if (n) { /* the median: a clamped row or two cannot move it */
		for (size_t i = 1; i < n; i++)
			for (size_t j = i; j > 0 && q[j - 1] > q[j]; j--) {
				double x = q[j];
				q[j] = q[j - 1];
				q[j - 1] = x;
			}
		med = q[n / 2];
	}
	free(q);
	hs_csv_free(&t);
	return med;
}

/* Why a result must not stand: a validation NRMSE over the limit, or a
 * parameter significantly below zero (beyond two standard errors). */
static void refusal(const hs_ident_result *r, double nrmse, double max_pct, char *why, size_t cap)
{
	size_t n = 0;
	if (!(nrmse * 100.0 <= max_pct))
		n += (size_t)snprintf(why + n, cap - n,
				      "the validation NRMSE %.3g %% is over the %g %% limit "
				      "(--max-nrmse)",
				      100.0 * nrmse, max_pct);
	const struct {
		const char *name;
		const hs_estimate *e;
	} p[] = {{"b_Nm_s_per_rad", &r->b}, {"tau_coulomb_Nm", &r->tau_c}, {"L_H", &r->L}};
	/* a b below zero by less than 0.1 % of the motor's own electrical
	 * damping Kt Ke / R is no sign of a wrong model: on the preset (b = 0)
	 * the estimate came out -1.4e-7 +- 5.6e-8 against 1.2e-3 (the config
	 * gets 0, as for any negative b) */
	const double b_floor =
	    r->R.determined && r->R.value > 0 ? 1e-3 * r->Kt.value * r->Ke.value / r->R.value : 0.0;
	for (size_t k = 0; k < sizeof p / sizeof p[0] && n < cap; k++)
		if (p[k].e->determined && p[k].e->value < -2.0 * p[k].e->se &&
		    !(p[k].e == &r->b && -r->b.value < b_floor))
			n += (size_t)snprintf(why + n, cap - n,
					      "%s%s came out %.3g +- %.3g: significantly negative, "
					      "not physical",
					      n ? "; " : "", p[k].name, p[k].e->value, p[k].e->se);
}

static void row(const char *name, const char *unit, const hs_estimate *e)
{
	if (!e->determined) {
		printf("  %-16s %14s   not determined\n", name, "-");
		return;
	}
	/* digits enough to show the interval's width: 6, or more where the
	 * standard error is below the sixth (R = 2 +- 6.4e-07 printed as
	 * "2 [2, 2]" said nothing) */
	int digits = 6;
	if (e->se > 0 && e->value != 0) {
		double d = ceil(log10(fabs(e->value) / e->se)) + 2;
		digits = d > 15 ? 15 : d > 6 ? (int)d : 6;
	}
	if (e->se > 0)
		printf("  %-16s %14.*g +- %-10.3g [%.*g, %.*g] %s  (%s)\n", name, digits, e->value,
		       e->se, digits, e->value - 1.96 * e->se, digits, e->value + 1.96 * e->se,
		       unit, e->how);
	else
		printf("  %-16s %14.6g %s  (%s)\n", name, e->value, unit, e->how);
}

/* What the fit found, for the terminal. */
static void print_fit(const char *path, const hs_log *log, const hs_ident_result *r, bool val)
{
	printf("hilsim identify: %s, %zu rows at dt = %g s, %zu fitted (%s), speed from %s%s\n",
	       path, log->n, log->dt_s, r->rows, val ? "all" : "the first part",
	       log->from_counts ? "counts" : "theta_rad", r->used_current ? ", current used" : "");
	printf("\nidentifiable from voltage and speed:\n");
	row("g = Kt/(R J)", "1/(V s^2)", &r->g);
	row("p = (KtKe/R+b)/J", "1/s", &r->p);
	row("f = tau_c/J", "rad/s^2", &r->f);
	printf("  (mechanical time constant 1/p = %.4g ms; speed gain g/p = %.4g rad/s per V)\n",
	       1e3 / r->p.value, r->g.value / r->p.value);
	printf("\nmotor parameters:\n");
	row("R_ohm", "ohm", &r->R);
	row("L_H", "H", &r->L);
	row("Kt_Nm_per_A", "N m/A", &r->Kt);
	row("Ke_V_s_per_rad", "V s/rad", &r->Ke);
	row("J_kg_m2", "kg m^2", &r->J);
	row("b_Nm_s_per_rad", "N m s/rad", &r->b);
	row("tau_coulomb_Nm", "N m", &r->tau_c);
	if (r->notes[0]) { /* one note a line */
		printf("\nnotes:\n");
		for (const char *s = r->notes; *s;) {
			size_t len = strcspn(s, "\n");
			printf("  %.*s\n", (int)len, s);
			s += len + (s[len] == '\n');
		}
	}
	printf("\nfit: one-step speed prediction NRMSE %.3g %% of the speed range\n",
	       100 * r->fit_nrmse);
}

/* --plot PNG: the measured speed against the identified model's, over the
 * whole (folded) log, the rows the fit did not use shaded, and their
 * difference; from csv (hs_ident_validate_csv's), in dir. */
static bool plot_validation(const char *png, const char *dir, const char *what, double nrmse,
			    double t0_s, double t1_s)
{
	char script[PATH_MAX + 16];
	snprintf(script, sizeof script, "%s/plot.gp", dir);
	FILE *f = fopen(script, "w");
	if (!f)
		return false;
	fprintf(f, "out = ");
	hs_cli_gp_str(f, png);
	fprintf(f, "\ndata = ");
	hs_cli_gp_path(f, dir, "validation.csv");
	fprintf(f, "\nwhat = ");
	hs_cli_gp_str(f, what);
	fprintf(
	    f,
	    "\nset terminal pngcairo size 1100,800 font ',10' noenhanced\n"
	    "set output out\n"
	    "set datafile separator ','\n"
	    "set key top left box opaque\n"
	    "set grid\n"
	    "rpm = 60 / (2 * pi)\n"
	    "set multiplot layout 2,1 title 'hilsim identify: the identified model re-simulated "
	    "from rest on '.what.sprintf(' (validation NRMSE %%.3g %%%%)', %.17g)\n"
	    "set ylabel 'speed (rpm)'\n"
	    "set object 1 rect from %.17g, graph 0 to %.17g, graph 1 behind fc rgb '#eceff1' "
	    "fs solid noborder\n"
	    "set label 1 'validation (not fitted)' at %.17g, graph 0.06 offset 1,0 front\n"
	    "plot data every ::1 using 1:($3*rpm) with lines lw 1.2 lc rgb '#1565c0' title "
	    "'measured (the log)', \\\n"
	    "     data every ::1 using 1:($4*rpm) with lines lw 1.2 dt 2 lc rgb '#c62828' title "
	    "'identified model'\n"
	    "unset key\n"
	    "set ylabel 'model - measured (rpm)'\n"
	    "set xlabel 'time (s)'\n"
	    "plot data every ::1 using 1:(($4-$3)*rpm) with lines lw 0.6 lc rgb '#455a64' "
	    "notitle\n"
	    "unset multiplot\n",
	    100 * nrmse, t0_s, t1_s, t0_s);
	fclose(f);
	bool ok = hs_cli_gnuplot(script);
	unlink(script);
	return ok;
}

/* The identified model re-simulated on the rows it did not fit (or on
 * the validation log), refused over max_nrmse_pct, written to out; with
 * plot, drawn too. */
static int validate_and_write(const char *path, const hs_log *log, const hs_log *vlog,
			      const char *val, const hs_ident_result *r, const hs_ident_opts *io,
			      const char *out, const char *plot, double max_nrmse_pct)
{
	hs_err err;
	hs_motor_params mp;
	/* without --out no config is written: the re-simulation only needs
	 * the voltage it is given (duty = V / Vbat) and the angle, so a
	 * log without Vbat or cpr still validates (--out refused them above) */
	hs_ident_opts vo = *io;
	if (!out && !(vo.vbat_V > 0)) {
		for (size_t k = 0; k < log->n; k++)
			vo.vbat_V = fmax(vo.vbat_V, fabs(log->voltage_V[k]));
		for (size_t k = 0; val && k < vlog->n; k++)
			vo.vbat_V = fmax(vo.vbat_V, fabs(vlog->voltage_V[k]));
	}
	if (!out && vo.cpr == 0)
		vo.cpr = 4;
	if (hs_ident_params(r, &vo, &mp, &err)) {
		fprintf(stderr, "hilsim identify: %s\n", err.msg);
		return HS_EXIT_FAIL;
	}
	char dir[] = "/tmp/hilsim-identify-XXXXXX", csv_path[sizeof dir + 16] = "";
	FILE *csv = NULL;
	if (plot && mkdtemp(dir)) {
		snprintf(csv_path, sizeof csv_path, "%s/validation.csv", dir);
		csv = fopen(csv_path, "w");
	}
	if (plot && !csv) {
		fprintf(stderr, "hilsim identify: --plot %s: no room for its data: %s\n", plot,
			strerror(errno));
		return HS_EXIT_FAIL;
	}
	double nrmse = val ? hs_ident_validate_csv(vlog, &mp, 0, vlog->n, csv)
			   : hs_ident_validate_csv(log, &mp, io->count, log->n - io->count, csv);
	printf("validation: the identified model re-simulated from rest on %s: speed NRMSE "
	       "%.3g %%\n",
	       val ? val : "the rows it did not fit", 100 * nrmse);
	bool plotted = true;
	if (csv) {
		bool written = fclose(csv) == 0;
		char what[PATH_MAX + 64];
		snprintf(what, sizeof what, "%s%s", val ? val : path,
			 val ? "" : " (its last rows)");
		/* the validated rows' span, in the log's own time */
		const hs_log *vl = val ? vlog : log;
		double t0 = val ? 0.0 : (double)io->count * log->dt_s;
		plotted = written && plot_validation(plot, dir, what, nrmse, t0,
						     (double)(vl->n - 1) * vl->dt_s);
		unlink(csv_path);
		rmdir(dir);
		if (plotted)
			printf("wrote %s\n", plot);
		else
			fprintf(stderr,
				"hilsim identify: --plot %s: not written (gnuplot failed, "
				"or the folder is not writable)\n",
				plot);
	}
	char why[512] = "";
	refusal(r, nrmse, max_nrmse_pct, why, sizeof why);
	if (why[0]) {
		fprintf(stderr, "hilsim identify: REFUSED: %s%s\n", why,
			out ? "; no config written" : "");
		return HS_EXIT_FAIL;
	}
	if (out) {
		FILE *f = fopen(out, "w");
		char comment[1400];
		snprintf(comment, sizeof comment,
			 "identified by hilsim identify from %s\nvalidation NRMSE %.3g %%\n%s",
			 path, 100 * nrmse, r->notes);
		bool wrote = f && !hs_motor_write(f, &mp, comment);
		if (f && fclose(f) != 0)
			wrote = false;
		if (!wrote) {
			fprintf(stderr, "hilsim identify: --out %s: cannot write: %s\n", out,
				strerror(errno));
			return HS_EXIT_FAIL;
		}
		printf("wrote %s\n", out);
	}
	return plotted ? HS_EXIT_OK : HS_EXIT_FAIL;
}

int hs_cmd_identify(int argc, char **argv)
{
	enum {
		O_VBAT = 300,
		O_CPR,
		O_NOI,
		O_FIXR,
		O_FIXL,
		O_B,
		O_SPLIT,
		O_VAL,
		O_MAXN,
		O_PLOT,
		O_ANGLE,
		O_HELP
	};
	static const struct option longs[] = {{"vbat", required_argument, 0, O_VBAT},
					      {"cpr", required_argument, 0, O_CPR},
					      {"ignore-current", no_argument, 0, O_NOI},
					      {"fix-R", required_argument, 0, O_FIXR},
					      {"fix-L", required_argument, 0, O_FIXL},
					      {"assume-b", required_argument, 0, O_B},
					      {"split", required_argument, 0, O_SPLIT},
					      {"validate", required_argument, 0, O_VAL},
					      {"max-nrmse", required_argument, 0, O_MAXN},
					      {"out", required_argument, 0, 'o'},
					      {"plot", required_argument, 0, O_PLOT},
					      {"angle", required_argument, 0, O_ANGLE},
					      {"help", no_argument, 0, O_HELP},
					      {0, 0, 0, 0}};
	hs_log_opts lo = {0};
	hs_ident_opts io = {0};
	double split = 0.7, max_nrmse_pct = 5.0;
	const char *out = NULL, *val = NULL, *plot = NULL, *angle = NULL;
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:", longs, NULL)) != -1) {
		switch (c) {
		case O_VBAT:
			if (!hs_opt_double("identify", "--vbat", optarg, 1e-3, 1e5, &lo.vbat_V))
				return hs_usage_error("identify");
			io.vbat_V = lo.vbat_V;
			break;
		case O_CPR:
			if (!hs_opt_u64("identify", "--cpr", optarg, 4, UINT32_MAX, &u))
				return hs_usage_error("identify");
			lo.cpr = io.cpr = (unsigned)u;
			break;
		case O_NOI: lo.ignore_current = true; break;
		case O_FIXR:
			if (!hs_opt_double("identify", "--fix-R", optarg, 1e-6, 1e6, &io.fix_R_ohm))
				return hs_usage_error("identify");
			break;
		case O_FIXL:
			if (!hs_opt_double("identify", "--fix-L", optarg, 0, 10, &io.fix_L_H))
				return hs_usage_error("identify");
			io.fix_L = true;
			break;
		case O_B:
			if (!hs_opt_double("identify", "--assume-b", optarg, 0, 1e3, &io.assume_b))
				return hs_usage_error("identify");
			break;
		case O_SPLIT:
			if (!hs_opt_double("identify", "--split", optarg, 0.1, 1.0, &split))
				return hs_usage_error("identify");
			break;
		case O_VAL: val = optarg; break;
		case O_MAXN:
			if (!hs_opt_double("identify", "--max-nrmse", optarg, 0.001, 1000,
					   &max_nrmse_pct))
				return hs_usage_error("identify");
			break;
		case 'o': out = optarg; break;
		case O_PLOT: plot = optarg; break;
		case O_ANGLE:
			if (strcmp(optarg, "counts") != 0 && strcmp(optarg, "theta_rad") != 0) {
				fprintf(
				    stderr,
				    "hilsim identify: --angle %s: must be counts or theta_rad\n",
				    optarg);
				return hs_usage_error("identify");
			}
			angle = optarg;
			break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("identify");
		}
	}
	if (optind + 1 != argc) {
		fprintf(stderr, "hilsim identify: give exactly one log\n");
		return hs_usage_error("identify");
	}
	/* the angle the fit reads: the counts where --cpr is given (as an
	 * ECU logs it), unless --angle theta_rad; --cpr still sets the
	 * config's encoder */
	if (angle && strcmp(angle, "counts") == 0 && io.cpr == 0) {
		fprintf(stderr, "hilsim identify: --angle counts needs --cpr N (the counts per "
				"revolution after x4)\n");
		return hs_usage_error("identify");
	}
	if (angle && strcmp(angle, "theta_rad") == 0)
		lo.cpr = 0;
	hs_log log, vlog = {0};
	hs_err err;
	/* Vbat from the log itself when it has voltage_V beside duty */
	double vlog_V = log_vbat(argv[optind]);
	bool vbat_from_log = false;
	if (!(lo.vbat_V > 0) && vlog_V > 0) {
		lo.vbat_V = io.vbat_V = vlog_V;
		vbat_from_log = true;
	} else if (lo.vbat_V > 0 && vlog_V > 0 && fabs(vlog_V / lo.vbat_V - 1.0) > 0.01) {
		fprintf(stderr,
			"hilsim identify: warning: --vbat %g, but the log's voltage_V / duty says "
			"%.6g V\n",
			lo.vbat_V, vlog_V);
	}
	if (out && (!(io.vbat_V > 0) || io.cpr == 0)) {
		fprintf(stderr, "hilsim identify: --out %s: the config needs %s: %s\n", out,
			!(io.vbat_V > 0) ? "Vbat_V" : "the encoder's cpr",
			!(io.vbat_V > 0) ? "the log has no duty beside voltage_V; give --vbat V"
					 : "give --cpr N (the counts per revolution after x4)");
		return HS_EXIT_USAGE;
	}
	if (hs_log_read(argv[optind], &lo, &log, &err)) {
		fprintf(stderr, "hilsim identify: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	if (log.from_counts)
		printf("hilsim identify: %s: the angle from its counts column at %u counts a turn "
		       "(--cpr; --angle theta_rad fits its theta_rad column)\n",
		       argv[optind], lo.cpr);
	else
		printf("hilsim identify: %s: the angle from its theta_rad column%s\n", argv[optind],
		       io.cpr ? " (--angle theta_rad; the config's encoder from --cpr)"
			      : " (--cpr N fits its counts column instead)");
	if (vbat_from_log)
		printf("hilsim identify: Vbat %.6g V, from the log's voltage_V / duty\n", vlog_V);
	if (val && hs_log_read(val, &lo, &vlog, &err)) {
		fprintf(stderr, "hilsim identify: %s\n", err.msg);
		hs_log_free(&log);
		return HS_EXIT_USAGE;
	}
	io.first = 0;
	io.count = val ? log.n : (size_t)((double)log.n * split);
	hs_ident_result r;
	int rc = HS_EXIT_OK;
	if (hs_identify(&log, &io, &r, &err)) {
		fprintf(stderr, "hilsim identify: %s: %s\n", argv[optind], err.msg);
		rc = HS_EXIT_USAGE;
		goto done;
	}
	print_fit(argv[optind], &log, &r, val != NULL);
	if (r.individual) {
		rc = validate_and_write(argv[optind], &log, val ? &vlog : NULL, val, &r, &io, out,
					plot, max_nrmse_pct);
	} else if (out) {
		fprintf(stderr,
			"hilsim identify: --out %s: not written: the individual parameters are not "
			"determined (log current_A, or give --fix-R OHM)\n",
			out);
		rc = HS_EXIT_FAIL;
	}
done:
	hs_log_free(&log);
	hs_log_free(&vlog);
	return rc;
}
