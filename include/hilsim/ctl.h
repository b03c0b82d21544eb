/* The reference ECU's control law, one source for every ECU that runs it:
 * hilsim-ecu over the wire, the in-process ECU of a scenario, and (later)
 * firmware on a target CPU. Per axis: speed from count differences over
 * the reply's sim-time delta through a first-order low-pass, a PID with
 * anti-windup (integrate unless saturated and pushing further out) and the
 * derivative on the measurement, the output clamped to the duty range,
 * stall detection (|duty| > 0.1 and no count change for stall_ms latches
 * a fault: duty 0), and a current limit that lowers the output limit in
 * proportion.
 *
 * Needs only <stdint.h>, <stdbool.h> and <math.h> (exp, fabs, fmin): it
 * builds for a microcontroller. Pure functions on caller-owned state; no
 * allocation, no I/O. One thread per hs_ctl.
 */
#ifndef HILSIM_CTL_H
#define HILSIM_CTL_H

#include <stdbool.h>
#include <stdint.h>

#include "hilsim/proto.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_ctl_cfg {
	double kp;              /* duty per rad/s */
	double ki;              /* duty per rad */
	double kd;              /* duty per rad/s^2 */
	double lpf_hz;          /* speed filter cut-off */
	double period_s;        /* the control period */
	double stall_ms;        /* 0: no stall detection */
	double current_limit_A; /* 0: no current limit */
	unsigned cpr;           /* counts per revolution (after x4) */
	unsigned counter_bits;  /* 16, 32 or 64: count differences wrap there */
	unsigned axes;          /* 1..16 */
	bool bipolar;           /* duty -1..1 (else 0..1) */
} hs_ctl_cfg;

typedef struct hs_ctl_axis {
	double integ, prev_meas; /* PID */
	bool pid_started;
	double lo, hi;      /* the output limits in force */
	double speed_f;     /* filtered speed estimate, rad/s */
	int64_t prev_count; /* count in the previous reply */
	bool stall_fault;
	double still_s;   /* how long the count has not moved */
	double current_A; /* telemetry current */
	int64_t still_count;
	double duty; /* the last output */
} hs_ctl_axis;

typedef struct hs_ctl {
	hs_ctl_cfg cfg;
	double alpha; /* filter coefficient per period */
	bool have_prev;
	uint64_t prev_sim_ns;
	hs_ctl_axis ax[HS_PROTO_MAX_AXES];
} hs_ctl;

/* The reference tuning for the re30-48v preset: a PI loop with its zero on
 * the mechanical pole (Ki/Kp = 1/tau_m) and a 150 rad/s crossover; 1 ms,
 * 2000 counts, 32-bit counter, one unipolar axis; no stall detection, no
 * current limit. */
HS_API void hs_ctl_cfg_defaults(hs_ctl_cfg *cfg);

/* One controller flag, as hilsim-ecu takes it: --kp, --ki, --kd (0..1e6),
 * --lpf-hz (0.1..1e6), --stall-ms (0..1e7), --current-limit (0..1e6),
 * --cpr (a whole number 4..4e9), --counter-bits (16, 32 or 64), --bipolar
 * (value NULL). HS_ERR_PARSE if flag is none of these, HS_ERR_INVALID for
 * a bad value; err names the flag and the value. Not RT (init time). */
HS_API hs_status hs_ctl_set_flag(hs_ctl_cfg *cfg, const char *flag, const char *value, hs_err *err);

/* The same flags from a space-separated string (a scenario's [ecu] args);
 * anything else is HS_ERR_INVALID naming the word. */
HS_API hs_status hs_ctl_parse_args(const char *args, hs_ctl_cfg *cfg, hs_err *err);

/* Checks cfg and makes c ready. HS_ERR_INVALID names the bad field. */
HS_API hs_status hs_ctl_init(hs_ctl *c, const hs_ctl_cfg *cfg, hs_err *err);

/* A fresh reply: the speed estimates, stall clocks and currents. */
HS_API void hs_ctl_take_reply(hs_ctl *c, const hs_reply *r);

/* One control period at ECU time t_s towards setpoint sp_rad_s (every
 * axis): writes duty[0..axes). last: the final period (duty 0). Returns a
 * bitmask of the axes whose stall fault latched in this period. */
HS_API uint32_t hs_ctl_compute(hs_ctl *c, double sp_rad_s, bool last, double *duty);

#ifdef __cplusplus
}
#endif
#endif
