/* Step-response figures: rise, settling, overshoot, steady-state error. */
#include <math.h>

#include "hilsim/metrics.h"

hs_status hs_step_metrics_compute(const double *t, const double *y, size_t n, double t_step,
				  double t_end, double from, double to, double band,
				  hs_step_metrics *m)
{
	size_t i0 = 0, i1;
	while (i0 < n && t[i0] < t_step)
		i0++;
	i1 = i0;
	while (i1 < n && t[i1] < t_end)
		i1++;
	double delta = to - from;
	if (i1 - i0 < 2 || delta == 0.0)
		return hs_fail(NULL, HS_ERR_INVALID, "window");
	m->t_step_s = t_step;
	m->from = from;
	m->to = to;

	/* u: the response normalised so the step goes 0 -> 1, either direction */
	double peak = -INFINITY, u_prev = 0.0, sum = 0.0;
	double rise10 = NAN, rise90 = NAN;
	size_t last_out = (size_t)-1, n_tail = 0;
	double t_tail = t_step + 0.8 * (t_end - t_step);
	for (size_t i = i0; i < i1; i++) {
		double u = (y[i] - from) / delta;
		if (isnan(rise10) && u >= 0.1)
			rise10 = i == i0
				     ? t[i]
				     : t[i - 1] + (0.1 - u_prev) / (u - u_prev) * (t[i] - t[i - 1]);
		if (isnan(rise90) && u >= 0.9)
			rise90 = i == i0
				     ? t[i]
				     : t[i - 1] + (0.9 - u_prev) / (u - u_prev) * (t[i] - t[i - 1]);
		if (u > peak)
			peak = u;
		if (fabs(y[i] - to) > band * fabs(delta))
			last_out = i;
		if (t[i] >= t_tail) {
			sum += y[i] - to;
			n_tail++;
		}
		u_prev = u;
	}
	m->rise_time_s = rise90 - rise10;
	if (last_out == (size_t)-1)
		m->settling_time_s = 0.0;
	else if (last_out + 1 >= i1)
		m->settling_time_s = NAN;
	else
		m->settling_time_s = t[last_out + 1] - t_step;
	m->overshoot_pct = peak > 1.0 ? (peak - 1.0) * 100.0 : 0.0;
	m->sse = n_tail ? sum / (double)n_tail : NAN;
	m->sse_pct = m->sse / fabs(to != 0.0 ? to : delta) * 100.0;
	return HS_OK;
}
