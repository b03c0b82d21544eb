/* Fault injection at run time: the hooks of a HIL session. Everything a
 * fault needs is computed before the loop (coefficient sets, the seeded
 * generator, the delay queue), so each hook is RT-safe. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../rt/hs_ring.h"
#include "../util/hs_rng.h"
#include "hilsim/scenario.h"
#include "hilsim/units.h"

#define QMAX       65
#define LIVE_QUEUE 64 /* live switches waiting for the cycle, at most */

/* A live switch, from the controlling thread to the cycle: fault slot
 * `slot` on (with its spec and the coefficient set computed beforehand)
 * or off. */
typedef struct live_msg {
	int slot;
	bool on;
	hs_fault f;
	hs_discrete set;
	hs_motor_params mset;
	char text[HS_HIL_CTL_TEXT]; /* the switch as a record's ctl text (hs_fault_ctl_text) */
} live_msg;

/* The controlling thread's side of live faults, outside struct hs_faults
 * so that RESET (a copy of the pristine state) leaves it alone. */
typedef struct live_ctl {
	hs_ring q;                 /* live_msg, controller -> cycle */
	char name[HS_SCN_MAX][48]; /* the slots' names ("": not a live slot) */
	int n_slots;               /* slots in use: the scenario's, then live ones */
	int first_live;            /* the scenario's fault count */
} live_ctl;

struct hs_faults {
	hs_fault f[HS_SCN_MAX];
	int n;
	hs_event e[HS_SCN_MAX];
	int ne;
	double dt;
	hs_solver solver;
	double time_scale; /* a compute delay is plant time: it lasts this much longer */
	unsigned axes;
	hs_motor_params mp[HS_PROTO_MAX_AXES];
	hs_discrete base[HS_PROTO_MAX_AXES],
	    set[HS_SCN_MAX];              /* coefficient sets of the parameter faults */
	hs_motor_params mset[HS_SCN_MAX]; /* and their parameters (friction lives here) */
	uint64_t rng;
	double gauss_spare;
	bool have_spare;

	bool active[HS_SCN_MAX];
	bool locked[HS_PROTO_MAX_AXES], param_swapped[HS_PROTO_MAX_AXES];
	double held_duty[HS_PROTO_MAX_AXES];
	int64_t stuck_count[HS_PROTO_MAX_AXES], shown_count[HS_PROTO_MAX_AXES];
	bool shown_valid;
	uint64_t glitch_step[HS_SCN_MAX];
	double omega[HS_PROTO_MAX_AXES], current[HS_PROTO_MAX_AXES];
	uint64_t step;

	uint8_t q[QMAX][HS_PROTO_MAX_FRAME]; /* reply_delay */
	size_t qlen[QMAX], qhead, qn;
	uint8_t held[HS_PROTO_MAX_FRAME]; /* reply_reorder */
	size_t held_len;

	hs_fault_stats st;
	live_ctl *live;    /* shared with the controlling thread; RESET keeps it */
	double supply;     /* the supply a step starts from: NAN, the motor's; else a live one */
	bool supply_new;   /* set since the last step: written once */
	bool vbat_written; /* the faults wrote the supply last step: restore it after */
	hs_faults_applied_fn applied; /* told of each live switch as it takes effect */
	void *applied_ctx;
	struct hs_faults *pristine; /* the state right after init, for RESET */
};

static uint64_t next_u64(hs_faults *x)
{
	return hs_rng_next(&x->rng);
}

static double uniform(hs_faults *x)
{
	return hs_rng_uniform(&x->rng);
}

static double gauss(hs_faults *x)
{
	if (x->have_spare) {
		x->have_spare = false;
		return x->gauss_spare;
	}
	double u = uniform(x), v = uniform(x);
	double r = sqrt(-2.0 * log(u > 0 ? u : 1e-300));
	x->gauss_spare = r * sin(HS_TWO_PI * v);
	x->have_spare = true;
	return r * cos(HS_TWO_PI * v);
}

/* The motor a parameter fault switches to (the open winding, the scaled
 * resistance or friction); false for a fault that is not one. */
