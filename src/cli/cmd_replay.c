/* hilsim replay: a recorded session through the same plant, offline. */
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "hilsim/fmu_plant.h"
#include "hilsim/live.h"
#include "hilsim/record.h"

static void usage(FILE *f)
{
	fprintf(f, "usage: hilsim replay [OPTIONS] RECORD\n\n"
		   "Replays the commands that 'hilsim run --record RECORD' saw, cycle by cycle,\n"
		   "through the same plant (motor, solver, dt, watchdog, all taken from the\n"
		   "record), offline and deterministic. The trace is the recorded session's\n"
		   "plant trace exactly, so a failure seen on the bench becomes a regression\n"
		   "test: replay it in CI and compare.\n\n"
		   "options:\n"
		   "  -o, --trace FILE   write the trace here ('-' = stdout, the default)\n"
		   "      --plant FMU    a record of a session on an FMU plant names the FMU\n"
		   "      --map FILE     and its map; these replace them (the FMU moved)\n"
		   "  -q, --quiet        no summary\n"
		   "  -h, --help         this text\n\n"
		   "trace columns: " HS_TRACE_HEADER "\n"
		   "exit codes: 0 ok, 1 replay failed, 2 usage or a bad record\n");
}

/* The record through its plant (the FMU it names, opened here; or the
 * motor bank it describes), with its live controls, if any. */
static hs_status replay_record(const hs_record *r, FILE *f, hs_err *err)
{
	if (!r->plant[0])
		return hs_live_replay(r, NULL, f, err);
	const char *sets[64];
	for (size_t k = 0; k < r->n_plant_sets; k++)
		sets[k] = r->plant_set[k];
	hs_fmu_plant *fp;
	hs_err e;
	hs_status st =
	    hs_fmu_plant_new(r->plant, r->plant_map, sets, r->n_plant_sets, r->cfg.dt_s, &fp, &e);
	if (st)
		return hs_fail(err, st, "the record's plant: %s", e.msg);
	hs_plant_model pm = hs_fmu_plant_model(fp);
	st = hs_live_replay(r, &pm, f, err);
	if (!st && hs_fmu_plant_error(fp))
		st = hs_fail(err, HS_ERR_INVALID, "the plant stopped: %s", hs_fmu_plant_error(fp));
	hs_fmu_plant_free(fp);
	return st;
}

int hs_cmd_replay(int argc, char **argv)
{
	enum { O_HELP = 300, O_PLANT, O_MAP };
	static const struct option longs[] = {
	    {"trace", required_argument, 0, 'o'}, {"plant", required_argument, 0, O_PLANT},
	    {"map", required_argument, 0, O_MAP}, {"quiet", no_argument, 0, 'q'},
	    {"help", no_argument, 0, O_HELP},     {0, 0, 0, 0}};
	const char *out = "-", *plant = NULL, *map = NULL;
	bool quiet = false;
	int c;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:q", longs, NULL)) != -1) {
		switch (c) {
		case 'o': out = optarg; break;
		case 'q': quiet = true; break;
		case O_PLANT: plant = optarg; break;
		case O_MAP: map = optarg; break;
		case O_HELP: usage(stdout); return HS_EXIT_OK;
		default: return hs_usage_error("replay");
		}
	}
	if (!plant != !map) {
		fprintf(stderr, "hilsim replay: --plant and --map go together\n");
		return hs_usage_error("replay");
	}
	if (optind + 1 != argc) {
		fprintf(stderr, "hilsim replay: give exactly one record file\n");
		return hs_usage_error("replay");
	}
	hs_record r;
	hs_err err;
	if (hs_record_read(argv[optind], &r, &err)) {
		fprintf(stderr, "hilsim replay: %s\n", err.msg);
		return HS_EXIT_USAGE;
	}
	FILE *f = strcmp(out, "-") == 0 ? stdout : fopen(out, "w");
	if (!f) {
		fprintf(stderr, "hilsim replay: --trace %s: cannot open\n", out);
		hs_record_free(&r);
		return HS_EXIT_USAGE;
	}
	if (plant && !r.plant[0]) {
		fprintf(stderr,
			"hilsim replay: %s: a session on the motor bank; --plant is for a "
			"record of an FMU plant\n",
			argv[optind]);
		hs_record_free(&r);
		return HS_EXIT_USAGE;
	}
	if (plant) {
		snprintf(r.plant, sizeof r.plant, "%s", plant);
		snprintf(r.plant_map, sizeof r.plant_map, "%s", map);
	}
	if (r.plant[0] && !quiet)
		fprintf(stderr, "hilsim replay: through the FMU %s (map %s)\n", r.plant,
			r.plant_map);
	hs_status st = replay_record(&r, f, &err);
	int rc = st ? HS_EXIT_FAIL : HS_EXIT_OK;
	if (st)
		fprintf(stderr, "hilsim replay: %s\n", err.msg);
	else if (!quiet)
		fprintf(stderr,
			"hilsim replay: %zu commands, %zu skips, %" PRIu64
			" steps of %g s replayed\n",
			r.n_cmds, r.n_skips, r.steps, r.cfg.dt_s);
	if (f != stdout && fclose(f) != 0)
		rc = HS_EXIT_FAIL;
	hs_record_free(&r);
	return rc;
}
