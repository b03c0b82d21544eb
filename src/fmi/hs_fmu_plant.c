/* An FMU behind the HIL cycle (see hilsim/fmu_plant.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../config/hs_ini.h"
#include "hilsim/config.h"
#include "hilsim/encoder.h"
#include "hilsim/fmu_plant.h"
#include "hilsim/units.h"

#define MAX_AXES 16

typedef struct axis_map {
	const hs_fmu_variable *duty, *load, *counts, *angle, *speed, *current, *torque, *voltage;
	uint32_t cpr;
	unsigned bits;
	hs_duty_mode mode;
} axis_map;

/* An output's values at one instant (NaN where not bound). */
typedef struct outputs {
	int64_t raw; /* the count before wrapping */
	double omega, theta, current, torque, voltage;
} outputs;

typedef struct param_set {
	const hs_fmu_variable *var;
	double value;
} param_set;

struct hs_fmu_plant {
	hs_fmu *fmu;
	unsigned n_axes;
	axis_map ax[MAX_AXES];
	double dt_s, vbat_V, max_fraction;
	uint64_t warmup_steps;
	param_set *params;
	size_t n_params;
	/* cycle state */
	uint64_t steps;
	outputs post[MAX_AXES];
	double applied_duty[MAX_AXES];
	hs_axis_counters ctr[MAX_AXES];
	bool failed;
	hs_err err;
};

/* ---- the map ---- */

static hs_status bind(hs_fmu_plant *p, hs_ini_table *t, const char *map, const char *sec,
		      const char *key, bool input, bool required, const hs_fmu_variable **out,
		      hs_err *err)
{
	hs_ini_kv *kv = hs_ini_table_find(t, sec, key);
	*out = NULL;
	if (!kv) {
		if (!required)
			return HS_OK;
		return hs_fail(
		    err, HS_ERR_PARSE, "%s:%d: [%s]: missing key %s (the FMU %s it binds)", map,
		    hs_ini_table_section_line(t, sec), sec, key, input ? "input" : "output");
	}
	const hs_fmu_variable *v = hs_fmu_find(p->fmu, kv->value);
	if (!v)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s] %s = %s: the FMU has no variable %s", map, kv->line,
			       sec, key, kv->value, kv->value);
	const char *want = input ? "input" : "output";
	if (strcmp(v->causality, want) != 0)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s] %s = %s: its causality is %s, not %s", map, kv->line,
			       sec, key, kv->value, v->causality, want);
	if (v->type == HS_FMU_OTHER)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s] %s = %s: type %s is not one hilsim "
			       "binds (Float64, Float32, Int32, Int64, UInt32, "
			       "Boolean)",
			       map, kv->line, sec, key, kv->value, v->type_name);
	*out = v;
	return HS_OK;
}

static hs_status number(hs_ini_table *t, const char *map, const char *sec, const char *key,
			double lo, double hi, double *out, hs_err *err)
{
	hs_ini_kv *kv = hs_ini_table_find(t, sec, key);
	if (!kv)
		return HS_OK;
	double v;
	if (hs_parse_double(kv->value, &v) || !(v >= lo && v <= hi))
		return hs_fail(err, HS_ERR_INVALID,
			       "%s:%d: [%s] %s = %s: must be a number in [%g, %g]", map, kv->line,
			       sec, key, kv->value, lo, hi);
	*out = v;
	return HS_OK;
}

static hs_status add_param(hs_fmu_plant *p, const char *name, const char *value, const char *where,
			   hs_err *err)
{
	const hs_fmu_variable *v = hs_fmu_find(p->fmu, name);
	if (!v)
		return hs_fail(err, HS_ERR_INVALID, "%s %s = %s: the FMU has no variable %s", where,
			       name, value, name);
	if (strcmp(v->causality, "parameter") != 0 && strcmp(v->causality, "structuralParameter"))
		return hs_fail(err, HS_ERR_INVALID,
			       "%s %s = %s: its causality is %s, not parameter", where, name, value,
			       v->causality);
	double x;
	if (strcmp(value, "true") == 0 || strcmp(value, "false") == 0)
		x = value[0] == 't';
	else if (hs_parse_double(value, &x))
		return hs_fail(err, HS_ERR_INVALID, "%s %s = '%s': not a number", where, name,
			       value);
	param_set *ps = realloc(p->params, (p->n_params + 1) * sizeof *ps);
	if (!ps)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	p->params = ps;
	p->params[p->n_params++] = (param_set){v, x};
	return HS_OK;
}

