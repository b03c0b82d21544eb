/* The reference control law (see hilsim/ctl.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/ctl.h"
#include "hilsim/units.h"

void hs_ctl_cfg_defaults(hs_ctl_cfg *cfg)
{
	*cfg = (hs_ctl_cfg){.kp = 4.9e-4,
			    .ki = 0.168,
			    .kd = 0.0,
			    .lpf_hz = 150.0,
			    .period_s = 1e-3,
			    .cpr = 2000,
			    .counter_bits = 32,
			    .axes = 1};
}

hs_status hs_ctl_set_flag(hs_ctl_cfg *cfg, const char *flag, const char *value, hs_err *err)
{
	if (strcmp(flag, "--bipolar") == 0) {
		cfg->bipolar = true;
		return HS_OK;
	}
	static const struct {
		const char *name;
		double lo, hi;
		bool whole;
	} flags[] = {{"--kp", 0, 1e6, false},       {"--ki", 0, 1e6, false},
		     {"--kd", 0, 1e6, false},       {"--lpf-hz", 0.1, 1e6, false},
		     {"--stall-ms", 0, 1e7, false}, {"--current-limit", 0, 1e6, false},
		     {"--cpr", 4, 4e9, true},       {"--counter-bits", 16, 64, true}};
	size_t k = 0;
	while (k < sizeof flags / sizeof flags[0] && strcmp(flag, flags[k].name))
		k++;
	if (k == sizeof flags / sizeof flags[0])
		return hs_fail(err, HS_ERR_PARSE,
			       "'%s' is not a controller flag (--kp, --ki, --kd, --lpf-hz, "
			       "--stall-ms, --current-limit, --cpr, --counter-bits, --bipolar)",
			       flag);
	char *end;
	double x = value ? strtod(value, &end) : 0.0;
	if (!value || end == value || *end || !isfinite(x) || x < flags[k].lo || x > flags[k].hi ||
	    (flags[k].whole && x != floor(x)) || (k == 7 && x != 16 && x != 32 && x != 64))
		return k == 7 ? hs_fail(err, HS_ERR_INVALID, "%s '%s': must be 16, 32 or 64", flag,
					value ? value : "")
			      : hs_fail(err, HS_ERR_INVALID, "%s '%s': must be %s in [%g, %g]",
					flag, value ? value : "",
					flags[k].whole ? "a whole number" : "a number", flags[k].lo,
					flags[k].hi);
	double *d[] = {&cfg->kp,     &cfg->ki,       &cfg->kd,
		       &cfg->lpf_hz, &cfg->stall_ms, &cfg->current_limit_A};
	if (k < 6)
		*d[k] = x;
	else if (k == 6)
		cfg->cpr = (unsigned)x;
	else
		cfg->counter_bits = (unsigned)x;
	return HS_OK;
}

hs_status hs_ctl_parse_args(const char *args, hs_ctl_cfg *cfg, hs_err *err)
{
	char buf[512];
	size_t n = strlen(args);
	if (n >= sizeof buf)
		return hs_fail(err, HS_ERR_INVALID, "ECU args: longer than %zu characters",
			       sizeof buf - 1);
	memcpy(buf, args, n + 1);
	for (char *save, *w = strtok_r(buf, " ", &save); w; w = strtok_r(NULL, " ", &save)) {
		const char *v = strcmp(w, "--bipolar") ? strtok_r(NULL, " ", &save) : NULL;
		hs_err e;
		if (hs_ctl_set_flag(cfg, w, v, &e))
			return hs_fail(err, HS_ERR_INVALID, "ECU args: %s", e.msg);
	}
	return HS_OK;
}

hs_status hs_ctl_init(hs_ctl *c, const hs_ctl_cfg *cfg, hs_err *err)
{
	if (cfg->axes < 1 || cfg->axes > HS_PROTO_MAX_AXES)
		return hs_fail(err, HS_ERR_INVALID, "ctl: axes = %u: must be 1..%u", cfg->axes,
			       HS_PROTO_MAX_AXES);
	if (!(cfg->period_s > 0) || cfg->cpr == 0)
		return hs_fail(err, HS_ERR_INVALID, "ctl: period %g s and cpr %u must be > 0",
			       cfg->period_s, cfg->cpr);
	memset(c, 0, sizeof *c);
	c->cfg = *cfg;
	c->alpha = 1.0 - exp(-HS_TWO_PI * cfg->lpf_hz * cfg->period_s);
	for (unsigned a = 0; a < cfg->axes; a++) {
		c->ax[a].lo = cfg->bipolar ? -1.0 : 0.0;
		c->ax[a].hi = 1.0;
	}
	return HS_OK;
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

void hs_ctl_take_reply(hs_ctl *c, const hs_reply *r)
{
	for (unsigned a = 0; a < c->cfg.axes && a < r->n_axes; a++) {
		hs_ctl_axis *x = &c->ax[a];
		if (c->have_prev && r->sim_time_ns > c->prev_sim_ns) {
			/* over the reply's own sim-time delta: robust to replies in pairs */
			double dt = (double)(r->sim_time_ns - c->prev_sim_ns) * 1e-9;
			double w = (double)count_delta(r->axis[a].count, x->prev_count,
						       c->cfg.counter_bits) *
				   HS_TWO_PI / ((double)c->cfg.cpr * dt);
			x->speed_f += c->alpha * (w - x->speed_f);
		}
		if (r->axis[a].count != x->still_count || !c->have_prev) {
			x->still_count = r->axis[a].count;
			x->still_s = 0.0;
		}
		if (r->reply_flags & HS_REPLY_TELEMETRY)
			x->current_A = r->axis[a].current_A;
		x->prev_count = r->axis[a].count;
	}
	c->prev_sim_ns = r->sim_time_ns;
	c->have_prev = true;
}

