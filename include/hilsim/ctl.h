/* The reference ECU's control law, one source for every ECU that runs it:
 * hilsim-ecu over the wire, the in-process ECU of a scenario, and the PIL
 * firmware on a Cortex-M4 (firmware/). Per axis: speed from count
 * differences over the reply's sim-time delta through a first-order
 * low-pass, a PID with anti-windup (integrate unless saturated and pushing
 * further out) and the derivative on the measurement, the output clamped
 * to the duty range, stall detection (|duty| > 0.1 and no count change for
 * stall_ms while it is latches a fault: duty 0), a current limit that lowers the output
 * limit in proportion, and the setpoint profile (steps and ramps).
 *
 * The law is one freestanding C file (src/ctl/hs_ctl_law.c) built twice:
 * in double (hs_ctl_*, the host's default) and in single-precision float
 * (hs_ctlf_*, what the firmware runs; hilsim-ecu --float runs it on the
 * host too, so the two can be compared). Both need only <stdint.h>,
 * <stdbool.h>, <stddef.h> and <math.h>; pure functions on caller-owned
 * state, no allocation, no I/O, no error text to format. One thread per
 * controller.
 *
 * The flag parsing and hs_ctl_init below are host-only (src/ecu/hs_ctl.c).
 */
#ifndef HILSIM_CTL_H
#define HILSIM_CTL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/proto.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The law's types and functions for one arithmetic: P is the name prefix,
 * real the floating-point type. Declared below for double and float. */
#define HS_CTL_DECLARE(P, real)                                                                    \
	typedef struct P##_cfg {                                                                   \
		real kp;               /* duty per rad/s */                                        \
		real ki;               /* duty per rad */                                          \
		real kd;               /* duty per rad/s^2 */                                      \
		real lpf_hz;           /* speed filter cut-off */                                  \
		real period_s;         /* the control period */                                    \
		real stall_ms;         /* 0: no stall detection */                                 \
		real current_limit_A;  /* 0: no current limit */                                   \
		uint32_t cpr;          /* counts per revolution (after x4) */                      \
		unsigned counter_bits; /* 16, 32 or 64: count differences wrap there */            \
		unsigned axes;         /* 1..16 */                                                 \
		bool bipolar;          /* duty -1..1 (else 0..1) */                                \
	} P##_cfg;                                                                                 \
	typedef struct P##_axis {                                                                  \
		real integ, prev_meas; /* PID */                                                   \
		bool pid_started;                                                                  \
		real lo, hi;        /* the output limits in force */                               \
		real speed_f;       /* filtered speed estimate, rad/s */                           \
		int64_t prev_count; /* count in the previous reply */                              \
		bool stall_fault;                                                                  \
		real still_s;   /* how long the count has not moved */                             \
		real current_A; /* telemetry current */                                            \
		int64_t still_count;                                                               \
		real duty; /* the last output */                                                   \
	} P##_axis;                                                                                \
	typedef struct P {                                                                         \
		P##_cfg cfg;                                                                       \
		real alpha; /* filter coefficient per period */                                    \
		bool have_prev;                                                                    \
		uint64_t prev_sim_ns;                                                              \
		P##_axis ax[HS_PROTO_MAX_AXES];                                                    \
	} P;                                                                                       \
	/* Checks cfg and makes c ready: NULL, or what is wrong (static text). */                  \
	HS_API const char *P##_reset(P *c, const P##_cfg *cfg);                                    \
	/* A fresh reply: the speed estimates, stall clocks and currents. */                       \
	HS_API void P##_take_reply(P *c, const hs_reply *r);                                       \
	/* One control period towards setpoint sp_rad_s (every axis): writes                       \
	 * duty[0..axes). last: the final period (duty 0). Returns a bitmask                       \
	 * of the axes whose stall fault latched in this period. */                                \
	HS_API uint32_t P##_compute(P *c, real sp_rad_s, bool last, real *duty);                   \
	/* A profile of n points: value[k] from t_s[k] on, or with ramp[k] set                     \
	 * (ramp may be NULL) reached linearly from point k-1; `before` until                      \
	 * the first point, the last value after it. *cursor starts at 0 and                       \
	 * only moves forward (t must not decrease). A point counts as reached                     \
	 * within 1e-9 s (1e-6 s in float), so t = n*dt rounding does not                          \
	 * delay a switch by a period. */                                                          \
	HS_API real P##_setpoint_at(const real *t_s, const real *value, const bool *ramp,          \
				    size_t n, real before, size_t *cursor, real t)

HS_CTL_DECLARE(hs_ctl, double);
HS_CTL_DECLARE(hs_ctlf, float);

/* ---- host only (src/ecu/hs_ctl.c) ---- */

/* The reference tuning for the re30-48v preset: a PI loop with its zero on
 * the mechanical pole (Ki/Kp = 1/tau_m) and a 150 rad/s crossover; 1 ms,
 * 2000 counts, 32-bit counter, one unipolar axis; no stall detection, no
 * current limit. */
HS_API void hs_ctl_cfg_defaults(hs_ctl_cfg *cfg);

/* The same set-up in float, each value rounded to nearest. */
HS_API void hs_ctlf_cfg_from(hs_ctlf_cfg *out, const hs_ctl_cfg *in);

/* One controller flag, as hilsim-ecu takes it: --kp, --ki, --kd (0..1e6),
 * --lpf-hz (0.1..1e6), --stall-ms (0..1e7), --current-limit (0..1e6),
 * --cpr (a whole number 4..4e9), --counter-bits (16, 32 or 64), --bipolar
 * (value NULL). HS_ERR_PARSE if flag is none of these, HS_ERR_INVALID for
 * a bad value; err names the flag and the value. Not RT (init time). */
HS_API hs_status hs_ctl_set_flag(hs_ctl_cfg *cfg, const char *flag, const char *value, hs_err *err);

/* The same flags from a space-separated string (a scenario's [ecu] args);
 * anything else is HS_ERR_INVALID naming the word. */
HS_API hs_status hs_ctl_parse_args(const char *args, hs_ctl_cfg *cfg, hs_err *err);

/* hs_ctl_reset with the reason as an error: HS_ERR_INVALID names the bad
 * field. hs_ctlf_init does the same for the float law from a double cfg. */
HS_API hs_status hs_ctl_init(hs_ctl *c, const hs_ctl_cfg *cfg, hs_err *err);
HS_API hs_status hs_ctlf_init(hs_ctlf *c, const hs_ctl_cfg *cfg, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