static hs_status read_map(hs_fmu_plant *p, const char *map, hs_err *err)
{
	hs_ini_table t = {0};
	hs_status st = hs_ini_parse_file(map, hs_ini_table_add, &t, err);
	double d;
	if (!st)
		st = number(&t, map, "fmu", "vbat_V", 0, 1e6, &p->vbat_V, err);
	if (!st)
		st = number(&t, map, "fmu", "max_step_fraction", 1e-3, 10, &p->max_fraction, err);
	d = (double)p->warmup_steps;
	if (!st && !(st = number(&t, map, "fmu", "warmup_steps", 0, 1e7, &d, err)))
		p->warmup_steps = (uint64_t)d;
	for (unsigned a = 0; !st && a < MAX_AXES; a++) {
		char sec[16];
		snprintf(sec, sizeof sec, "axis%u", a + 1);
		if (!hs_ini_table_section_line(&t, sec))
			break;
		axis_map *m = &p->ax[a];
		p->n_axes = a + 1;
		double cpr = 0, bits = 32;
		if ((st = bind(p, &t, map, sec, "duty", true, true, &m->duty, err)) ||
		    (st = bind(p, &t, map, sec, "load", true, false, &m->load, err)) ||
		    (st = bind(p, &t, map, sec, "counts", false, false, &m->counts, err)) ||
		    (st = bind(p, &t, map, sec, "angle", false, false, &m->angle, err)) ||
		    (st = bind(p, &t, map, sec, "speed", false, false, &m->speed, err)) ||
		    (st = bind(p, &t, map, sec, "current", false, false, &m->current, err)) ||
		    (st = bind(p, &t, map, sec, "torque", false, false, &m->torque, err)) ||
		    (st = bind(p, &t, map, sec, "voltage", false, false, &m->voltage, err)) ||
		    (st = number(&t, map, sec, "cpr", 4, UINT32_MAX, &cpr, err)) ||
		    (st = number(&t, map, sec, "counter_bits", 16, 64, &bits, err)))
			break;
		int line = hs_ini_table_section_line(&t, sec);
		if (!m->counts && !m->angle) {
			st = hs_fail(
			    err, HS_ERR_PARSE,
			    "%s:%d: [%s]: give counts (an integer output) or angle (an angle "
			    "output in rad)",
			    map, line, sec);
			break;
		}
		if (m->counts && m->counts->type != HS_FMU_INT32 &&
		    m->counts->type != HS_FMU_INT64 && m->counts->type != HS_FMU_UINT32) {
			st = hs_fail(err, HS_ERR_INVALID,
				     "%s:%d: [%s] counts = %s: a %s, not an integer", map, line,
				     sec, m->counts->name, m->counts->type_name);
			break;
		}
		if (!cpr || fmod(cpr, 4.0) != 0 || cpr != floor(cpr) ||
		    (bits != 16 && bits != 32 && bits != 64)) {
			st =
			    hs_fail(err, HS_ERR_INVALID,
				    "%s:%d: [%s]: cpr must be given, a positive multiple of 4, and "
				    "counter_bits 16, 32 or 64",
				    map, line, sec);
			break;
		}
		m->cpr = (uint32_t)cpr;
		m->bits = (unsigned)bits;
		m->mode = HS_DUTY_UNIPOLAR;
		hs_ini_kv *kv = hs_ini_table_find(&t, sec, "duty_mode");
		if (kv && hs_duty_mode_from_name(kv->value, &m->mode))
			st = hs_fail(err, HS_ERR_INVALID,
				     "%s:%d: [%s] duty_mode = %s: must be unipolar or bipolar", map,
				     kv->line, sec, kv->value);
	}
	if (!st && !p->n_axes)
		st = hs_fail(err, HS_ERR_PARSE,
			     "%s: no [axis1] section (the duty and counts of the "
			     "first axis)",
			     map);
	for (int k = 0; !st && k < t.n; k++) {
		hs_ini_kv *kv = &t.kv[k];
		if (strcmp(kv->section, "parameters") != 0 || !kv->key[0])
			continue;
		kv->used = true;
		char where[4200];
		snprintf(where, sizeof where, "%s:%d: [parameters]", map, kv->line);
		st = add_param(p, kv->key, kv->value, where, err);
	}
	for (int k = 0; !st && k < t.n; k++)
		if (!t.kv[k].used)
			st = hs_fail(err, HS_ERR_PARSE, "%s:%d: [%s] %s = %s: unknown key", map,
				     t.kv[k].line, t.kv[k].section, t.kv[k].key, t.kv[k].value);
	hs_ini_table_free(&t);
	return st;
}

