/* The motor FMU's model (see hs_fmu_model.h). Nothing here knows an FMI
 * version: the adapters turn their calls into these. */
#include "hs_fmu_model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../config/hs_motor_keys.h"
#include "../hs_fmu_vars.h"
#include "hilsim/encoder.h"
#include "hilsim/plant.h"
#include "hilsim/solver.h"

#define MAX_AXES 16

/* Everything the FMU state holds besides the plant bank. */
typedef struct values {
	hs_fmu_mode mode;
	int32_t solver;
	hs_motor_params motor; /* Vbat_V: the supply input */
	double t0;
	double duty[MAX_AXES], load[MAX_AXES], rscale[MAX_AXES], fscale[MAX_AXES];
	bool locked[MAX_AXES], enc_stuck[MAX_AXES], open[MAX_AXES];
	int64_t stuck_raw[MAX_AXES]; /* the count when encoder_stuck went on */
	/* what the plant has been given */
	double a_rscale[MAX_AXES], a_fscale[MAX_AXES], a_vbat;
	bool a_open[MAX_AXES], a_locked[MAX_AXES];
} values;

struct hs_fmu_model {
	hs_fmu_log_fn log;
	void *env;
	unsigned n_axes;
	double dt_s;
	values v, start;
	hs_plant *plant;
	double last_h, last_steps; /* the last accepted communication step */
};

