/* hilsim run's options, shared by the wire links (cmd_run.c) and CAN
 * (cmd_run_can.c). */
#ifndef HS_CMD_RUN_H
#define HS_CMD_RUN_H

#include <stdbool.h>
#include <stdint.h>

#include "cli_plant.h"
#include "cli_web.h"
#include "hilsim/engine.h"
#include "hilsim/hil.h"

typedef struct run_opts {
	const char *motor, *link, *allow, *trace, *summary_json, *record, *status_json, *arrivals;
	const char *dbc, *map; /* --link can: */
	bool force;
	hs_hil_cfg hil;
	hs_engine_cfg rt;
	bool lockstep, quiet;
	double duration_s, idle_s;
	uint64_t trace_every;
	uint64_t time_scale; /* wall period = plant step * time_scale */
	double start_phase;  /* >= 0: start at the ECU's first command, this far after it */
	hs_cli_plant plant;  /* --plant: an FMU instead of the motor bank */
	hs_cli_web_opts web; /* --web, --stream */
} run_opts;

/* hilsim run --link can:IFACE: the session on CAN through --dbc and --map. */
int hs_run_can(run_opts *o);

#endif