static bool fault_motor(const hs_fault *f, hs_motor_params *m)
{
	switch (f->kind) {
	case HS_F_OPEN_CIRCUIT: m->R_ohm *= 1e6; return true; /* a megohm: no current */
	case HS_F_R_SCALE: m->R_ohm *= f->value; return true;
	case HS_F_COOLING_LOSS: /* the resistance to the ambient, the housing's capacity
				 * (tau_motor / Rth2) as it was */
		m->Rth_housing_ambient_K_per_W *= f->value;
		m->tau_motor_s *= f->value;
		return true;
	case HS_F_FRICTION_SCALE:
		m->tau_coulomb_Nm *= f->value;
		m->tau_static_Nm *= f->value;
		m->b_Nm_s_per_rad *= f->value;
		return true;
	default: return false;
	}
}

/* A fault that needs a thermal model on a motor without one (it would do
 * nothing): the scenario's and the live faults' check. */
static bool needs_thermal(const hs_fault *f, const hs_motor_params *m)
{
	return f->kind == HS_F_COOLING_LOSS && !hs_motor_has_thermal(m);
}

hs_status hs_faults_new(const hs_scenario *s, const hs_motor_params *mp, hs_solver solver,
			double dt_s, hs_faults **out, hs_err *err)
{
	hs_faults *x = calloc(1, sizeof *x);
	if (!x)
		return hs_fail(err, HS_ERR_NOMEM, "faults: out of memory");
	memcpy(x->f, s->fault, sizeof x->f);
	x->n = s->n_faults;
	memcpy(x->e, s->event, sizeof x->e);
	x->ne = s->n_events;
	x->dt = dt_s;
	x->solver = solver;
	x->time_scale = 1.0;
	x->axes = s->axes ? s->axes : 1;
	x->rng = s->seed;
	hs_status st = HS_OK;
	for (unsigned a = 0; !st && a < x->axes; a++) {
		x->mp[a] = mp[a];
		st = hs_discretize(&mp[a], solver, dt_s, false, &x->base[a], err);
	}
	for (int k = 0; !st && k < x->n; k++) {
		hs_motor_params m = mp[x->f[k].axis];
		if (needs_thermal(&x->f[k], &m)) {
			st =
			    hs_fail(err, HS_ERR_INVALID,
				    "%s:%d: [fault %s] type = cooling_loss: axis %u's motor has no "
				    "[thermal] model (docs/plant.md)",
				    s->path, x->f[k].line, x->f[k].name, x->f[k].axis);
			break;
		}
		if (!fault_motor(&x->f[k], &m))
			continue;
		x->mset[k] = m;
		st = hs_discretize(&m, solver, dt_s, false, &x->set[k], err);
	}
	if (!st && !(x->pristine = malloc(sizeof *x)))
		st = hs_fail(err, HS_ERR_NOMEM, "faults: out of memory");
	if (!st && !(x->live = calloc(1, sizeof *x->live)))
		st = hs_fail(err, HS_ERR_NOMEM, "faults: out of memory");
	if (!st)
		st = hs_ring_init(&x->live->q, LIVE_QUEUE, sizeof(live_msg), err);
	if (st) {
		if (x->live)
			hs_ring_deinit(&x->live->q);
		free(x->live);
		free(x->pristine);
		free(x);
		return st;
	}
	for (int k = 0; k < x->n; k++)
		snprintf(x->live->name[k], sizeof x->live->name[k], "%s", x->f[k].name);
	x->live->n_slots = x->live->first_live = x->n;
	x->supply = NAN;
	*x->pristine = *x;
	*out = x;
	return HS_OK;
}

void hs_faults_set_applied(hs_faults *f, hs_faults_applied_fn fn, void *ctx)
{
	f->applied = fn;
	f->applied_ctx = ctx;
	f->pristine->applied = fn; /* RESET keeps it */
	f->pristine->applied_ctx = ctx;
}