static void logf_(const hs_fmu_model *m, bool error, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void logf_(const hs_fmu_model *m, bool error, const char *fmt, ...)
{
	char msg[512];
	va_list ap;
	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	if (m->log)
		m->log(m->env, error, msg);
}

static const char *mode_name(hs_fmu_mode mode)
{
	switch (mode) {
	case HS_FMU_INSTANTIATED: return "instantiated";
	case HS_FMU_INIT: return "initialization mode";
	case HS_FMU_STEP: return "step mode";
	case HS_FMU_TERMINATED: return "terminated";
	}
	return "?";
}

static const char *type_name(hs_fv_type t)
{
	switch (t) {
	case HS_FV_FLOAT64: return "Float64";
	case HS_FV_INT32: return "Int32";
	case HS_FV_INT64: return "Int64";
	case HS_FV_BOOLEAN: return "Boolean";
	}
	return "?";
}

/* Looks vr up and checks that it is of type family `want` (Int32 and Int64
 * are one family: both travel as int64). */
static int lookup(const hs_fmu_model *m, uint32_t vr, hs_fv_type want, const char *op,
		  hs_fmu_var *out)
{
	if (!hs_fmu_var_info(m->n_axes, vr, out)) {
		logf_(m, true, "%s: no variable has value reference %u", op, vr);
		return -1;
	}
	bool is_int = out->type == HS_FV_INT32 || out->type == HS_FV_INT64;
	bool ok = want == HS_FV_INT64 ? is_int : out->type == want;
	if (!ok) {
		hs_fmu_var_at(m->n_axes, vr, out); /* its name, for the message */
		logf_(m, true, "%s: %s (vr %u) is %s", op, out->name, vr, type_name(out->type));
		return -1;
	}
	return 0;
}

/* Gives the plant what the values say: supply, lock, fault coefficients. */
static int apply(hs_fmu_model *m)
{
	values *v = &m->v;
	if (v->motor.Vbat_V != v->a_vbat) {
		for (unsigned a = 0; a < m->n_axes; a++)
			hs_plant_set_vbat(m->plant, a, v->motor.Vbat_V);
		v->a_vbat = v->motor.Vbat_V;
	}
	for (unsigned a = 0; a < m->n_axes; a++) {
		if (v->locked[a] != v->a_locked[a]) {
			hs_plant_set_locked(m->plant, a, v->locked[a]);
			v->a_locked[a] = v->locked[a];
		}
		if (v->rscale[a] == v->a_rscale[a] && v->fscale[a] == v->a_fscale[a] &&
		    v->open[a] == v->a_open[a])
			continue;
		/* the scenario faults' arithmetic (hs_faults.c): R times the
		 * scale, friction times its scale, an open winding a megohm */
		hs_motor_params mp = v->motor;
		mp.R_ohm *= v->rscale[a];
		if (v->open[a])
			mp.R_ohm *= 1e6;
		mp.tau_coulomb_Nm *= v->fscale[a];
		mp.tau_static_Nm *= v->fscale[a];
		mp.b_Nm_s_per_rad *= v->fscale[a];
		hs_discrete d;
		hs_err e;
		if (hs_discretize(&mp, (hs_solver)v->solver, m->dt_s, false, &d, &e)) {
			logf_(m, true, "axis%u faults: %s", a + 1, e.msg);
			return -1;
		}
		hs_plant_set_coeffs(m->plant, a, &d, &mp);
		v->a_rscale[a] = v->rscale[a];
		v->a_fscale[a] = v->fscale[a];
		v->a_open[a] = v->open[a];
	}
	return 0;
}

/* The bank from the parameters, at rest (entering and leaving
 * initialization mode, and a parameter set during it). */
static int configure(hs_fmu_model *m)
{
	values *v = &m->v;
	hs_err e;
	for (unsigned a = 0; a < m->n_axes; a++) {
		if (hs_plant_configure(m->plant, a, &v->motor, (hs_solver)v->solver, m->dt_s, false,
				       &e)) {
			logf_(m, true, "parameters: %s", e.msg);
			return -1;
		}
		v->a_rscale[a] = v->a_fscale[a] = 1.0;
		v->a_open[a] = v->a_locked[a] = false;
	}
	v->a_vbat = v->motor.Vbat_V;
	return apply(m);
}

/* The variable's name for a message (lookup leaves it empty). */
static const char *name_of(const hs_fmu_model *m, const hs_fmu_var *var, hs_fmu_var *tmp)
{
	hs_fmu_var_at(m->n_axes, var->vr, tmp);
	return tmp->name;
}

static int settable(const hs_fmu_model *m, const hs_fmu_var *var)
{
	hs_fmu_mode mode = m->v.mode;
	const char *why = NULL;
	switch (var->causality) {
	case HS_FV_INDEPENDENT: why = "the independent variable"; break;
	case HS_FV_OUTPUT: why = "an output"; break;
	case HS_FV_STRUCTURAL:
		if (mode != HS_FMU_INSTANTIATED)
			why = "a structural parameter, settable only before initialization";
		break;
	case HS_FV_PARAMETER:
		if (mode != HS_FMU_INSTANTIATED && mode != HS_FMU_INIT)
			why = "a fixed parameter, settable only until initialization ends";
		break;
	case HS_FV_INPUT:
		if (mode == HS_FMU_TERMINATED)
			why = "an input of a terminated instance";
		break;
	}
	if (!why)
		return 0;
	hs_fmu_var t;
	logf_(m, true, "set %s in %s: it is %s", name_of(m, var, &t), mode_name(mode), why);
	return -1;
}

static int set_number(hs_fmu_model *m, const hs_fmu_var *var, double x)
{
	values *v = &m->v;
	unsigned a = var->axis;
	hs_err e;
	switch (var->what) {
	case HS_FV_SOLVER:
		if (!(x == HS_SOLVER_ZOH || x == HS_SOLVER_BACKWARD_EULER ||
		      x == HS_SOLVER_EULER)) {
			logf_(m, true,
			      "solver = %g: must be 0 (zoh), 1 (backward-euler) or 2 (euler)", x);
			return -1;
		}
		v->solver = (int32_t)x;
		return 0;
	case HS_FV_KEY:
		if (hs_motor_key_set(&v->motor, var->key, x, &e)) {
			logf_(m, true, "%s", e.msg);
			return -1;
		}
		if (v->mode == HS_FMU_INIT && strcmp(hs_motor_keys[var->key].key, "Vbat_V") != 0)
			return configure(m);
		return v->mode >= HS_FMU_INIT ? apply(m) : 0;
	case HS_FV_DUTY: v->duty[a] = x; return 0;
	case HS_FV_LOAD: v->load[a] = x; return 0;
	case HS_FV_F_RSCALE:
	case HS_FV_F_FSCALE:
		if (!(isfinite(x) && x > 0.0)) {
			hs_fmu_var t;
			logf_(m, true, "%s = %g: must be a finite number > 0", name_of(m, var, &t),
			      x);
			return -1;
		}
		*(var->what == HS_FV_F_RSCALE ? &v->rscale[a] : &v->fscale[a]) = x;
		return v->mode >= HS_FMU_INIT ? apply(m) : 0;
	default: break;
	}
	hs_fmu_var t;
	logf_(m, true, "set %s: not a number variable", name_of(m, var, &t));
	return -1;
}

static int set_flag(hs_fmu_model *m, const hs_fmu_var *var, bool x)
{
	values *v = &m->v;
	unsigned a = var->axis;
	switch (var->what) {
	case HS_FV_F_LOCKED: v->locked[a] = x; break;
	case HS_FV_F_OPEN: v->open[a] = x; break;
	case HS_FV_F_ENC_STUCK:
		if (x && !v->enc_stuck[a])
			v->stuck_raw[a] =
			    v->mode >= HS_FMU_INIT ? hs_plant_count_raw(m->plant, a) : 0;
		v->enc_stuck[a] = x;
		return 0;
	default: {
		hs_fmu_var t;
		logf_(m, true, "set %s: not a Boolean input", name_of(m, var, &t));
		return -1;
	}
	}
	return v->mode >= HS_FMU_INIT ? apply(m) : 0;
}

int hs_fmu_model_set_f64(hs_fmu_model *m, const uint32_t *vr, size_t n, const double *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_FLOAT64, "set", &var) || settable(m, &var) ||
		    set_number(m, &var, x[k]))
			return -1;
	}
	return 0;
}