static double pid_update(hs_ctl_axis *x, const hs_ctl_cfg *cfg, double sp, double meas)
{
	double e = sp - meas;
	double d = x->pid_started ? -(meas - x->prev_meas) / cfg->period_s : 0.0; /* on the meas. */
	x->prev_meas = meas;
	x->pid_started = true;
	double u_raw = cfg->kp * e + x->integ + cfg->kd * d;
	double u = u_raw < x->lo ? x->lo : u_raw > x->hi ? x->hi : u_raw;
	/* integrate unless saturated with the error pushing further out */
	bool pushing_out = (u_raw > x->hi && e > 0) || (u_raw < x->lo && e < 0);
	if (!pushing_out)
		x->integ += cfg->ki * e * cfg->period_s;
	return u;
}

uint32_t hs_ctl_compute(hs_ctl *c, double sp_rad_s, bool last, double *duty)
{
	const hs_ctl_cfg *cfg = &c->cfg;
	uint32_t latched = 0;
	for (unsigned a = 0; a < cfg->axes; a++) {
		hs_ctl_axis *x = &c->ax[a];
		x->still_s += cfg->period_s;
		if (cfg->stall_ms > 0 && fabs(x->duty) > 0.1 && x->still_s * 1e3 >= cfg->stall_ms &&
		    !x->stall_fault) {
			x->stall_fault = true;
			latched |= 1u << a;
		}
		/* current limit: over it, lower the output limit in proportion, so
		 * the anti-windup holds the integrator; under it, let the limit
		 * recover by 1 % of the range a period */
		if (cfg->current_limit_A > 0) {
			double hi = fabs(x->current_A) > cfg->current_limit_A
					? fabs(x->duty) * cfg->current_limit_A / fabs(x->current_A)
					: fmin(1.0, x->hi + 0.01);
			x->hi = hi;
			x->lo = cfg->bipolar ? -hi : 0.0;
		}
		x->duty = last || x->stall_fault ? 0.0 : pid_update(x, cfg, sp_rad_s, x->speed_f);
		duty[a] = x->duty;
	}
	return latched;
}
