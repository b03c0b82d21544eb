/* A bench in one process: the HIL session, its ECU and live controls, for
 * a program that drives a test step by step (the Python package's
 * hilsim.Session, a test harness in C).
 *
 *   caller ──▶ setpoint / duty / load / vbat / inject / clear
 *                 │ (atomics and a lock-free ring, any one thread)
 *   ECU (reference law or the caller's duty) ──▶ HIL cycle ──▶ plant ──▶ reply ──▶ ECU
 *                                                  └──▶ trace ring ──▶ rows in memory
 *
 * Lockstep: hs_session_run() makes N cycles on the calling thread, as
 * fast as the machine goes; one command, one plant step, one reply each,
 * the same sequence as hilsim-ecu over lockstep UDP.
 * Free-run: hs_session_start() puts the same cycle on the real-time
 * engine's thread at the period on the wall clock; the caller polls
 * (hs_session_poll) and switches things while it runs.
 */
#ifndef HILSIM_SESSION_H
#define HILSIM_SESSION_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/hil.h"
#include "hilsim/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hs_session_ecu {
	HS_SESSION_ECU_REFERENCE = 0, /* hilsim-ecu's control law, its setpoint set live */
	HS_SESSION_ECU_MANUAL = 1,    /* the caller's duties (hs_session_set_duty) */
} hs_session_ecu;

typedef struct hs_session_cfg {
	hs_motor_params motor; /* every axis */
	unsigned n_axes;       /* 1..16 */
	double period_s;       /* the plant step and the command period */
	hs_solver solver;
	uint64_t seed;        /* the random faults' generator */
	hs_session_ecu ecu;   /* who commands */
	const char *ecu_args; /* reference: hilsim-ecu flags ("--kp 5e-4"), NULL: none */
	bool realtime;        /* free-run on the engine's thread (hs_session_start) */
	int priority;         /* free-run: SCHED_FIFO priority, 0: SCHED_OTHER */
	const char *record;   /* NULL, or a file for the commands, as hilsim run --record
				 writes it (hilsim replay reads it); closed by hs_session_free */
} hs_session_cfg;

/* re30-48v-default, one axis, 1 ms, zoh, seed 1, reference ECU, lockstep. */
HS_API void hs_session_cfg_defaults(hs_session_cfg *c);

typedef struct hs_session hs_session; /* opaque */

HS_API hs_status hs_session_new(const hs_session_cfg *cfg, hs_session **out, hs_err *err);
/* Stops a free-run session first. */
HS_API void hs_session_free(hs_session *s);

/* Lockstep: n more cycles (commands, steps, replies) now. */
HS_API hs_status hs_session_run(hs_session *s, uint64_t n, hs_err *err);
/* Free-run: starts the engine; hs_session_stop ends it (and joins). */
HS_API hs_status hs_session_start(hs_session *s, hs_err *err);
HS_API void hs_session_stop(hs_session *s);
/* Free-run: moves the rows the cycle traced into memory; returns how many.
 * The one drainer: call it from one thread. Lockstep drains by itself. */
HS_API size_t hs_session_poll(hs_session *s);

/* Live controls, from one controlling thread; the cycle takes them at its
 * next step. Setpoint in rpm (reference ECU); duty per axis (manual ECU);
 * load torque at the output shaft per axis, in Nm; the supply, in V, on
 * every axis. The load, the supply and the faults below are hilsim/live.h's
 * controls: recorded as applied (cfg.record), so `hilsim replay` redoes
 * them; they queue (64 at most between two steps: more is refused). */
HS_API void hs_session_set_setpoint(hs_session *s, double rpm);
HS_API void hs_session_set_duty(hs_session *s, unsigned axis, double duty);
HS_API hs_status hs_session_set_load(hs_session *s, unsigned axis, double load_Nm, hs_err *err);
HS_API hs_status hs_session_set_vbat(hs_session *s, double vbat_V, hs_err *err);
/* A fault on, by kind name and "KEY=VALUE" pairs (hs_fault_parse), named
 * name; and off by name. Errors name the key and value. */
HS_API hs_status hs_session_inject(hs_session *s, const char *name, const char *type,
				   const char *const *pairs, int n, hs_err *err);
HS_API hs_status hs_session_clear(hs_session *s, const char *name, hs_err *err);

/* Every row traced so far (one per axis per step, in step order). The
 * pointer is valid until the next run or poll. */
HS_API const hs_trace_row *hs_session_rows(const hs_session *s, size_t *n);
/* Plant time now: steps x period. */
HS_API double hs_session_time_s(const hs_session *s);
/* The reference ECU's setpoint now, in rpm (0 for the manual ECU). */
HS_API double hs_session_setpoint(const hs_session *s);
HS_API void hs_session_counts(const hs_session *s, hs_hil_counts *out);
HS_API void hs_session_fault_stats(const hs_session *s, hs_fault_stats *out);
/* The fault slots (windows in plant time) for shading and judging. Read
 * them while a free-run session is stopped. */
HS_API int hs_session_fault_count(const hs_session *s);
HS_API const hs_fault *hs_session_fault(const hs_session *s, int k);

#ifdef __cplusplus
}
#endif
#endif