int hs_fmu_model_set_int(hs_fmu_model *m, const uint32_t *vr, size_t n, const int64_t *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_INT64, "set", &var) || settable(m, &var) ||
		    set_number(m, &var, (double)x[k]))
			return -1;
	}
	return 0;
}

int hs_fmu_model_set_bool(hs_fmu_model *m, const uint32_t *vr, size_t n, const bool *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_BOOLEAN, "set", &var) || settable(m, &var) ||
		    set_flag(m, &var, x[k]))
			return -1;
	}
	return 0;
}

static int need_plant(const hs_fmu_model *m, const hs_fmu_var *var)
{
	if (m->v.mode != HS_FMU_INSTANTIATED)
		return 0;
	hs_fmu_var t;
	logf_(m, true, "get %s: outputs exist from initialization mode on", name_of(m, var, &t));
	return -1;
}

/* The count the encoder shows (held while encoder_stuck is on). */
static int64_t shown_raw(const hs_fmu_model *m, unsigned a)
{
	return m->v.enc_stuck[a] ? m->v.stuck_raw[a] : hs_plant_count_raw(m->plant, a);
}

int hs_fmu_model_get_f64(hs_fmu_model *m, const uint32_t *vr, size_t n, double *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_FLOAT64, "get", &var))
			return -1;
		unsigned a = var.axis;
		hs_axis_sample s;
		switch (var.what) {
		case HS_FV_TIME:
			x[k] = m->v.mode == HS_FMU_INSTANTIATED
				   ? m->v.t0
				   : m->v.t0 + (double)hs_plant_steps(m->plant) * m->dt_s;
			break;
		case HS_FV_KEY: x[k] = hs_motor_key_get(&m->v.motor, var.key); break;
		case HS_FV_DUTY: x[k] = m->v.duty[a]; break;
		case HS_FV_LOAD: x[k] = m->v.load[a]; break;
		case HS_FV_F_RSCALE: x[k] = m->v.rscale[a]; break;
		case HS_FV_F_FSCALE: x[k] = m->v.fscale[a]; break;
		default:
			if (need_plant(m, &var))
				return -1;
			hs_plant_preview(m->plant, a, m->v.duty[a], &s);
			x[k] = var.what == HS_FV_SPEED     ? s.omega_rad_s
			       : var.what == HS_FV_ANGLE   ? s.theta_rad
			       : var.what == HS_FV_CURRENT ? s.current_A
			       : var.what == HS_FV_TORQUE  ? s.torque_Nm
			       : var.what == HS_FV_WINDING
				   ? (isnan(s.winding_C) ? m->v.motor.T_ambient_C : s.winding_C)
				   : s.voltage_V;
		}
	}
	return 0;
}

