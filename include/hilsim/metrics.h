/* Step-response figures of a recorded signal, as control engineers quote
 * them (the definitions of MATLAB's stepinfo): used by the demo's summary
 * and by scenario assertions. Pure functions; any thread. */
#ifndef HILSIM_METRICS_H
#define HILSIM_METRICS_H

#include <stddef.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_step_metrics {
	double t_step_s;        /* when the setpoint stepped */
	double from, to;        /* setpoint before and after */
	double rise_time_s;     /* 10 % to 90 % of the change, interpolated; NAN if not reached */
	double settling_time_s; /* from the step until y stays within band*|to - from| of to; NAN if
				   it never does */
	double overshoot_pct;   /* peak past `to`, in % of |to - from|; 0 if none */
	double sse;             /* mean of y - to over the last 20 % of the window */
	double sse_pct;         /* sse in % of |to| (of |to - from| when to = 0) */
} hs_step_metrics;

/* y sampled at t (n samples, t increasing); the window is [t_step, t_end).
 * band is a fraction (0.02 for a 2 % band). HS_ERR_INVALID if the window
 * holds fewer than 2 samples or from == to. */
HS_API hs_status hs_step_metrics_compute(const double *t, const double *y, size_t n, double t_step,
					 double t_end, double from, double to, double band,
					 hs_step_metrics *out);

#ifdef __cplusplus
}
#endif
#endif
