/* The reference control law (see hilsim/ctl.h), in one arithmetic:
 * double by default, single-precision float with HS_CTL_FLOAT defined
 * (hs_ctl_law_f.c). Freestanding: <math.h> and nothing else of the C
 * library, no allocation, no I/O. The firmware builds it with
 * -Wdouble-promotion -Werror, so a double cannot sneak into the float law.
 */
#include <math.h>

#include "hilsim/ctl.h"
#include "hilsim/units.h"

#ifdef HS_CTL_FLOAT
typedef float real;
typedef hs_ctlf ctl_t;
typedef hs_ctlf_cfg cfg_t;
typedef hs_ctlf_axis axis_t;
#define FN(name)  hs_ctlf_##name
#define R(x)      x##f
#define EXP       expf
#define FABS      fabsf
#define FMIN      fminf
#define REACHED_S 1e-6f
#else
typedef double real;
typedef hs_ctl ctl_t;
typedef hs_ctl_cfg cfg_t;
typedef hs_ctl_axis axis_t;
#define FN(name)  hs_ctl_##name
#define R(x)      x
#define EXP       exp
#define FABS      fabs
#define FMIN      fmin
#define REACHED_S 1e-9
#endif

#define TWO_PI ((real)HS_TWO_PI) /* rounded once, at compile time */

const char *FN(reset)(ctl_t *c, const cfg_t *cfg)
{
	if (cfg->axes < 1 || cfg->axes > HS_PROTO_MAX_AXES)
		return "axes must be 1..16";
	if (!(cfg->period_s > 0) || cfg->cpr == 0)
		return "the period and cpr must be > 0";
	if (cfg->counter_bits != 16 && cfg->counter_bits != 32 && cfg->counter_bits != 64)
		return "counter_bits must be 16, 32 or 64";
	*c = (ctl_t){.cfg = *cfg};
	c->alpha = R(1.0) - EXP(-TWO_PI * cfg->lpf_hz * cfg->period_s);
	for (unsigned a = 0; a < cfg->axes; a++) {
		c->ax[a].lo = cfg->bipolar ? R(-1.0) : R(0.0);
		c->ax[a].hi = R(1.0);
	}
	return NULL;
}

/* Count difference as the counter register shows it: wrap-aware. */
static int64_t count_delta(int64_t now, int64_t before, unsigned bits)
{
	uint64_t d = (uint64_t)now - (uint64_t)before;
	if (bits == 16)
		return (int16_t)(uint16_t)d;
	if (bits == 32)
		return (int32_t)(uint32_t)d;
	return (int64_t)d;
}

void FN(take_reply)(ctl_t *c, const hs_reply *r)
{
	for (unsigned a = 0; a < c->cfg.axes && a < r->n_axes; a++) {
		axis_t *x = &c->ax[a];
		if (c->have_prev && r->sim_time_ns > c->prev_sim_ns) {
			/* over the reply's own sim-time delta: robust to replies in pairs */
			real dt = (real)(r->sim_time_ns - c->prev_sim_ns) * R(1e-9);
			real w = (real)count_delta(r->axis[a].count, x->prev_count,
						   c->cfg.counter_bits) *
				 TWO_PI / ((real)c->cfg.cpr * dt);
			x->speed_f += c->alpha * (w - x->speed_f);
		}
		if (r->axis[a].count != x->still_count || !c->have_prev) {
			x->still_count = r->axis[a].count;
			x->still_s = R(0.0);
		}
		if (r->reply_flags & HS_REPLY_TELEMETRY)
			x->current_A = (real)r->axis[a].current_A;
		x->prev_count = r->axis[a].count;
	}
	c->prev_sim_ns = r->sim_time_ns;
	c->have_prev = true;
}

static real pid_update(axis_t *x, const cfg_t *cfg, real sp, real meas)
{
	real e = sp - meas;
	real d = x->pid_started ? -(meas - x->prev_meas) / cfg->period_s : R(0.0); /* on meas. */
	x->prev_meas = meas;
	x->pid_started = true;
	real u_raw = cfg->kp * e + x->integ + cfg->kd * d;
	real u = u_raw < x->lo ? x->lo : u_raw > x->hi ? x->hi : u_raw;
	/* integrate unless saturated with the error pushing further out */
	bool pushing_out = (u_raw > x->hi && e > 0) || (u_raw < x->lo && e < 0);
	if (!pushing_out)
		x->integ += cfg->ki * e * cfg->period_s;
	return u;
}

uint32_t FN(compute)(ctl_t *c, real sp_rad_s, bool last, real *duty)
{
	const cfg_t *cfg = &c->cfg;
	uint32_t latched = 0;
	for (unsigned a = 0; a < cfg->axes; a++) {
		axis_t *x = &c->ax[a];
		/* the stall clock runs only while a duty is demanded: a motor at
		 * rest with duty 0 has not stalled, and its first move must not be
		 * judged against the time it stood (a link that answers a few
		 * periods late showed this; PIL) */
		x->still_s = FABS(x->duty) > R(0.1) ? x->still_s + cfg->period_s : R(0.0);
		if (cfg->stall_ms > 0 && FABS(x->duty) > R(0.1) &&
		    x->still_s * R(1e3) >= cfg->stall_ms && !x->stall_fault) {
			x->stall_fault = true;
			latched |= 1u << a;
		}
		/* current limit: over it, lower the output limit in proportion, so
		 * the anti-windup holds the integrator; under it, let the limit
		 * recover by 1 % of the range a period */
		if (cfg->current_limit_A > 0) {
			real hi = FABS(x->current_A) > cfg->current_limit_A
				      ? FABS(x->duty) * cfg->current_limit_A / FABS(x->current_A)
				      : FMIN(R(1.0), x->hi + R(0.01));
			x->hi = hi;
			x->lo = cfg->bipolar ? -hi : R(0.0);
		}
		x->duty =
		    last || x->stall_fault ? R(0.0) : pid_update(x, cfg, sp_rad_s, x->speed_f);
		duty[a] = x->duty;
	}
	return latched;
}

real FN(setpoint_at)(const real *t_s, const real *value, const bool *ramp, size_t n, real before,
		     size_t *cursor, real t)
{
	size_t c = *cursor;
	while (c < n && t_s[c] <= t + REACHED_S)
		c++;
	*cursor = c;
	if (c == 0)
		return before;
	if (c < n && ramp && ramp[c]) { /* on the way to point c */
		real f = (t - t_s[c - 1]) / (t_s[c] - t_s[c - 1]);
		return value[c - 1] + f * (value[c] - value[c - 1]);
	}
	return value[c - 1];
}
