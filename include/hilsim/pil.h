/* Processor-in-the-loop: ECU firmware for an STM32F405 (firmware/) in
 * QEMU's netduinoplus2, its link UART (USART1) on a host pty that hilsim
 * opens as a serial link, its console UART (USART2) in a file, and the
 * run's parameters (hilsim/ecu_params.h) loaded into its RAM before it
 * boots. docs/pil.md says why these options.
 *
 * The PIL part, libhilsim-pil: hs_pil_register() makes it the emulated
 * target "pil" (hilsim/target.h) that scenarios name as [ecu] kind = pil.
 *
 * Init and tear-down only (fork, files, waiting): not for the RT path.
 */
#ifndef HILSIM_PIL_H
#define HILSIM_PIL_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/ecu_params.h"
#include "hilsim/endpoint.h"
#include "hilsim/status.h"
#include "hilsim/target.h"

#ifdef __cplusplus
extern "C" {
#endif

/* QEMU's STM32 USART takes one byte per round trip through its main loop:
 * about 12 kB/s measured here (docs/pil.md), a quarter of what a reply
 * every 1 ms needs. PIL therefore runs time-scaled by default: every 1 ms
 * period lasts this many ms of wall time, on both sides. */
#define HS_PIL_DEFAULT_TIME_SCALE HS_TARGET_DEFAULT_TIME_SCALE

/* The emulated target "pil" into the core's table (hilsim/target.h). Again
 * is a no-op. */
HS_API hs_status hs_pil_register(void);

/* Lockstep (params.pace = HS_ECU_PACE_LOCKSTEP, the default of hilsim pil
 * and of scenarios in mode = lockstep): QEMU counts instructions, each
 * 2^HS_PIL_ICOUNT_SHIFT ns of virtual time, and jumps over idle time
 * (-icount shift=N,sleep=off); the firmware steps once per reply and its
 * time is the step count, so the same run gives the same trace on a quiet
 * and on a loaded host, and its SysTick counts of each step are
 * deterministic: its execution-time profile. */
#define HS_PIL_ICOUNT_SHIFT   3
#define HS_PIL_ICOUNT_SHIFT_S "3"
#define HS_PIL_CLOCK_HZ       168e6 /* the STM32F405's core clock */

typedef struct hs_pil_cfg {
	const char *firmware;   /* the ELF */
	const char *dir;        /* folder for console.log, qemu.log, params.bin */
	hs_ecu_params params;   /* what the firmware runs (time_scale, pace included) */
	bool icount;            /* free pace: QEMU -icount shift=auto,sleep=on */
	int rt_priority;        /* > 0: QEMU at SCHED_FIFO this priority (below hilsim's
				   engine), so a busy host's other work cannot starve the
				   emulated UART; 0: SCHED_OTHER */
	double start_timeout_s; /* for QEMU to say where its pty is (default 5) */
} hs_pil_cfg;

typedef struct hs_pil hs_pil; /* opaque */

/* Writes the parameter block, starts QEMU and waits for its pty. Errors
 * name the firmware, and QEMU's own words when it would not start. */
HS_API hs_status hs_pil_start(const hs_pil_cfg *cfg, hs_pil **out, hs_err *err);
/* QEMU started with cfg, and the wire endpoint on its link UART's pty
 * (serial at HS_PIL_BAUD, set up by opts): the firmware is the
 * endpoint's peer, gone once QEMU exited or when no HELLO came within
 * 10 s of the first look (the message has the console's last lines).
 * Closing the endpoint stops QEMU; *pil (borrowed, for its console)
 * lives until then. Init time. */
#define HS_PIL_BAUD 921600u
HS_API hs_status hs_pil_endpoint_open(const hs_pil_cfg *cfg, const hs_endpoint_opts *opts,
				      hs_endpoint **out, hs_pil **pil, hs_err *err);
/* The host side of the firmware's link UART ("/dev/pts/N"). */
HS_API const char *hs_pil_pty(const hs_pil *p);
/* The firmware's console file. */
HS_API const char *hs_pil_console(const hs_pil *p);
/* False once QEMU has exited; *status then says how (exit code, or
 * 128 + signal). */
HS_API bool hs_pil_alive(hs_pil *p, int *status);
/* SIGTERM (QEMU shuts down cleanly on it), SIGKILL after 3 s; frees p.
 * Returns QEMU's exit status as hs_pil_alive gives it, -1 if it had to
 * be killed. NULL is a no-op. */
HS_API int hs_pil_stop(hs_pil *p);
/* Waits up to timeout_s for the firmware's last console line ("hilsim-fw:
 * end", after its summary and profile), or for QEMU to exit. True when
 * the line is there. */
HS_API bool hs_pil_wait_end(hs_pil *p, double timeout_s);
/* The console's (QEMU's own output's) last `lines` lines into buf ("" if
 * none). */
HS_API void hs_pil_console_tail(const hs_pil *p, int lines, char *buf, size_t cap);
HS_API void hs_pil_log_tail(const hs_pil *p, int lines, char *buf, size_t cap);
/* The firmware the build made for a program in folder exe_dir: beside it
 * (build/firmware/hilsim-fw.elf) or installed (../share/hilsim/). False if
 * neither is there. */
HS_API bool hs_pil_default_firmware(const char *exe_dir, char *path, size_t cap);

/* The firmware's own account, from its console's summary: into why (its
 * overruns, missed ticks, stale replies, round trip, step profile); true
 * when it slipped, which in QEMU is the host's lost time (overruns, missed
 * ticks, or stale replies over 1 % of its periods). False and "" until the
 * summary is there. */
HS_API bool hs_pil_console_slipped(const char *console, char *why, size_t cap);

/* A lockstep firmware's own account of its control step, from its
 * console: SysTick cycles of virtual time (n steps; mean, p99 to 16
 * cycles, max) and the painted stack's high-water mark. */
typedef struct hs_pil_profile {
	unsigned long n, mean, p99, max;
	unsigned long stack_used, stack_size; /* bytes */
} hs_pil_profile;

/* False until the firmware has printed it (at its end, lockstep only). */
HS_API bool hs_pil_profile_read(const char *console, hs_pil_profile *out);
/* SysTick cycles of virtual time as instructions (HS_PIL_ICOUNT_SHIFT). */
HS_API double hs_pil_cycles_to_insns(double cycles);
/* One line: the step's instructions, its time at the board's clock at one
 * instruction a cycle, its share of the period, the stack. */
HS_API void hs_pil_profile_text(const hs_pil_profile *p, char *buf, size_t cap);

/* Whether the firmware's replies need telemetry: only its current limit
 * reads the current, and on QEMU's slow UART every byte counts. args: the
 * controller flags (hs_ctl_parse_args). */
HS_API bool hs_pil_needs_telemetry(const char *args);

/* The parameter block for a setpoint profile (hs_profile's syntax, rpm, at
 * most 32 points), controller flags (hs_ctl_parse_args) and a duration. */
HS_API hs_status hs_pil_params(const char *setpoint, const char *ecu_args, double duration_s,
			       unsigned time_scale, hs_ecu_params *out, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