/* Fault names in a ctl text: letters, digits, '_', '-' and '.'. */
static bool ctl_name_ok(const char *name)
{
	if (!name[0])
		return false;
	for (const char *c = name; *c; c++)
		if (!((*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') ||
		      (*c >= '0' && *c <= '9') || *c == '_' || *c == '-' || *c == '.'))
			return false;
	return true;
}

int hs_fault_ctl_text(const hs_fault *f, bool on, char *buf, size_t n)
{
	if (!on)
		return snprintf(buf, n, "fault_off,%s", f->name);
	return snprintf(buf, n, "fault_on,%s,%s,%u,%a,%a", f->name, hs_fault_kind_name(f->kind),
			f->axis, f->p, f->value);
}

hs_status hs_fault_ctl_parse(const char *text, unsigned axes, hs_fault *out, bool *on, hs_err *err)
{
	char buf[HS_HIL_CTL_TEXT], *save = NULL;
	snprintf(buf, sizeof buf, "%s", text);
	memset(out, 0, sizeof *out);
	char *verb = strtok_r(buf, ",", &save), *name = strtok_r(NULL, ",", &save);
	*on = verb && !strcmp(verb, "fault_on");
	if (!verb || (!*on && strcmp(verb, "fault_off")) || !name || !ctl_name_ok(name) ||
	    strlen(name) >= sizeof out->name)
		return hs_fail(err, HS_ERR_PARSE,
			       "'%s': expected fault_on,NAME,... or fault_off,NAME", text);
	snprintf(out->name, sizeof out->name, "%s", name);
	out->duration_s = INFINITY;
	if (!*on)
		return strtok_r(NULL, ",", &save)
			   ? hs_fail(err, HS_ERR_PARSE, "'%s': fault_off takes a name only", text)
			   : HS_OK;
	char *type = strtok_r(NULL, ",", &save), *ax = strtok_r(NULL, ",", &save),
	     *p = strtok_r(NULL, ",", &save), *v = strtok_r(NULL, ",", &save), *end;
	int k = 0;
	while (type && k < HS_F_COUNT && strcmp(type, hs_fault_kind_name((hs_fault_kind)k)))
		k++;
	if (!type || k == HS_F_COUNT || !ax || !p || !v || strtok_r(NULL, ",", &save))
		return hs_fail(err, HS_ERR_PARSE,
			       "'%s': expected fault_on,NAME,KIND,AXIS,P,VALUE with a known KIND",
			       text);
	out->kind = (hs_fault_kind)k;
	unsigned long a = strtoul(ax, &end, 10);
	if (*end || end == ax || a >= axes)
		return hs_fail(err, HS_ERR_PARSE, "'%s': axis %s: the session has %u", text, ax,
			       axes);
	out->axis = (unsigned)a;
	out->p = strtod(p, &end);
	bool ok = !*end && out->p >= 0.0 && out->p <= 1.0;
	out->value = strtod(v, &end);
	if (!ok || *end || !isfinite(out->value))
		return hs_fail(err, HS_ERR_PARSE, "'%s': P must be 0..1 and VALUE finite", text);
	return HS_OK;
}

void hs_faults_set_supply(hs_faults *f, double vbat_V)
{
	f->supply = vbat_V;
	f->supply_new = true;
}

void hs_faults_set_time_scale(hs_faults *f, double scale)
{
	f->time_scale = scale;
}

void hs_faults_free(hs_faults *x)
{
	if (x) {
		hs_ring_deinit(&x->live->q);
		free(x->live);
		free(x->pristine);
	}
	free(x);
}

/* ---- live faults: the controlling thread ---- */

static int live_slot(const live_ctl *l, const char *name)
{
	for (int k = 0; k < l->n_slots; k++)
		if (!strcmp(l->name[k], name))
			return k;
	return -1;
}

hs_status hs_faults_inject(hs_faults *x, const hs_fault *spec, hs_err *err)
{
	live_ctl *l = x->live;
	if (spec->axis >= x->axes)
		return hs_fail(err, HS_ERR_INVALID, "inject %s: axis = %u: the session has %u",
			       spec->name, spec->axis, x->axes);
	int slot = live_slot(l, spec->name);
	if (slot >= 0 && slot < l->first_live)
		return hs_fail(err, HS_ERR_INVALID,
			       "inject %s: a fault of the scenario has that name; give another",
			       spec->name);
	if (slot < 0 && l->n_slots == HS_SCN_MAX)
		return hs_fail(err, HS_ERR_INVALID,
			       "inject %s: all %d fault slots are taken (a cleared name can be "
			       "injected again)",
			       spec->name, HS_SCN_MAX);
	if (!ctl_name_ok(spec->name))
		return hs_fail(err, HS_ERR_INVALID,
			       "inject %s: a live fault's name is letters, digits, '_', '-' and "
			       "'.' only",
			       spec->name);
	live_msg m = {.slot = slot >= 0 ? slot : l->n_slots, .on = true, .f = *spec};
	hs_fault_ctl_text(spec, true, m.text, sizeof m.text);
	hs_motor_params mp = x->mp[spec->axis];
	if (needs_thermal(spec, &mp))
		return hs_fail(err, HS_ERR_INVALID,
			       "inject %s: type = cooling_loss: axis %u's motor has no [thermal] "
			       "model (docs/plant.md)",
			       spec->name, spec->axis);
	if (fault_motor(spec, &mp)) { /* the coefficient set, here, off the cycle's thread */
		hs_status st = hs_discretize(&mp, x->solver, x->dt, false, &m.set, err);
		if (st)
			return st;
		m.mset = mp;
	}
	if (!hs_ring_push(&l->q, &m))
		return hs_fail(err, HS_ERR_INVALID,
			       "inject %s: %d switches already wait for the cycle: run the "
			       "session, then switch again",
			       spec->name, LIVE_QUEUE);
	if (slot < 0) {
		snprintf(l->name[l->n_slots], sizeof l->name[0], "%s", spec->name);
		l->n_slots++;
	}
	return HS_OK;
}

hs_status hs_faults_clear(hs_faults *x, const char *name, hs_err *err)
{
	live_ctl *l = x->live;
	int slot = live_slot(l, name);
	if (slot < 0 || slot < l->first_live)
		return hs_fail(err, HS_ERR_INVALID,
			       "clear %s: no live fault of that name (injected: %d)", name,
			       l->n_slots - l->first_live);
	live_msg m = {.slot = slot, .on = false};
	snprintf(m.f.name, sizeof m.f.name, "%s", name);
	hs_fault_ctl_text(&m.f, false, m.text, sizeof m.text);
	if (!hs_ring_push(&l->q, &m))
		return hs_fail(err, HS_ERR_INVALID,
			       "clear %s: %d switches already wait for the cycle", name,
			       LIVE_QUEUE);
	return HS_OK;
}

const hs_fault *hs_faults_active(const hs_faults *x, hs_fault_kind kind)
{
	for (int k = 0; k < x->n; k++)
		if (x->active[k] && x->f[k].kind == kind)
			return &x->f[k];
	return NULL;
}

double hs_faults_draw(hs_faults *x)
{
	return uniform(x);
}

static bool frame_active(void *ctx, hs_frame_fault kind, double *p, double *value)
{
	static const hs_fault_kind as[] = {
	    [HS_FRAME_DROP] = HS_F_CAN_FRAME_DROP,
	    [HS_FRAME_DELAY] = HS_F_CAN_FRAME_DELAY,
	    [HS_FRAME_BUS_OFF] = HS_F_CAN_BUS_OFF,
	    [HS_FRAME_COUNTER_STUCK] = HS_F_E2E_COUNTER_STUCK,
	    [HS_FRAME_CRC_CORRUPT] = HS_F_E2E_CRC_CORRUPT,
	};
	const hs_fault *f = hs_faults_active(ctx, as[kind]);
	if (f) {
		*p = f->p;
		*value = f->value;
	}
	return f != NULL;
}

static double frame_draw(void *ctx)
{
	return uniform(ctx);
}

hs_frame_faults hs_faults_frames(hs_faults *x)
{
	return (hs_frame_faults){.active = frame_active, .draw = frame_draw, .ctx = x};
}

int hs_faults_count(const hs_faults *x)
{
	return x->n;
}

const hs_fault *hs_faults_get(const hs_faults *x, int k)
{
	return k >= 0 && k < x->n ? &x->f[k] : NULL;
}

/* The cycle's side: switches that wait are applied at the step's start
 * time t, so a window is [t_on, t_off) in plant time like a scenario's.
 * RT-safe: copies. */
static void live_apply(hs_faults *x, uint64_t step, double t)
{
	live_msg m;
	while (hs_ring_pop(&x->live->q, &m)) {
		if (x->applied)
			x->applied(x->applied_ctx, step, m.text);
		hs_fault *f = &x->f[m.slot];
		if (m.on) {
			*f = m.f;
			f->at_s = t;
			f->duration_s = INFINITY;
			x->set[m.slot] = m.set;
			x->mset[m.slot] = m.mset;
			x->active[m.slot] = false;
			if (m.slot >= x->n)
				x->n = m.slot + 1;
		} else if (m.slot < x->n && f->at_s + f->duration_s > t) {
			f->duration_s = t - f->at_s;
		}
	}
}

/* RESET: undo on the plant what the faults did to it, then every field
 * back as init left it (a copy: RT-safe). */
static void reset_hook(void *user, hs_plant *plant)
{
	hs_faults *x = user;
	for (unsigned a = 0; plant && a < x->axes; a++) {
		if (x->param_swapped[a])
			hs_plant_set_coeffs(plant, a, &x->base[a], &x->mp[a]);
		if (x->locked[a])
			hs_plant_set_locked(plant, a, false);
	}
	hs_faults *keep = x->pristine;
	*x = *keep; /* live faults go too; x->live is the same pointer */
	x->pristine = keep;
}

static bool in_window(const hs_fault *f, double t)
{
	return t >= f->at_s - 1e-9 && t < f->at_s + f->duration_s - 1e-9;
}

static void busy_wait_us(double us)
{
	struct timespec a, b;
	clock_gettime(CLOCK_MONOTONIC, &a);
	do
		clock_gettime(CLOCK_MONOTONIC, &b);
	while ((double)(b.tv_sec - a.tv_sec) * 1e6 + (double)(b.tv_nsec - a.tv_nsec) * 1e-3 < us);
}

static uint32_t before_step(void *user, uint64_t step, double t, double *duty, double *load,
			    hs_plant *plant)
{
	hs_faults *x = user;
	x->step = step;
	live_apply(x, step, t);
	/* plant is NULL for a plant that is not the motor bank (an FMU): the
	 * faults that act on the bank are refused for it before the run */
	for (unsigned a = 0; plant && a < x->axes; a++) {
		hs_axis_sensor s;
		hs_plant_sensor(plant, a, &s);
		x->omega[a] = s.omega_rad_s;
		x->current[a] = s.current_A;
	}
	/* events: loads on their axis, the battery on every axis; a load_step
	 * sets the step load (the latest one in force wins), the rest add */
	double vbat[HS_PROTO_MAX_AXES], step_load[HS_PROTO_MAX_AXES] = {0};
	double step_at[HS_PROTO_MAX_AXES];
	bool vbat_touched = x->supply_new;
	x->supply_new = false;
	for (unsigned a = 0; a < x->axes; a++)
		step_at[a] = -1.0;
	for (unsigned a = 0; a < x->axes; a++)
		vbat[a] = isnan(x->supply) ? x->mp[a].Vbat_V : x->supply;
	for (int k = 0; k < x->ne; k++) {
		hs_event *e = &x->e[k];
		if (t < e->at_s - 1e-9)
			continue;
		unsigned a = e->axis;
		switch (e->kind) {
		case HS_E_LOAD_CONSTANT:
		case HS_E_LOAD_ADD: load[a] += e->value; break;
		case HS_E_LOAD_STEP:
			if (e->at_s >= step_at[a]) {
				step_at[a] = e->at_s;
				step_load[a] = e->value;
			}
			break;
		case HS_E_LOAD_SPEED: load[a] += e->value * x->omega[a]; break;
		case HS_E_LOAD_TABLE: {
			size_t cur = 0; /* from the start: the table is short */
			load[a] += hs_profile_at(&e->table, &cur, t);
			break;
		}
		case HS_E_VBAT:
			for (unsigned b = 0; b < x->axes; b++)
				vbat[b] = e->value;
			vbat_touched = true;
			break;
		default: break;
		}
	}
	for (unsigned a = 0; a < x->axes; a++)
		load[a] += step_load[a];
	/* faults, each on its own axis */
	uint32_t mask = 0;
	int param_fault[HS_PROTO_MAX_AXES];
	bool lock[HS_PROTO_MAX_AXES] = {false};
	for (unsigned a = 0; a < x->axes; a++)
		param_fault[a] = -1;
	for (int k = 0; k < x->n; k++) {
		hs_fault *f = &x->f[k];
		bool on = in_window(f, t), was = x->active[k];
		x->active[k] = on;
		if (!on)
			continue;
		mask |= 1u << k;
		x->st.active_steps[k]++;
		unsigned a = f->axis;
		switch (f->kind) {
		case HS_F_PWM_IGNORED:
			if (!was)
				x->held_duty[a] = duty[a];
			duty[a] = x->held_duty[a];
			break;
		case HS_F_DUTY_STUCK: duty[a] = f->value; break;
		case HS_F_DUTY_SATURATE:
			duty[a] = duty[a] > f->value    ? f->value
				  : duty[a] < -f->value ? -f->value
							: duty[a];
			break;
		case HS_F_LOAD_IMPULSE: load[a] += f->value; break;
		case HS_F_BATTERY_SAG:
			/* the battery current is about duty times the winding current */
			vbat[a] -= f->value * fabs(duty[a] * x->current[a]);
			vbat_touched = true;
			break;
		case HS_F_ENC_GLITCH:
			if (!was)
				x->glitch_step[k] = step;
			break;
		case HS_F_OPEN_CIRCUIT:
		case HS_F_R_SCALE:
		case HS_F_COOLING_LOSS:
		case HS_F_FRICTION_SCALE: param_fault[a] = k; break;
		case HS_F_LOCKED_ROTOR: lock[a] = true; break;
		case HS_F_COMPUTE_DELAY: busy_wait_us(f->value * x->time_scale); break;
		default: break;
		}
	}
	/* the step after a sag or an event window the supply goes back to its
	 * base (the motor's, or the live one) */
	bool write_vbat = vbat_touched || x->vbat_written;
	x->vbat_written = vbat_touched;
	for (unsigned a = 0; plant && a < x->axes; a++) {
		if (write_vbat)
			hs_plant_set_vbat(plant, a, vbat[a] > 0 ? vbat[a] : 0);
		if (param_fault[a] >= 0)
			hs_plant_set_coeffs(plant, a, &x->set[param_fault[a]],
					    &x->mset[param_fault[a]]);
		else if (x->param_swapped[a])
			hs_plant_set_coeffs(plant, a, &x->base[a], &x->mp[a]);
		if (lock[a] != x->locked[a])
			hs_plant_set_locked(plant, a, lock[a]);
		x->param_swapped[a] = param_fault[a] >= 0;
		x->locked[a] = lock[a];
	}
	return mask;
}

static void sensor(void *user, uint64_t step, hs_hil_reply *r)
{
	hs_faults *x = user;
	(void)step;
	unsigned axes = hs_hil_reply_axes(r);
	for (unsigned a = 0; a < axes && a < x->axes; a++) {
		hs_chan *count = hs_hil_reply_find(r, HS_ROLE_COUNTS, a);
		hs_chan *io = hs_hil_reply_find(r, HS_ROLE_IO, a);
		if (!count)
			continue;
		int64_t c = (int64_t)count->value;
		for (int k = 0; k < x->n; k++) {
			if (!x->active[k] || x->f[k].axis != a)
				continue;
			hs_fault *f = &x->f[k];
			switch (f->kind) {
			case HS_F_ENC_STUCK: c = x->shown_valid ? x->shown_count[a] : c; break;
			case HS_F_ENC_DROP:
				if (uniform(x) < f->p && x->shown_valid) {
					c = x->shown_count[a];
					x->st.encoder_dropped++;
				}
				break;
			case HS_F_ENC_NOISE: c += (int64_t)llround(gauss(x) * f->value); break;
			case HS_F_ENC_GLITCH:
				if (x->step == x->glitch_step[k])
					c += (int64_t)f->value;
				break;
			case HS_F_ENC_INVERT:
				c = -c;
				if (io) { /* reversed direction: A and B swap */
					unsigned b = (unsigned)io->value;
					io->value = (b & ~3u) | ((b & 1u) << 1) | ((b >> 1) & 1u);
				}
				break;
			case HS_F_INDEX_MISSING:
				if (io)
					io->value = (unsigned)io->value & ~(unsigned)HS_IO_INDEX;
				break;
			default: break;
			}
		}
		count->value = (double)c;
		x->shown_count[a] = c;
	}
	x->shown_valid = true;
}

/* An active fault of kind, with its p (its value for reply_delay). */
static bool fault_on(const hs_faults *x, hs_fault_kind kind, double *p)
{
	const hs_fault *f = hs_faults_active(x, kind);
	if (f)
		*p = kind == HS_F_REPLY_DELAY ? f->value : f->p;
	return f != NULL;
}

static bool send_hook(void *user, const hs_reply_sink *sink, const uint8_t *frame, size_t len)
{
	hs_faults *x = user;
	uint8_t buf[HS_PROTO_MAX_FRAME];
	memcpy(buf, frame, len);
	double p;
	if (fault_on(x, HS_F_REPLY_DROP, &p) && uniform(x) < p) {
		x->st.replies_dropped++;
		return false;
	}
	if (fault_on(x, HS_F_REPLY_CORRUPT, &p) && uniform(x) < p) {
		size_t at = (size_t)(next_u64(x) % len);
		buf[at] ^= (uint8_t)(1u + next_u64(x) % 255u); /* never a no-op */
		x->st.replies_corrupted++;
	}
	/* delay: a queue of k frames; each new one pushes out the oldest */
	double k;
	bool delaying = fault_on(x, HS_F_REPLY_DELAY, &k);
	if (delaying || x->qn) {
		size_t tail = (x->qhead + x->qn) % QMAX;
		memcpy(x->q[tail], buf, len);
		x->qlen[tail] = len;
		x->qn++;
		size_t keep = delaying ? (size_t)k : 0;
		bool sent = false;
		while (x->qn > keep) {
			sent |= sink->send_frame(sink->ctx, x->q[x->qhead], x->qlen[x->qhead]);
			x->qhead = (x->qhead + 1) % QMAX;
			x->qn--;
		}
		x->st.replies_delayed += delaying;
		return sent;
	}
	if (fault_on(x, HS_F_REPLY_REORDER, &p)) {
		if (x->held_len) { /* the held one goes after this one */
			sink->send_frame(sink->ctx, buf, len);
			sink->send_frame(sink->ctx, x->held, x->held_len);
			x->held_len = 0;
			return true;
		}
		if (uniform(x) < p) {
			memcpy(x->held, buf, len);
			x->held_len = len;
			x->st.replies_reordered++;
			return false;
		}
	} else if (x->held_len) {
		sink->send_frame(sink->ctx, x->held, x->held_len);
		x->held_len = 0;
	}
	bool ok = sink->send_frame(sink->ctx, buf, len);
	if (fault_on(x, HS_F_REPLY_DUPLICATE, &p) && uniform(x) < p) {
		sink->send_frame(sink->ctx, buf, len);
		x->st.replies_duplicated++;
	}
	return ok;
}

hs_hil_hooks hs_faults_hooks(hs_faults *x)
{
	return (hs_hil_hooks){.before_step = before_step,
			      .sensor = sensor,
			      .send = send_hook,
			      .reset = reset_hook,
			      .user = x};
}

void hs_faults_stats(const hs_faults *x, hs_fault_stats *out)
{
	*out = x->st;
}
