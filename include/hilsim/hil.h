/* A HIL session: the plant bank, the ECU link, the command watchdog and the
 * trace, put together for the two ways of running them.
 *
 *   free-run (HIL)   the engine paces it: hs_hil_engine_ops() gives the
 *                    step/publish/safe-state callbacks. Each cycle takes
 *                    the newest command, holds it over the period, steps the
 *                    plant (late steps included, so sim time stays on the
 *                    wall clock) and replies every cycle or on each command.
 *   lockstep (SIL)   hs_hil_lockstep(): each valid command advances the
 *                    plant exactly one step and gets exactly one reply; the
 *                    reply's timestamp is sim time, so the same commands
 *                    give the same bytes.
 *
 * Watchdog: once the first command has arrived, a gap of watchdog_periods
 * cycles with no valid command applies the policy (hold the last duty or
 * zero it) and sets HS_ST_TIMEOUT in every reply until commands resume;
 * each such gap counts one timeout.
 *
 * Trace rows (one per axis per step) go through an SPSC ring to whoever
 * calls hs_hil_trace_drain(); the cycle never writes files.
 */
#ifndef HILSIM_HIL_H
#define HILSIM_HIL_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "hilsim/engine.h"
#include "hilsim/link.h"
#include "hilsim/motor.h"
#include "hilsim/plant.h"
#include "hilsim/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Hooks a scenario plugs in to inject faults and events. All are called
 * on the real-time thread (or the lockstep loop) and must be RT-safe.
 * Any may be NULL. */
typedef struct hs_hil_hooks {
	/* Before plant step `step` at sim time t_s: may change the duty and
	 * the load per axis, and act on the plant (battery, lock, parameter
	 * sets). Returns the bitmask of faults active now (for the trace). */
	uint32_t (*before_step)(void *user, uint64_t step, double t_s, double *duty, double *load_Nm,
				hs_plant *plant);
	/* On the reply about to go out: may change what the sensors show. */
	void (*sensor)(void *user, uint64_t step, hs_reply *r);
	/* Sends (or drops, delays, repeats, corrupts) an encoded reply frame;
	 * return false if nothing was sent now. */
	bool (*send)(void *user, hs_link *link, const uint8_t *frame, size_t len);
	void *user;
} hs_hil_hooks;

typedef struct hs_hil_cfg {
	hs_motor_params motor;       /* every axis runs this motor */
	unsigned n_axes;             /* 1..16 */
	hs_solver solver;
	double dt_s;                 /* the step; the engine's period in free-run */
	bool force;                  /* allow an unstable solver/dt */
	double load_Nm;              /* constant load torque at the output shaft */
	uint32_t watchdog_periods;   /* 0 = off */
	bool watchdog_zero;          /* policy on timeout: zero duty (true) or hold (false) */
	bool reply_on_command;       /* free-run: reply only to new commands (default: every cycle) */
	bool telemetry;              /* replies carry omega, current, voltage */
	uint64_t trace_every;        /* trace every N-th step (0 = no trace) */
	size_t trace_capacity;       /* trace ring records (power of two) */
	hs_hil_hooks hooks;          /* fault injection; zeroed = none */
	FILE *record;                /* hilsim run --record: every valid command, as it arrives */
} hs_hil_cfg;

void hs_hil_cfg_defaults(hs_hil_cfg *c);

/* One trace row. */
typedef struct hs_trace_row {
	double t_s;
	uint32_t cmd_seq; /* sequence number of the command in force */
	uint8_t axis;
	uint8_t status;   /* HS_ST_* of the reply for this step */
	uint32_t faults;  /* bitmask of the scenario faults active in this step */
	hs_axis_sample s;
} hs_trace_row;

#define HS_TRACE_HEADER \
	"t_s,axis,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts,cmd_seq,status,faults"

typedef struct hs_hil_counts {
	uint64_t steps;
	uint64_t timeouts;      /* watchdog gaps */
	bool timeout_active;
	uint64_t trace_dropped; /* rows lost to a full trace ring */
	uint64_t record_dropped; /* recorded commands lost to a full ring */
	bool safe_state;
} hs_hil_counts;

typedef struct hs_hil hs_hil; /* opaque */

/* Takes ownership of link (NULL for a replay, which needs none). Init time. */
hs_status hs_hil_new(const hs_hil_cfg *cfg, hs_link *link, hs_hil **out, hs_err *err);
void hs_hil_free(hs_hil *h);

/* Callbacks for hs_engine_new (user = h). */
hs_engine_ops hs_hil_engine_ops(hs_hil *h);

/* Lockstep: serves commands until *stop becomes true, max_steps steps are
 * done (0 = no limit), or idle_exit_ms passes with no command after the
 * first one (0 = wait forever). Trace rows go to trace (may be NULL) as it
 * runs. Not real-time: it blocks in poll(). */
hs_status hs_hil_lockstep(hs_hil *h, volatile int *stop, uint64_t max_steps, int idle_exit_ms,
			  FILE *trace);

/* Replay: one free-run cycle with the command it took (NULL: none), as
 * the engine's cycle would run it, without a link. */
void hs_hil_replay_cycle(hs_hil *h, uint64_t cycle, const hs_command *taken);

/* Writes waiting trace rows as CSV to f (header first time if asked). */
size_t hs_hil_trace_drain(hs_hil *h, FILE *f);

/* --record: writes waiting command records to cfg.record (draining
 * thread), and at the end the closing line "end,STEPS,LOST". */
size_t hs_hil_record_drain(hs_hil *h);
void hs_hil_record_finish(hs_hil *h);

void hs_hil_counts_get(const hs_hil *h, hs_hil_counts *out);
hs_link *hs_hil_link(hs_hil *h);
const hs_plant *hs_hil_plant(const hs_hil *h);

/* One trace row as CSV (no newline handling beyond the row). */
void hs_trace_write_row(FILE *f, const hs_trace_row *r);

#ifdef __cplusplus
}
#endif
#endif