int hs_fmu_model_get_int(hs_fmu_model *m, const uint32_t *vr, size_t n, int64_t *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_INT64, "get", &var))
			return -1;
		if (var.what == HS_FV_SOLVER)
			x[k] = m->v.solver;
		else if (var.what == HS_FV_KEY)
			x[k] = (int64_t)hs_motor_key_get(&m->v.motor, var.key);
		else if (need_plant(m, &var))
			return -1;
		else
			x[k] = hs_encoder_wrap(shown_raw(m, var.axis), m->v.motor.counter_bits);
	}
	return 0;
}

int hs_fmu_model_get_bool(hs_fmu_model *m, const uint32_t *vr, size_t n, bool *x)
{
	for (size_t k = 0; k < n; k++) {
		hs_fmu_var var;
		if (lookup(m, vr[k], HS_FV_BOOLEAN, "get", &var))
			return -1;
		unsigned a = var.axis;
		switch (var.what) {
		case HS_FV_F_LOCKED: x[k] = m->v.locked[a]; break;
		case HS_FV_F_ENC_STUCK: x[k] = m->v.enc_stuck[a]; break;
		case HS_FV_F_OPEN: x[k] = m->v.open[a]; break;
		default: {
			if (need_plant(m, &var))
				return -1;
			int64_t c = shown_raw(m, a);
			unsigned ab = hs_encoder_ab(c);
			x[k] = var.what == HS_FV_ENC_A   ? (ab & 1u) != 0
			       : var.what == HS_FV_ENC_B ? (ab & 2u) != 0
							 : hs_encoder_index(c, m->v.motor.cpr);
		}
		}
	}
	return 0;
}

int hs_fmu_model_enter_init(hs_fmu_model *m, double t0)
{
	if (m->v.mode != HS_FMU_INSTANTIATED) {
		logf_(m, true, "enter initialization mode: the instance is in %s",
		      mode_name(m->v.mode));
		return -1;
	}
	if (!isfinite(t0)) {
		logf_(m, true, "enter initialization mode: start time %g is not finite", t0);
		return -1;
	}
	m->v.t0 = t0;
	m->v.mode = HS_FMU_INIT;
	return configure(m);
}

int hs_fmu_model_exit_init(hs_fmu_model *m)
{
	if (m->v.mode != HS_FMU_INIT) {
		logf_(m, true, "exit initialization mode: the instance is in %s",
		      mode_name(m->v.mode));
		return -1;
	}
	if (configure(m))
		return -1;
	for (unsigned a = 0; a < m->n_axes; a++)
		if (m->v.enc_stuck[a])
			m->v.stuck_raw[a] = hs_plant_count_raw(m->plant, a);
	m->v.mode = HS_FMU_STEP;
	return 0;
}

