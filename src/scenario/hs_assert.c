/* Assertions on a recorded trace. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hilsim/metrics.h"
#include "hilsim/scenario.h"

/* The setpoint step at t_step: the value just before and just after, and
 * where the step's window ends (the next setpoint change, or the end). */
static bool step_at(const hs_profile *sp, double t_step, double t_last, double *from, double *to,
		    double *t_end)
{
	for (size_t k = 1; k < sp->n; k++) {
		if (fabs(sp->t_s[k] - t_step) > 1e-6)
			continue;
		*from = sp->value[k - 1];
		*to = sp->value[k];
		*t_end = k + 1 < sp->n ? sp->t_s[k + 1] : t_last;
		return true;
	}
	return false;
}

static void step_metric(const hs_scenario *s, const hs_assertion *a, const double *t,
			const double *y, size_t n, const hs_profile *sp, double offset_s,
			hs_assert_result *r)
{
	double from, to, t_end;
	hs_step_metrics m;
	/* the profile is in the ECU's time, the trace in the plant's; the last
	 * step's window ends where the ECU stops */
	double t_last = n ? t[n - 1] - offset_s : 0;
	if (!step_at(sp, a->step_at_s, s->duration_s < t_last ? s->duration_s : t_last, &from, &to,
		     &t_end)) {
		r->pass = false;
		snprintf(r->detail, sizeof r->detail, "no setpoint step at %g s in the profile",
			 a->step_at_s);
		return;
	}
	double band = (a->kind == HS_A_SETTLING ? a->band_pct : 2.0) / 100.0;
	if (a->to_s < t_end)
		t_end = a->to_s; /* a window that ends before the next disturbance */
	if (hs_step_metrics_compute(t, y, n, a->step_at_s + offset_s, t_end + offset_s, from, to,
				    band, &m)) {
		r->pass = false;
		snprintf(r->detail, sizeof r->detail, "the trace holds no samples after %g s",
			 a->step_at_s);
		return;
	}
	const char *what = "";
	const char *unit = "ms";
	switch (a->kind) {
	case HS_A_RISE:
		r->measured = m.rise_time_s * 1e3;
		what = "rise time";
		break;
	case HS_A_SETTLING:
		r->measured = m.settling_time_s * 1e3;
		what = "settling time";
		break;
	case HS_A_OVERSHOOT:
		r->measured = m.overshoot_pct;
		what = "overshoot";
		unit = "%";
		break;
	default:
		r->measured = fabs(m.sse_pct);
		what = "steady-state error";
		unit = "%";
		break;
	}
	r->pass = !isnan(r->measured) && r->measured <= a->max;
	snprintf(r->detail, sizeof r->detail,
		 "%s of the %g -> %g rpm step at %g s: %.3g %s (limit %g %s)%s", what, from, to,
		 a->step_at_s, r->measured, unit, a->max, unit,
		 isnan(r->measured) ? ": never reached" : "");
}

static double signal_at(const char *sig, size_t i, const double *speed, const double *duty,
			const double *cur)
{
	return !strcmp(sig, "duty") ? duty[i] : !strcmp(sig, "current_A") ? cur[i] : speed[i];
}

void hs_assert_eval(const hs_scenario *s, const hs_assertion *a, const double *t,
		    const double *speed, const double *duty, const double *cur,
		    const double *winding_C, size_t n, const hs_profile *sp, double offset_s,
		    const hs_run_counts *c, hs_assert_result *r)
{
	memset(r, 0, sizeof *r);
	r->measured = NAN;
	switch (a->kind) {
	case HS_A_RISE:
	case HS_A_SETTLING:
	case HS_A_OVERSHOOT:
	case HS_A_SSE: step_metric(s, a, t, speed, n, sp, offset_s, r); return;
	case HS_A_MAX_WINDING:
		if (!winding_C) {
			r->pass = false;
			snprintf(r->detail, sizeof r->detail,
				 "the motor has no thermal model: no winding temperature to judge");
			return;
		}
		/* fall through */
	case HS_A_MAX_SPEED:
	case HS_A_MAX_CURRENT: {
		const double *y = a->kind == HS_A_MAX_SPEED     ? speed
				  : a->kind == HS_A_MAX_CURRENT ? cur
								: winding_C;
		double peak = -INFINITY, t_peak = 0;
		for (size_t i = 0; i < n; i++) {
			if (t[i] < a->from_s || t[i] > a->to_s)
				continue;
			double v = a->kind == HS_A_MAX_CURRENT ? fabs(y[i]) : y[i];
			if (v > peak) {
				peak = v;
				t_peak = t[i];
			}
		}
		r->measured = peak;
		r->pass = peak <= a->max;
		snprintf(r->detail, sizeof r->detail, "peak %s %.4g %s at t = %.4g s (limit %g)",
			 a->kind == HS_A_MAX_SPEED     ? "speed"
			 : a->kind == HS_A_MAX_CURRENT ? "|current|"
						       : "winding temperature",
			 peak,
			 a->kind == HS_A_MAX_SPEED     ? "rpm"
			 : a->kind == HS_A_MAX_CURRENT ? "A"
						       : "C",
			 t_peak, a->max);
		return;
	}
	case HS_A_OVERRUNS:
	case HS_A_TIMEOUTS: {
		double v = a->kind == HS_A_OVERRUNS ? (double)(c->overruns + c->missed)
						    : (double)c->timeouts;
		r->measured = v;
		r->pass = v <= a->max && v >= a->min;
		snprintf(r->detail, sizeof r->detail, "%s: %.0f (allowed %g..%g)",
			 a->kind == HS_A_OVERRUNS ? "deadline misses (overruns + skipped cycles)"
						  : "command timeouts",
			 v, a->min, a->max);
		return;
	}
	case HS_A_SAFE_STATE: {
		const hs_fault *f = &s->fault[a->fault];
		double t0 = f->at_s, t_limit = t0 + a->within_ms * 1e-3,
		       t1 = f->at_s + f->duration_s;
		double reached = NAN;
		for (size_t i = 0; i < n; i++) {
			if (t[i] < t0 - 1e-9 || t[i] >= t1 - 1e-9)
				continue;
			double v = signal_at(a->signal, i, speed, duty, cur);
			bool ok = a->below ? v < a->threshold : v > a->threshold;
			if (ok && isnan(reached))
				reached = t[i];
			if (!ok && !isnan(reached)) /* left the safe state again */
				reached = NAN;
		}
		r->measured = isnan(reached) ? NAN : (reached - t0) * 1e3;
		r->pass = !isnan(reached) && reached <= t_limit + 1e-9;
		if (isnan(reached))
			snprintf(r->detail, sizeof r->detail,
				 "after fault %s at %g s, %s never stayed %s %g while it lasted",
				 f->name, t0, a->signal, a->below ? "below" : "above",
				 a->threshold);
		else
			snprintf(
			    r->detail, sizeof r->detail,
			    "after fault %s at %g s, %s stayed %s %g from %.4g ms on (limit %g ms)",
			    f->name, t0, a->signal, a->below ? "below" : "above", a->threshold,
			    r->measured, a->within_ms);
		return;
	}
	default: snprintf(r->detail, sizeof r->detail, "unknown assertion");
	}
}