/* ---- the FMU's life cycle ---- */

static hs_status start(hs_fmu_plant *p, hs_err *err)
{
	hs_status st = HS_OK;
	for (size_t k = 0; !st && k < p->n_params; k++)
		st = hs_fmu_set(p->fmu, p->params[k].var, p->params[k].value, err);
	if (!st)
		st = hs_fmu_enter_init(p->fmu, 0.0, err);
	if (!st)
		st = hs_fmu_exit_init(p->fmu, err);
	p->steps = 0;
	p->failed = false;
	memset(p->ctr, 0, sizeof p->ctr);
	return st;
}

static void fail(hs_fmu_plant *p, const hs_err *e)
{
	if (!p->failed)
		p->err = *e;
	p->failed = true;
}

/* Reads the bound outputs of axis a (on failure: latched, zeros). */
static void read_outputs(hs_fmu_plant *p, unsigned a, outputs *o)
{
	const axis_map *m = &p->ax[a];
	hs_err e;
	hs_status st = HS_OK;
	*o = (outputs){0, 0, 0, NAN, NAN, NAN};
	if (m->counts) {
		st = hs_fmu_get_i64(p->fmu, m->counts, &o->raw, &e);
	} else {
		st = hs_fmu_get(p->fmu, m->angle, &o->theta, &e);
		/* counts = floor(theta*cpr/2pi) with whole turns apart, as the bank */
		double turns = o->theta / HS_TWO_PI, rev = floor(turns);
		if (!st && isfinite(turns) && fabs(turns) < 9e15)
			o->raw = hs_encoder_count((int64_t)rev, turns - rev, m->cpr);
	}
	if (!st && m->angle && m->counts)
		st = hs_fmu_get(p->fmu, m->angle, &o->theta, &e);
	if (!st && m->speed)
		st = hs_fmu_get(p->fmu, m->speed, &o->omega, &e);
	if (!st && m->current)
		st = hs_fmu_get(p->fmu, m->current, &o->current, &e);
	if (!st && m->torque)
		st = hs_fmu_get(p->fmu, m->torque, &o->torque, &e);
	if (!st && m->voltage)
		st = hs_fmu_get(p->fmu, m->voltage, &o->voltage, &e);
	if (st)
		fail(p, &e);
}

/* The duty the mode allows, clamps counted (as the bank). */
static double clamp_duty(hs_fmu_plant *p, unsigned a, double d)
{
	hs_axis_counters *c = &p->ctr[a];
	if (!(fabs(d) <= 1e300)) {
		c->duty_nan++;
		return 0.0;
	}
	double lo = p->ax[a].mode == HS_DUTY_BIPOLAR ? -1.0 : 0.0;
	double dc = d < lo ? lo : d > 1.0 ? 1.0 : d;
	if (dc != d)
		c->duty_clamped++;
	return dc;
}

