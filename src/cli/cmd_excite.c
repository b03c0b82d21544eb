/* hilsim excite: duty profiles designed for identification. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "hilsim/ident.h"

#define HS_EXCITE_MAX_SAMPLES 20000000.0 /* 160 MB of doubles */

static void usage(FILE *f)
{
	fprintf(f,
		"usage: hilsim excite [OPTIONS]\n\n"
		"Writes a duty profile for identification as CSV (t_s,duty), for\n"
		"'hilsim sim --duty-file' or an ECU to play. The same seed, the same profile.\n\n"
		"options:\n"
		"      --type KIND     prbs (default), chirp, multisine or steps\n"
		"  -T, --duration S    length (default 5)\n"
		"      --dt S          sample time (default 1e-3); at most 2e7 samples (160 MB)\n"
		"      --offset D      mean duty (default 0.5)\n"
		"      --amplitude A   swing around the offset (default 0.3)\n"
		"      --hold S        prbs bit time / step hold (default 0.02: several tau_m)\n"
		"      --f0 HZ         chirp and multisine: lowest frequency (default 0.5)\n"
		"      --f1 HZ         highest frequency (default 50)\n"
		"      --seed N        prbs and steps (default 1)\n"
		"  -o, --out FILE      output, '-' for stdout (default -)\n"
		"  -h, --help          this text\n\n"
		"Keep offset +- amplitude within 0..1 (unipolar) and ramp into it on a real\n"
		"motor: docs/identification.md says how to run an experiment safely.\n");
}

/* --type NAME. False (printed) for another word. */
static bool excite_kind(const char *name, hs_excite_kind *kind)
{
	static const struct {
		const char *name;
		hs_excite_kind kind;
	} kinds[] = {{"prbs", HS_EXC_PRBS},
		     {"chirp", HS_EXC_CHIRP},
		     {"multisine", HS_EXC_MULTISINE},
		     {"steps", HS_EXC_STEPS}};
	for (size_t k = 0; k < sizeof kinds / sizeof kinds[0]; k++)
		if (!strcmp(name, kinds[k].name)) {
			*kind = kinds[k].kind;
			return true;
		}
	fprintf(stderr, "hilsim excite: --type '%s': prbs, chirp, multisine or steps\n", name);
	return false;
}

/* The profile as t_s,duty CSV to out ("-": stdout). */
static int write_profile(const char *out, const hs_excite_opts *o, const double *d, size_t n)
{
	FILE *f = strcmp(out, "-") == 0 ? stdout : fopen(out, "w");
	if (!f) {
		fprintf(stderr, "hilsim excite: --out %s: cannot open: %s\n", out, strerror(errno));
		return HS_EXIT_USAGE;
	}
	fprintf(f, "t_s,duty\n");
	for (size_t k = 0; k < n; k++)
		fprintf(f, "%.9g,%.9g\n", (double)k * o->dt_s, d[k]);
	if ((f != stdout && fclose(f) != 0) || (f == stdout && fflush(f) != 0)) {
		fprintf(stderr, "hilsim excite: writing %s failed\n", out);
		return HS_EXIT_FAIL;
	}
	return HS_EXIT_OK;
}

int hs_cmd_excite(int argc, char **argv)
{
	enum { O_TYPE = 300, O_DT, O_OFF, O_AMP, O_HOLD, O_F0, O_F1, O_SEED, O_HELP };
	static const struct option longs[] = {
	    {"type", required_argument, 0, O_TYPE},     {"duration", required_argument, 0, 'T'},
	    {"dt", required_argument, 0, O_DT},         {"offset", required_argument, 0, O_OFF},
	    {"amplitude", required_argument, 0, O_AMP}, {"hold", required_argument, 0, O_HOLD},
	    {"f0", required_argument, 0, O_F0},         {"f1", required_argument, 0, O_F1},
	    {"seed", required_argument, 0, O_SEED},     {"out", required_argument, 0, 'o'},
	    {"help", no_argument, 0, O_HELP},           {0, 0, 0, 0}};
	hs_excite_opts o = {.kind = HS_EXC_PRBS,
			    .duration_s = 5,
			    .dt_s = 1e-3,
			    .offset = 0.5,
			    .amplitude = 0.3,
			    .hold_s = 0.02,
			    .f0_hz = 0.5,
			    .f1_hz = 50,
			    .seed = 1};
	const char *out = "-";
	uint64_t u;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "T:o:", longs, NULL)) != -1) {
		switch (c) {
		case O_TYPE:
			if (!excite_kind(optarg, &o.kind))
				return hs_usage_error("excite");
			break;
		case 'T':
			if (!hs_opt_double("excite", "--duration", optarg, 1e-3, 1e6,
					   &o.duration_s))
				return hs_usage_error("excite");
			break;
		case O_DT:
			if (!hs_opt_double("excite", "--dt", optarg, 1e-7, 10, &o.dt_s))
				return hs_usage_error("excite");
			break;
		case O_OFF:
			if (!hs_opt_double("excite", "--offset", optarg, -1, 1, &o.offset))
				return hs_usage_error("excite");
			break;
		case O_AMP:
			if (!hs_opt_double("excite", "--amplitude", optarg, 0, 2, &o.amplitude))
				return hs_usage_error("excite");
			break;
		case O_HOLD:
			if (!hs_opt_double("excite", "--hold", optarg, 1e-7, 1e3, &o.hold_s))
				return hs_usage_error("excite");
			break;
		case O_F0:
			if (!hs_opt_double("excite", "--f0", optarg, 1e-6, 1e6, &o.f0_hz))
				return hs_usage_error("excite");
			break;
		case O_F1:
			if (!hs_opt_double("excite", "--f1", optarg, 1e-6, 1e6, &o.f1_hz))
				return hs_usage_error("excite");
			break;
		case O_SEED:
			if (!hs_opt_u64("excite", "--seed", optarg, 0, UINT64_MAX, &u))
				return hs_usage_error("excite");
			o.seed = (unsigned long)u;
			break;
		case 'o': out = optarg; break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("excite");
		}
	}
	if (o.offset - o.amplitude < -1 || o.offset + o.amplitude > 1) {
		fprintf(stderr, "hilsim excite: offset %g +- amplitude %g leaves -1..1\n", o.offset,
			o.amplitude);
		return hs_usage_error("excite");
	}
	if (optind < argc) {
		fprintf(stderr, "hilsim excite: unexpected argument '%s'\n", argv[optind]);
		return hs_usage_error("excite");
	}
	/* the profile is built in memory: 8 bytes a sample, at most HS_EXCITE_MAX_SAMPLES */
	double n_d = floor(o.duration_s / o.dt_s + 0.5) + 1.0;
	if (n_d > HS_EXCITE_MAX_SAMPLES) {
		fprintf(
		    stderr,
		    "hilsim excite: -T %g s at --dt %g s is %.0f samples (%.0f MB): at most %.0f "
		    "(%.0f MB); use a larger --dt or a shorter -T\n",
		    o.duration_s, o.dt_s, n_d, n_d * 8 / 1e6, (double)HS_EXCITE_MAX_SAMPLES,
		    HS_EXCITE_MAX_SAMPLES * 8 / 1e6);
		return HS_EXIT_USAGE;
	}
	size_t n = (size_t)n_d;
	double *d = malloc(n * sizeof *d);
	hs_err err;
	if (!d || hs_excite(&o, d, n, &err)) {
		fprintf(stderr, "hilsim excite: %s\n", d ? err.msg : "out of memory");
		free(d);
		return HS_EXIT_USAGE;
	}
	int rc = write_profile(out, &o, d, n);
	free(d);
	return rc;
}
