/* hilsim identify: a logged run in, motor parameters and a config out. */
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "hilsim/config.h"
#include "hilsim/ident.h"

static void usage(FILE *f)
{
	fprintf(
	    f, "usage: hilsim identify [OPTIONS] LOG.csv\n\n"
	       "Estimates the motor's parameters from a logged run by least squares on the\n"
	       "exact discretised model, with standard errors and 95 %% intervals, and\n"
	       "re-simulates the result on data it did not fit. See docs/identification.md.\n\n"
	       "The log needs t_s (uniform), voltage_V (or duty with --vbat), theta_rad (or\n"
	       "counts with --cpr); current_A is used when present. hilsim sim and hilsim run\n"
	       "traces qualify.\n\n"
	       "options:\n"
	       "      --vbat V          supply voltage: turns a duty column into volts, and goes\n"
	       "                        into the config written (default 48)\n"
	       "      --cpr N           use the counts column at N counts per revolution\n"
	       "      --ignore-current  identify from voltage and speed only\n"
	       "      --fix-R OHM       R as measured (ohmmeter): lets voltage and speed alone\n"
	       "                        give Kt, J and tau_c (b is then assumed, see --assume-b)\n"
	       "      --assume-b B      viscous friction to assume with --fix-R (default 0)\n"
	       "      --split F         fit the first fraction F of the log, validate on the rest\n"
	       "                        (default 0.7)\n"
	       "      --validate LOG2   fit all of LOG, validate on LOG2 instead\n"
	       "  -o, --out FILE        write a motor config (sim, run and test read it)\n"
	       "      --help            this text\n\n"
	       "exit codes: 0 ok, 1 the fit failed, 2 usage or a log that cannot identify (too\n"
	       "short, no excitation, missing columns, NaN, time not increasing)\n");
}

static void row(const char *name, const char *unit, const hs_estimate *e)
{
	if (!e->determined) {
		printf("  %-16s %14s   not determined\n", name, "-");
		return;
	}
	if (e->se > 0)
		printf("  %-16s %14.6g +- %-10.3g [%.6g, %.6g] %s  (%s)\n", name, e->value, e->se,
		       e->value - 1.96 * e->se, e->value + 1.96 * e->se, unit, e->how);
	else
		printf("  %-16s %14.6g %s  (%s)\n", name, e->value, unit, e->how);
}

int hs_cmd_identify(int argc, char **argv)
{
	enum { O_VBAT = 300, O_CPR, O_NOI, O_FIXR, O_B, O_SPLIT, O_VAL, O_HELP };
	static const struct option longs[] = {
	    {"vbat", required_argument, 0, O_VBAT},    {"cpr", required_argument, 0, O_CPR},
	    {"ignore-current", no_argument, 0, O_NOI}, {"fix-R", required_argument, 0, O_FIXR},
	    {"assume-b", required_argument, 0, O_B},   {"split", required_argument, 0, O_SPLIT},
	    {"validate", required_argument, 0, O_VAL}, {"out", required_argument, 0, 'o'},
	    {"help", no_argument, 0, O_HELP},          {0, 0, 0, 0}};
	hs_log_opts lo = {.vbat_V = 48.0};
	hs_ident_opts io = {.vbat_V = 48.0};
	double split = 0.7;
	const char *out = NULL, *val = NULL;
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
		case O_B:
			if (!hs_opt_double("identify", "--assume-b", optarg, 0, 1e3, &io.assume_b))
				return hs_usage_error("identify");
			break;
		case O_SPLIT:
			if (!hs_opt_double("identify", "--split", optarg, 0.1, 1.0, &split))
				return hs_usage_error("identify");
			break;
		case O_VAL: val = optarg; break;
		case 'o': out = optarg; break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("identify");
		}
	}
	if (optind + 1 != argc) {
		fprintf(stderr, "hilsim identify: give exactly one log\n");
		return hs_usage_error("identify");
	}
	hs_log log, vlog = {0};
	hs_err err;
	if (hs_log_read(argv[optind], &lo, &log, &err)) {
		fprintf(stderr, "hilsim identify: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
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
	printf("hilsim identify: %s, %zu rows at dt = %g s, %zu fitted (%s), speed from %s%s\n",
	       argv[optind], log.n, log.dt_s, r.rows, val ? "all" : "the first part",
	       log.from_counts ? "counts" : "theta_rad", r.used_current ? ", current used" : "");
	printf("\nidentifiable from voltage and speed:\n");
	row("g = Kt/(R J)", "1/(V s^2)", &r.g);
	row("p = (KtKe/R+b)/J", "1/s", &r.p);
	row("f = tau_c/J", "rad/s^2", &r.f);
	printf("  (mechanical time constant 1/p = %.4g ms; speed gain g/p = %.4g rad/s per V)\n",
	       1e3 / r.p.value, r.g.value / r.p.value);
	printf("\nmotor parameters:\n");
	row("R_ohm", "ohm", &r.R);
	row("L_H", "H", &r.L);
	row("Kt_Nm_per_A", "N m/A", &r.Kt);
	row("Ke_V_s_per_rad", "V s/rad", &r.Ke);
	row("J_kg_m2", "kg m^2", &r.J);
	row("b_Nm_s_per_rad", "N m s/rad", &r.b);
	row("tau_coulomb_Nm", "N m", &r.tau_c);
	if (r.notes[0])
		printf("\nnotes:\n  %s\n", r.notes);
	for (char *p = r.notes; (p = strchr(p, '\n'));)
		*p++ = ' ';
	printf("\nfit: one-step speed prediction NRMSE %.3g %% of the speed range\n",
	       100 * r.fit_nrmse);
	if (r.individual) {
		hs_motor_params mp;
		if (hs_ident_params(&r, &io, &mp, &err)) {
			fprintf(stderr, "hilsim identify: %s\n", err.msg);
			rc = HS_EXIT_FAIL;
			goto done;
		}
		double nrmse = val ? hs_ident_validate(&vlog, &mp, 0, vlog.n)
				   : hs_ident_validate(&log, &mp, io.count, log.n - io.count);
		printf("validation: the identified model re-simulated from rest on %s: speed NRMSE "
		       "%.3g %%\n",
		       val ? val : "the rows it did not fit", 100 * nrmse);
		if (out) {
			FILE *f = fopen(out, "w");
			char comment[1400];
			snprintf(
			    comment, sizeof comment,
			    "identified by hilsim identify from %s\nvalidation NRMSE %.3g %%\n%s",
			    argv[optind], 100 * nrmse, r.notes);
			if (!f || hs_motor_write(f, &mp, comment) || fclose(f)) {
				fprintf(stderr, "hilsim identify: --out %s: cannot write\n", out);
				rc = HS_EXIT_FAIL;
				goto done;
			}
			printf("wrote %s\n", out);
		}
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