static void fp_step(void *ctx, const double *duty, const double *load, hs_axis_sample *pre)
{
	hs_fmu_plant *p = ctx;
	if (p->failed) {
		p->steps++;
		return;
	}
	hs_err e;
	for (unsigned a = 0; a < p->n_axes; a++) {
		const axis_map *m = &p->ax[a];
		double d = clamp_duty(p, a, duty[a]);
		p->applied_duty[a] = d;
		hs_status st = hs_fmu_set(p->fmu, m->duty, d, &e);
		if (!st && m->load)
			st = hs_fmu_set(p->fmu, m->load, load ? load[a] : 0.0, &e);
		if (st) {
			fail(p, &e);
			return;
		}
	}
	if (pre) {
		for (unsigned a = 0; a < p->n_axes; a++) {
			outputs o;
			read_outputs(p, a, &o);
			hs_axis_sample *s = &pre[a];
			double v = p->ax[a].voltage ? o.voltage : p->applied_duty[a] * p->vbat_V;
			*s = (hs_axis_sample){.duty = p->ax[a].voltage && p->vbat_V > 0
							  ? v / p->vbat_V
							  : p->applied_duty[a],
					      .voltage_V = v,
					      .current_A = o.current,
					      .torque_Nm = o.torque,
					      .omega_rad_s = o.omega,
					      .theta_rad = o.theta,
					      .count = hs_encoder_wrap(o.raw, p->ax[a].bits),
					      .winding_C = NAN,
					      .current_sampled_A = NAN};
		}
	}
	double t = (double)p->steps * p->dt_s; /* n*dt, never summed */
	if (hs_fmu_do_step(p->fmu, t, p->dt_s, &e)) {
		fail(p, &e);
		return;
	}
	p->steps++;
	for (unsigned a = 0; a < p->n_axes; a++)
		read_outputs(p, a, &p->post[a]);
}

static void fp_sensor(const void *ctx, size_t a, hs_axis_sensor *out)
{
	const hs_fmu_plant *p = ctx;
	const outputs *o = &p->post[a];
	const axis_map *m = &p->ax[a];
	*out =
	    (hs_axis_sensor){.count = hs_encoder_wrap(o->raw, m->bits),
			     .ab = hs_encoder_ab(o->raw),
			     .index = hs_encoder_index(o->raw, m->cpr),
			     .omega_rad_s = o->omega,
			     .current_A = o->current,
			     .voltage_V = m->voltage ? o->voltage : p->applied_duty[a] * p->vbat_V,
			     .flags = p->failed ? HS_AXIS_FAULT_NONFINITE : 0u};
}

static void fp_counters(const void *ctx, size_t a, hs_axis_counters *out)
{
	const hs_fmu_plant *p = ctx;
	*out = p->ctr[a];
}

static uint64_t fp_steps(const void *ctx)
{
	return ((const hs_fmu_plant *)ctx)->steps;
}

static void fp_reset(void *ctx)
{
	hs_fmu_plant *p = ctx;
	hs_err e;
	if (hs_fmu_reset(p->fmu, &e) || start(p, &e))
		fail(p, &e);
	else
		for (unsigned a = 0; a < p->n_axes; a++)
			read_outputs(p, a, &p->post[a]);
}

static bool fp_failed(const void *ctx)
{
	return ((const hs_fmu_plant *)ctx)->failed;
}

hs_plant_model hs_fmu_plant_model(hs_fmu_plant *p)
{
	return (hs_plant_model){.step = fp_step,
				.sensor = fp_sensor,
				.counters = fp_counters,
				.steps = fp_steps,
				.reset = fp_reset,
				.failed = fp_failed,
				.ctx = p};
}

const char *hs_fmu_plant_error(const hs_fmu_plant *p)
{
	return p->failed ? p->err.msg : NULL;
}

hs_status hs_fmu_plant_new(const char *fmu_path, const char *map_path, const char *const *sets,
			   size_t n_sets, double dt_s, hs_fmu_plant **out, hs_err *err)
{
	return hs_fmu_plant_new_opts(fmu_path, map_path, sets, n_sets, dt_s, NULL, out, err);
}

