/* The reference ECU in process: the control law of hilsim/ctl.h, the
 * setpoint profile and hilsim-ecu's lockstep sequence, as an ECU of the
 * plugin ABI (hilsim/ecu_plugin.h) that runs through hs_inproc_ecu_from(),
 * the same mechanism as a loaded plugin. A scenario with [ecu] kind =
 * builtin runs plant and ECU in one loop, no sockets, and gives the same
 * bytes as hilsim-ecu over lockstep UDP: command 0 is duty 0, command
 * j >= 1 is the law's answer at t = (j-1) dt to the reply to command j-1
 * (none if that reply was dropped), numbered from 1 as hilsim-ecu numbers
 * them after its HELLO; the last period's duty is 0.
 */
#ifndef HILSIM_REFECU_H
#define HILSIM_REFECU_H

#include <stdio.h>

#include "hilsim/ctl.h"
#include "hilsim/ecu_plugin.h"
#include "hilsim/hil.h"
#include "hilsim/profile.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_refecu_cfg {
	hs_ctl_cfg ctl;
	const hs_profile *setpoint; /* rpm over ECU time; borrowed, outlives the ECU */
	double duration_s;          /* as hilsim-ecu --duration */
	FILE *log;                  /* hilsim-ecu's --log rows, or NULL; borrowed */
} hs_refecu_cfg;

typedef struct hs_refecu hs_refecu; /* opaque */

/* Init time. e is the state of hs_refecu_plugin(): hand both to
 * hs_inproc_ecu_from(), which borrows e (it must outlive that). */
HS_API hs_status hs_refecu_new(const hs_refecu_cfg *cfg, hs_refecu **out, hs_err *err);
HS_API void hs_refecu_free(hs_refecu *e);
/* The setpoint from now on, in rpm, in place of the profile (NaN: the
 * profile again). Any thread: one atomic store, taken at the next step. */
HS_API void hs_refecu_set_setpoint(hs_refecu *e, double rpm);
/* The setpoint in force at ECU time t_s, in rpm. Any thread. */
HS_API double hs_refecu_setpoint(hs_refecu *e, double t_s);
/* The reference ECU's step, as an ECU plugin table (static storage). */
HS_API const hs_ecu_plugin *hs_refecu_plugin(void);

#ifdef __cplusplus
}
#endif
#endif
