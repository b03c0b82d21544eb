/* The reference control law's host side: defaults, flags, init with an
 * error text (see hilsim/ctl.h; the law itself is src/ctl/hs_ctl_law.c). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/ctl.h"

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

static hs_status init_fail(const char *why, const hs_ctl_cfg *cfg, hs_err *err)
{
	return hs_fail(err, HS_ERR_INVALID,
		       "ctl: %s (axes %u, period %g s, cpr %u, %u-bit counter)", why, cfg->axes,
		       cfg->period_s, cfg->cpr, cfg->counter_bits);
}

hs_status hs_ctl_init(hs_ctl *c, const hs_ctl_cfg *cfg, hs_err *err)
{
	const char *why = hs_ctl_reset(c, cfg);
	return why ? init_fail(why, cfg, err) : HS_OK;
}

void hs_ctlf_cfg_from(hs_ctlf_cfg *out, const hs_ctl_cfg *in)
{
	*out = (hs_ctlf_cfg){.kp = (float)in->kp,
			     .ki = (float)in->ki,
			     .kd = (float)in->kd,
			     .lpf_hz = (float)in->lpf_hz,
			     .period_s = (float)in->period_s,
			     .stall_ms = (float)in->stall_ms,
			     .current_limit_A = (float)in->current_limit_A,
			     .cpr = in->cpr,
			     .counter_bits = in->counter_bits,
			     .axes = in->axes,
			     .bipolar = in->bipolar};
}

hs_status hs_ctlf_init(hs_ctlf *c, const hs_ctl_cfg *cfg, hs_err *err)
{
	hs_ctlf_cfg f;
	hs_ctlf_cfg_from(&f, cfg);
	const char *why = hs_ctlf_reset(c, &f);
	return why ? init_fail(why, cfg, err) : HS_OK;
}