int hs_fmu_model_do_step(hs_fmu_model *m, double t, double h)
{
	if (m->v.mode != HS_FMU_STEP) {
		logf_(m, true, "doStep: the instance is in %s", mode_name(m->v.mode));
		return -1;
	}
	double steps = h == m->last_h ? m->last_steps : nearbyint(h / m->dt_s);
	if (!(steps >= 1.0 && fabs(steps * m->dt_s - h) <= 1e-9 * h && steps < 1e15)) {
		logf_(m, true,
		      "doStep: the communication step %.17g s is not a whole multiple of the fixed "
		      "internal step %.17g s",
		      h, m->dt_s);
		return -1;
	}
	/* the instance's own time is t0 + n*dt; an importer that sums its
	 * steps drifts from it by rounding, so t only has to name the step */
	double now = m->v.t0 + (double)hs_plant_steps(m->plant) * m->dt_s;
	if (!(fabs(t - now) < 0.5 * m->dt_s)) {
		logf_(m, true, "doStep at t = %.17g s, but the instance is at t = %.17g s", t, now);
		return -1;
	}
	m->last_h = h;
	m->last_steps = steps;
	for (double k = 0; k < steps; k++)
		hs_plant_step(m->plant, m->v.duty, m->v.load, NULL);
	for (unsigned a = 0; a < m->n_axes; a++) {
		if (hs_plant_axis_flags(m->plant, a) & HS_AXIS_FAULT_NONFINITE) {
			logf_(m, true,
			      "doStep: axis%u's state went non-finite (forward Euler past its "
			      "limit?)",
			      a + 1);
			return -1;
		}
	}
	return 0;
}

int hs_fmu_model_terminate(hs_fmu_model *m)
{
	m->v.mode = HS_FMU_TERMINATED;
	return 0;
}

hs_fmu_mode hs_fmu_model_mode(const hs_fmu_model *m)
{
	return m->v.mode;
}

void hs_fmu_model_reset(hs_fmu_model *m)
{
	m->v = m->start;
}

/* ---- state ---- */

#define STATE_MAGIC 0x484d4631u /* "HMF1" */

struct hs_fmu_state {
	size_t size;
	unsigned char bytes[]; /* magic, axes, the values, the plant bank */
};

static size_t image_bytes(const hs_fmu_model *m)
{
	return 2 * sizeof(uint32_t) + sizeof m->v + hs_plant_state_bytes(m->plant);
}

/* The image's head: a model of this kind and axis count. */
static int image_check(const hs_fmu_model *m, const void *img, size_t size, const char *op)
{
	uint32_t head[2];
	if (size != image_bytes(m)) {
		logf_(m, true, "%s: an FMU state of %zu bytes; this instance's has %zu", op, size,
		      image_bytes(m));
		return -1;
	}
	memcpy(head, img, sizeof head);
	if (head[0] != STATE_MAGIC || head[1] != m->n_axes) {
		logf_(m, true, "%s: not a state of this model with %u axes", op, m->n_axes);
		return -1;
	}
	return 0;
}

static hs_fmu_state *state_new(const hs_fmu_model *m, size_t n)
{
	hs_fmu_state *x = malloc(sizeof *x + n);
	if (!x)
		logf_(m, true, "FMU state: out of memory");
	else
		x->size = n;
	return x;
}

hs_fmu_state *hs_fmu_state_get(hs_fmu_model *m, hs_fmu_state *reuse)
{
	size_t n = image_bytes(m);
	hs_fmu_state *x = reuse;
	if (!x || x->size != n) {
		free(x);
		if (!(x = state_new(m, n)))
			return NULL;
	}
	uint32_t head[2] = {STATE_MAGIC, m->n_axes};
	memcpy(x->bytes, head, sizeof head);
	memcpy(x->bytes + sizeof head, &m->v, sizeof m->v);
	hs_plant_save(m->plant, x->bytes + sizeof head + sizeof m->v);
	return x;
}

int hs_fmu_state_set(hs_fmu_model *m, const hs_fmu_state *s)
{
	if (!s) {
		logf_(m, true, "set FMU state: NULL");
		return -1;
	}
	if (image_check(m, s->bytes, s->size, "set FMU state"))
		return -1;
	const unsigned char *p = s->bytes + 2 * sizeof(uint32_t);
	memcpy(&m->v, p, sizeof m->v);
	hs_plant_restore(m->plant, p + sizeof m->v);
	return 0;
}

void hs_fmu_state_free(hs_fmu_state *s)
{
	free(s);
}

size_t hs_fmu_state_size(const hs_fmu_state *s)
{
	return s ? s->size : 0;
}

