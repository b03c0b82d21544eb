/* The scenario runner's ECU at the far end of its link: the process it
 * starts (the reference ECU, or the file's [ecu] command) and where the
 * running program lives. Internal to src/scenario. */
#ifndef HS_SCENARIO_ECU_H
#define HS_SCENARIO_ECU_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/ecu_process.h"
#include "hilsim/endpoint.h"
#include "hilsim/scenario.h"

/* A link that carries the ECU's own frames through a matrix (can:IFACE). */
bool hs_scn_matrix_link(const hs_scenario *s);
/* Starts the scenario's ECU process (the reference ECU, or [ecu] command)
 * as ep's peer; an external or PIL ECU is none (true, *ecu NULL). False,
 * with why, if it cannot start. ecu_log: the reference ECU's --log, or
 * NULL. */
bool hs_scn_start_ecu(const hs_scenario *s, const hs_scenario_opts *o, hs_endpoint *ep,
		      const hs_motor_params *mp, const char *ecu_log, hs_ecu_process **ecu,
		      char *why, size_t why_len);

#endif
