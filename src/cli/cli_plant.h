/* --plant FMU --map MAP [--set NAME=VALUE]... [--force-timing]: an FMU as
 * the session's plant, for sim, run, test and pil alike. */
#ifndef HS_CLI_PLANT_H
#define HS_CLI_PLANT_H

#include <getopt.h>
#include <stdbool.h>

#include "hilsim/fmu_plant.h"
#include "hilsim/hil.h"
#include "hilsim/record.h"

enum {
	HS_OPT_PLANT = 900,
	HS_OPT_MAP,
	HS_OPT_SET,
	HS_OPT_FORCE_TIMING,
	HS_OPT_FMU_MAX_MB,
	HS_OPT_FMU_TIMEOUT,
	HS_OPT_FMU_HELPER,
	HS_OPT_FMU_IN_PROCESS
};

/* --plant-map is the plant's map everywhere; --map is too where the
 * command has no other map (all but run, whose --map is a CAN map unless
 * the link is not CAN and --plant is given). */
#define HS_PLANT_LONG_OPTIONS                                                                      \
	{"plant", required_argument, 0, HS_OPT_PLANT},                                             \
	    {"plant-map", required_argument, 0, HS_OPT_MAP},                                       \
	    {"set", required_argument, 0, HS_OPT_SET},                                             \
	    {"fmu-max-mb", required_argument, 0, HS_OPT_FMU_MAX_MB},                               \
	    {"fmu-timeout", required_argument, 0, HS_OPT_FMU_TIMEOUT},                             \
	    {"fmu-helper", no_argument, 0, HS_OPT_FMU_HELPER},                                     \
	    {"fmu-in-process", no_argument, 0, HS_OPT_FMU_IN_PROCESS},                             \
	{                                                                                          \
		"force-timing", no_argument, 0, HS_OPT_FORCE_TIMING                                \
	}
#define HS_PLANT_MAP_OPTION                                                                        \
	{                                                                                          \
		"map", required_argument, 0, HS_OPT_MAP                                            \
	}

#define HS_PLANT_HELP                                                                              \
	"      --plant FMU          an FMI 3.0 / 2.0 Co-Simulation FMU as the plant instead\n"     \
	"                           of the motor bank (docs/fmi.md)\n"                             \
	"      --map FILE           with --plant (also --plant-map): which FMU variables\n"        \
	"                           are the duty, the counts (or an angle), speed and\n"           \
	"                           current\n"                                                     \
	"      --set NAME=VALUE     with --plant: an FMU parameter (repeatable)\n"                 \
	"      --force-timing       with --plant: start even when the FMU's warm-up doStep\n"      \
	"                           p99 exceeds the map's share of the period\n"                   \
	"      --fmu-max-mb N       with --plant: let the FMU unpack to N MiB (default 256,\n"     \
	"                           16 for its modelDescription.xml; docs/fmi.md)\n"               \
	"      --fmu-in-process     with --plant: run the FMU's code in hilsim's own process\n"    \
	"                           (for an FMU you trust: a crash in it ends hilsim).\n"          \
	"                           Without it (--fmu-helper) the code runs in a helper,\n"        \
	"                           hilsim-fmu-host: a crash or a hang ends the run with\n"        \
	"                           its reason, not hilsim (each call a round trip)\n"             \
	"      --fmu-timeout S      with the helper: a call into the FMU over S seconds\n"         \
	"                           ends the run (default 10)\n"

#define HS_PLANT_MAX_SETS 64

typedef struct hs_cli_plant {
	const char *fmu, *map;
	const char *sets[HS_PLANT_MAX_SETS];
	size_t n_sets;
	bool force_timing;
	uint64_t max_mb;      /* --fmu-max-mb; 0: the defaults */
	double timeout_s;     /* --fmu-timeout; 0: the default */
	bool helper;          /* --fmu-helper (the default, said) */
	bool in_process;      /* --fmu-in-process */
	bool quiet;           /* -q: no warm-up line (errors and refusals still said) */
	const char *bank_opt; /* a motor-bank option given (--motor, --axes, --solver...) */
	hs_fmu_plant *fp;
	char fmu_abs[4096], map_abs[4096]; /* for the record */
} hs_cli_plant;

/* What a record says of the plant (meta's plant fields; none for the
 * motor bank). After hs_cli_plant_setup. */
void hs_cli_plant_record_meta(const hs_cli_plant *p, hs_record_meta *meta);

/* Takes one of the options above: 1 taken, 0 not one of them, -1 bad
 * (printed). */
int hs_cli_plant_option(const char *cmd, int c, const char *arg, hs_cli_plant *p);

/* Checks the options go together: false (printed) if not. */
bool hs_cli_plant_check(const char *cmd, const hs_cli_plant *p);

/* With --plant: opens the FMU for steps of dt_s, times its doStep in a
 * warm-up and prints that beside the period; refuses (exit 2) when
 * realtime and the p99 is over the map's share of the period, unless
 * --force-timing. Then cfg gets the plant model, its axes and the INFO
 * motor. HS_EXIT_OK or HS_EXIT_USAGE (printed). Without --plant: nothing. */
int hs_cli_plant_setup(const char *cmd, hs_cli_plant *p, double dt_s, bool realtime,
		       hs_hil_cfg *cfg);

/* After the run: true (and the call printed) if the FMU failed. */
bool hs_cli_plant_failed(const char *cmd, const hs_cli_plant *p);

void hs_cli_plant_free(hs_cli_plant *p);

#endif