hs_status hs_fmu_plant_new_opts(const char *fmu_path, const char *map_path, const char *const *sets,
				size_t n_sets, double dt_s, const hs_fmu_opts *lim,
				hs_fmu_plant **out, hs_err *err)
{
	*out = NULL;
	if (!(dt_s > 0.0))
		return hs_fail(err, HS_ERR_INVALID, "dt %g s: must be > 0", dt_s);
	hs_fmu_plant *p = calloc(1, sizeof *p);
	if (!p)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	p->dt_s = dt_s;
	p->max_fraction = 0.5;
	p->warmup_steps = 200;
	p->vbat_V = NAN;
	hs_status st = hs_fmu_open_opts(fmu_path, lim, &p->fmu, err);
	if (!st)
		st = read_map(p, map_path, err);
	for (size_t k = 0; !st && k < n_sets; k++) {
		char name[256];
		const char *eq = strchr(sets[k], '=');
		if (!eq || eq == sets[k] || (size_t)(eq - sets[k]) >= sizeof name) {
			st = hs_fail(err, HS_ERR_INVALID, "--set %s: must be NAME=VALUE", sets[k]);
			break;
		}
		memcpy(name, sets[k], (size_t)(eq - sets[k]));
		name[eq - sets[k]] = '\0';
		st = add_param(p, name, eq + 1, "--set", err);
	}
	double fixed = st ? 0 : hs_fmu_fixed_step_s(p->fmu);
	if (!st && fixed > 0) {
		double n = nearbyint(dt_s / fixed);
		if (!(n >= 1 && fabs(n * fixed - dt_s) <= 1e-9 * dt_s))
			st = hs_fail(err, HS_ERR_INVALID,
				     "FMU %s: the period %.17g s is not a whole multiple of its "
				     "fixedInternalStepSize %.17g s",
				     fmu_path, dt_s, fixed);
	}
	if (!st)
		st = start(p, err);
	if (st) {
		hs_fmu_plant_free(p);
		return st;
	}
	for (unsigned a = 0; a < p->n_axes; a++)
		read_outputs(p, a, &p->post[a]);
	if (p->failed) {
		*err = p->err;
		hs_fmu_plant_free(p);
		return HS_ERR_INVALID;
	}
	*out = p;
	return HS_OK;
}

void hs_fmu_plant_free(hs_fmu_plant *p)
{
	if (!p)
		return;
	hs_fmu_close(p->fmu);
	free(p->params);
	free(p);
}

unsigned hs_fmu_plant_axes(const hs_fmu_plant *p)
{
	return p->n_axes;
}

hs_fmu *hs_fmu_plant_fmu(hs_fmu_plant *p)
{
	return p->fmu;
}

void hs_fmu_plant_info_motor(const hs_fmu_plant *p, hs_motor_params *out)
{
	hs_err e;
	hs_motor_load("re30-48v", out, &e);
	out->cpr = p->ax[0].cpr;
	out->counter_bits = p->ax[0].bits;
	out->duty_mode = p->ax[0].mode;
	if (p->vbat_V > 0)
		out->Vbat_V = p->vbat_V;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

hs_status hs_fmu_plant_warmup(hs_fmu_plant *p, hs_fmu_timing *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	out->limit_fraction = p->max_fraction;
	uint64_t n = p->warmup_steps;
	if (!n)
		return HS_OK;
	double *us = malloc(n * sizeof *us);
	if (!us)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	double zero[MAX_AXES] = {0};
	for (uint64_t k = 0; k < n && !p->failed; k++) {
		struct timespec a, b;
		clock_gettime(CLOCK_MONOTONIC, &a);
		fp_step(p, zero, zero, NULL);
		clock_gettime(CLOCK_MONOTONIC, &b);
		us[k] =
		    (double)(b.tv_sec - a.tv_sec) * 1e6 + (double)(b.tv_nsec - a.tv_nsec) * 1e-3;
	}
	hs_status st = HS_OK;
	if (p->failed) {
		*err = p->err;
		st = HS_ERR_INVALID;
	} else {
		qsort(us, n, sizeof *us, cmp_double);
		out->steps = n;
		out->p50_us = us[n / 2];
		out->p99_us = us[(size_t)((double)(n - 1) * 0.99)];
		out->max_us = us[n - 1];
		fp_reset(p);
		if (p->failed) {
			*err = p->err;
			st = HS_ERR_INVALID;
		}
	}
	free(us);
	return st;
}