int hs_fmu_state_serialize(hs_fmu_model *m, const hs_fmu_state *s, void *out, size_t cap)
{
	if (!s || cap < s->size) {
		logf_(m, true, "serialize FMU state: %s", s ? "the buffer is too small" : "NULL");
		return -1;
	}
	memcpy(out, s->bytes, s->size);
	return 0;
}

hs_fmu_state *hs_fmu_state_deserialize(hs_fmu_model *m, const void *in, size_t size)
{
	if (image_check(m, in, size, "deserialize FMU state"))
		return NULL;
	hs_fmu_state *x = state_new(m, size);
	if (x)
		memcpy(x->bytes, in, size);
	return x;
}

/* ---- instantiation ---- */

static int read_start(hs_fmu_model *m, const char *path, const char *token)
{
	FILE *f = fopen(path, "r");
	if (!f) {
		logf_(m, true, "%s: cannot open (the FMU's resources are incomplete)", path);
		return -1;
	}
	char line[256], tok[160] = "";
	int n = 0, rc = 0;
	unsigned version = 0;
	while (!rc && fgets(line, sizeof line, f)) {
		n++;
		unsigned u;
		char num[80];
		if (sscanf(line, "hilsim-fmu %u", &version) == 1)
			continue;
		if (sscanf(line, "token %159s", tok) == 1)
			continue;
		if (sscanf(line, "axes %u", &u) == 1 && u >= 1 && u <= MAX_AXES) {
			m->n_axes = u;
			continue;
		}
		if (sscanf(line, "dt %79s", num) == 1) {
			m->dt_s = strtod(num, NULL);
			continue;
		}
		if (sscanf(line, "set %u %79s", &u, num) == 2) {
			hs_fmu_var var;
			double x = strtod(num, NULL);
			int64_t i = (int64_t)x;
			if (!hs_fmu_var_at(m->n_axes, u, &var))
				rc = -1;
			else if (var.type == HS_FV_FLOAT64)
				rc = set_number(m, &var, x);
			else
				rc = hs_fmu_model_set_int(m, &u, 1, &i);
			if (rc)
				logf_(m, true, "%s:%d: start value refused", path, n);
			continue;
		}
		logf_(m, true, "%s:%d: not a start line", path, n);
		rc = -1;
	}
	fclose(f);
	if (rc)
		return rc;
	if (version != 1 || !(m->dt_s > 0.0) || !m->n_axes) {
		logf_(m, true, "%s: not a hilsim-fmu 1 file with axes and dt", path);
		return -1;
	}
	if (token && strcmp(token, tok) != 0) {
		logf_(m, true, "instantiation token %s is not this FMU's (%s)", token, tok);
		return -1;
	}
	return 0;
}

hs_fmu_model *hs_fmu_model_new(const char *resource_dir, const char *token, hs_fmu_log_fn log,
			       void *env)
{
	hs_fmu_model *m = calloc(1, sizeof *m);
	if (!m) {
		if (log)
			log(env, true, "out of memory");
		return NULL;
	}
	m->log = log;
	m->env = env;
	m->n_axes = 1;
	hs_motor_params_defaults(&m->v.motor);
	for (unsigned a = 0; a < MAX_AXES; a++)
		m->v.rscale[a] = m->v.fscale[a] = 1.0;
	char path[4096];
	size_t len = strlen(resource_dir);
	snprintf(path, sizeof path, "%s%s%s", resource_dir,
		 len && resource_dir[len - 1] == '/' ? "" : "/", HS_FMU_START_FILE);
	hs_err e;
	if (read_start(m, path, token))
		goto fail;
	if (hs_motor_params_validate(&m->v.motor, &e)) {
		logf_(m, true, "%s: %s", path, e.msg);
		goto fail;
	}
	if (hs_plant_new(m->n_axes, &m->plant, &e)) {
		logf_(m, true, "%s", e.msg);
		goto fail;
	}
	m->start = m->v;
	return m;
fail:
	hs_fmu_model_free(m);
	return NULL;
}

void hs_fmu_model_free(hs_fmu_model *m)
{
	if (!m)
		return;
	hs_plant_free(m->plant);
	free(m);
}
