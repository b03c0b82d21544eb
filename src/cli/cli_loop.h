/* What hilsim demo and hilsim pil share: child processes, the run's JSON,
 * and the step-response table judged against the demo's bounds. */
#ifndef HS_CLI_LOOP_H
#define HS_CLI_LOOP_H

#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#include "hilsim/metrics.h"

/* What every setpoint step of the demo must meet. The PI zero cancels the
 * mechanical pole, so the loop is first order with a 150 rad/s crossover
 * (tau 6.7 ms): 10-90 % rise in 15 ms, 2 % settling in 26 ms, plus two
 * periods of link delay and the speed filter; no overshoot to speak of. */
#define HS_BOUND_RISE_MS       20.0
#define HS_BOUND_SETTLE_MS     50.0
#define HS_BOUND_OVERSHOOT_PCT 5.0
#define HS_BOUND_SSE_PCT       1.0

/* A UDP port free on 127.0.0.1 just now (0 if none). */
unsigned hs_cli_free_udp_port(void);
/* Starts argv[0] (a path) with argv; -1 if fork fails. */
pid_t hs_cli_spawn(char *const argv[]);
/* Waits up to timeout_s; then SIGTERM. Exit code, 128 + signal, or -1 on
 * the timeout. */
int hs_cli_wait(pid_t pid, double timeout_s);
/* A number from a JSON file of ours ("key": value); NaN if absent. */
double hs_cli_json_file_num(const char *path, const char *key);

typedef struct hs_cli_step {
	double from_rpm, to_rpm;
	hs_step_metrics m;
	bool ok; /* within the bounds above */
} hs_cli_step;

/* The setpoint steps of a run, judged on the plant's true speed in the
 * trace (columns t_s, omega_rad_s of axis 0); the setpoint's ECU times
 * map to plant time + offset_s, the last step ends at ECU time end_s.
 * Returns how many steps were judged (up to max), -1 on a read error
 * (printed, naming the file). */
int hs_cli_steps(const char *trace, const char *setpoint, double offset_s, double end_s,
		 hs_cli_step *out, int max);

/* The PIL firmware numbers command k as k + 1 by its own period dt: the
 * median of t_s - (cmd_seq - 1) dt over the trace maps its time onto the
 * plant's; *end_s gets its last command's time. False if the trace has no
 * command (message printed). */
bool hs_cli_seq_offset(const char *trace, double dt_s, double *offset_s, double *end_s);

#endif
