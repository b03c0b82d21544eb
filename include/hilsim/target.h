/* An emulated target: ECU firmware that runs in an emulator beside hilsim
 * and talks to it over an endpoint. A scenario's [ecu] kind = NAME reaches
 * the target registered by that name, so the core links no emulator: the
 * PIL part (libhilsim-pil) registers "pil", QEMU running the STM32F405
 * firmware (hs_pil_register, hilsim/pil.h).
 *
 * Init and tear-down only: not for the RT path.
 */
#ifndef HILSIM_TARGET_H
#define HILSIM_TARGET_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/endpoint.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* An emulated target is slower than the wire it speaks (QEMU's UART: a
 * quarter of what a reply every 1 ms needs), so it runs time-scaled by
 * default: every period lasts this many periods of wall time. */
#define HS_TARGET_DEFAULT_TIME_SCALE 8u

/* What one run on a target is: the firmware and what it runs. */
typedef struct hs_target_run {
	const char *firmware; /* the image */
	const char *dir;      /* a folder for the emulator's files (console, log) */
	const char *setpoint; /* the speed profile, as [ecu] setpoint */
	const char *args;     /* the control law's flags (hs_ctl_parse_args) */
	double duration_s;    /* plant time */
	unsigned time_scale;  /* free-run: wall periods per plant period */
	bool lockstep;        /* each step waits for its reply, in virtual time */
	int rt_priority;      /* > 0: the emulator at SCHED_FIFO this priority */
} hs_target_run;

typedef struct hs_target_kind {
	const char *name; /* [ecu] kind = NAME */
	const char *what; /* "the PIL firmware in QEMU" */
	/* The firmware built beside a program in exe_dir, into path; false if
	 * there is none. */
	bool (*default_firmware)(const char *exe_dir, char *path, size_t cap);
	/* Whether the law's flags need the replies' telemetry. */
	bool (*needs_telemetry)(const char *args);
	/* run's parameters checked before anything starts; errors name the
	 * flag and the value. */
	hs_status (*check)(const hs_target_run *run, hs_err *err);
	/* The emulator started on run and its endpoint opened with eo: the
	 * firmware is the endpoint's peer, stopped when it closes. */
	hs_status (*open)(const hs_target_run *run, const hs_endpoint_opts *eo, hs_endpoint **out,
			  hs_err *err);
} hs_target_kind;

/* Adds a kind (its name once: again is a no-op). HS_ERR_INVALID when the
 * table is full. Init time, one thread. */
HS_API hs_status hs_target_register(const hs_target_kind *kind);
/* The kind registered by name; NULL, with err naming those there are and
 * the part that adds it, when there is none. */
HS_API const hs_target_kind *hs_target_find(const char *name, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
