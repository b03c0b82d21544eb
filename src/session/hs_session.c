/* A bench in one process (see hilsim/session.h): the HIL session on an
 * in-process ECU (the reference law or the caller's duties), the live
 * controls (hilsim/live.h: faults, load and supply, recorded as applied),
 * and the trace kept in memory. */
#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/bench.h"
#include "hilsim/inproc_ecu.h"
#include "hilsim/live.h"
#include "hilsim/record.h"
#include "hilsim/refecu.h"
#include "hilsim/session.h"

struct hs_session {
	hs_session_cfg cfg;
	char ecu_args[512];
	hs_live *live;  /* faults, load and supply, switched while it runs */
	hs_refecu *ref; /* reference ECU, or NULL */
	hs_inproc_ecu *ecu;
	hs_bench *bench; /* the cycle, its clock, the rows and the recorder */
	FILE *record;
	/* the manual ECU's duties: double bits, written by the controller, read by
	 * the cycle */
	_Atomic uint64_t duty[HS_PROTO_MAX_AXES];
};

static uint64_t bits(double v)
{
	uint64_t b;
	memcpy(&b, &v, sizeof b);
	return b;
}

static double num(const _Atomic uint64_t *a)
{
	uint64_t b = atomic_load_explicit(a, memory_order_relaxed);
	double v;
	memcpy(&v, &b, sizeof v);
	return v;
}

void hs_session_cfg_defaults(hs_session_cfg *c)
{
	memset(c, 0, sizeof *c);
	hs_hil_cfg h;
	hs_hil_cfg_defaults(&h);
	c->motor = h.motor;
	c->n_axes = 1;
	c->period_s = 1e-3;
	c->solver = HS_SOLVER_ZOH;
	c->seed = 1;
	c->ecu = HS_SESSION_ECU_REFERENCE;
}

/* The manual ECU: the plugin ABI's step, giving the caller's duties. */
static int manual_step(void *state, const hs_reply *r, double t_s, double *duty)
{
	(void)r;
	(void)t_s;
	hs_session *s = state;
	for (unsigned a = 0; a < s->cfg.n_axes; a++)
		duty[a] = num(&s->duty[a]);
	return 0;
}

static const hs_ecu_plugin manual_api = {HS_ECU_PLUGIN_ABI, "caller's duties", NULL, manual_step,
					 NULL};

/* ---- set-up ---- */

static hs_status make_ecu(hs_session *s, hs_err *err)
{
	double forever_s = 1e9;
	uint64_t n_steps = (uint64_t)llround(forever_s / s->cfg.period_s);
	if (s->cfg.ecu == HS_SESSION_ECU_MANUAL)
		return hs_inproc_ecu_from(&manual_api, s, s->cfg.n_axes, s->cfg.period_s, n_steps,
					  &s->ecu, err);
	hs_refecu_cfg rc = {.duration_s = forever_s};
	hs_ctl_cfg_defaults(&rc.ctl);
	rc.ctl.period_s = s->cfg.period_s;
	rc.ctl.axes = s->cfg.n_axes;
	rc.ctl.cpr = s->cfg.motor.cpr;
	rc.ctl.counter_bits = s->cfg.motor.counter_bits;
	rc.ctl.bipolar = s->cfg.motor.duty_mode == HS_DUTY_BIPOLAR;
	hs_status st = hs_ctl_parse_args(s->ecu_args, &rc.ctl, err);
	if (!st)
		st = hs_refecu_new(&rc, &s->ref, err);
	if (!st)
		st = hs_inproc_ecu_from(hs_refecu_plugin(), s->ref, s->cfg.n_axes, s->cfg.period_s,
					n_steps, &s->ecu, err);
	return st;
}

hs_status hs_session_new(const hs_session_cfg *cfg, hs_session **out, hs_err *err)
{
	*out = NULL;
	if (cfg->n_axes < 1 || cfg->n_axes > HS_PROTO_MAX_AXES)
		return hs_fail(err, HS_ERR_INVALID, "session: axes = %u: must be 1..%u",
			       cfg->n_axes, HS_PROTO_MAX_AXES);
	if (!(cfg->period_s >= 1e-6 && cfg->period_s <= 1.0))
		return hs_fail(err, HS_ERR_INVALID, "session: period_s = %g: must be 1e-6..1",
			       cfg->period_s);
	hs_status st = hs_motor_params_check_ranges(&cfg->motor, err);
	if (st)
		return st;
	hs_session *s = calloc(1, sizeof *s);
	if (!s)
		return hs_fail(err, HS_ERR_NOMEM, "session: out of memory");
	s->cfg = *cfg;
	if (cfg->ecu_args && strlen(cfg->ecu_args) >= sizeof s->ecu_args) {
		free(s);
		return hs_fail(err, HS_ERR_INVALID, "session: ecu_args longer than %zu",
			       sizeof s->ecu_args - 1);
	}
	snprintf(s->ecu_args, sizeof s->ecu_args, "%s", cfg->ecu_args ? cfg->ecu_args : "");
	s->cfg.ecu_args = s->ecu_args;
	for (unsigned a = 0; a < HS_PROTO_MAX_AXES; a++)
		atomic_init(&s->duty[a], bits(0.0));

	hs_motor_params mp[HS_PROTO_MAX_AXES];
	for (unsigned a = 0; a < cfg->n_axes; a++)
		mp[a] = cfg->motor;
	hs_live_cfg lc = {.motors = mp,
			  .n_axes = cfg->n_axes,
			  .solver = cfg->solver,
			  .dt_s = cfg->period_s,
			  .seed = cfg->seed,
			  .bank = true};
	st = hs_live_new(&lc, &s->live, err);
	if (!st)
		st = make_ecu(s, err);
	if (!st && cfg->record && !(s->record = fopen(cfg->record, "w")))
		st = hs_fail(err, HS_ERR_IO, "session: record %s: cannot create: %s", cfg->record,
			     strerror(errno));
	s->cfg.record = NULL;
	if (!st) {
		hs_bench_cfg bc;
		hs_bench_cfg_defaults(&bc);
		hs_hil_cfg *hc = &bc.hil;
		hc->motor = cfg->motor;
		hc->n_axes = cfg->n_axes;
		hc->solver = cfg->solver;
		hc->dt_s = cfg->period_s;
		hc->telemetry = true;
		hc->trace_every = 1;
		/* offline drains every 256 cycles; free-run at each poll */
		hc->trace_capacity = cfg->realtime ? (size_t)1 << 17 : (size_t)1 << 13;
		while (hc->trace_capacity < 512u * cfg->n_axes)
			hc->trace_capacity <<= 1;
		hc->hooks = hs_live_hooks(s->live);
		bc.clock = cfg->realtime ? HS_BENCH_REALTIME : HS_BENCH_OFFLINE;
		bc.engine.period_ns = (int64_t)llround(cfg->period_s * 1e9);
		bc.engine.priority = cfg->priority;
		bc.keep_rows = true;
		/* the record carries the controls: replayed with them */
		bc.record = s->record;
		bc.meta = (hs_record_meta){.live = true, .live_seed = cfg->seed};
		hs_endpoint *ep = NULL;
		if (!(st = hs_inproc_ecu_endpoint(s->ecu, &ep, err)) &&
		    (st = hs_bench_new(&bc, ep, &s->bench, err)))
			hs_endpoint_close(ep);
	}
	if (!st)
		hs_live_bind(s->live, hs_bench_hil(s->bench));
	if (st) {
		hs_session_free(s);
		return st;
	}
	*out = s;
	return HS_OK;
}

void hs_session_free(hs_session *s)
{
	if (!s)
		return;
	if (s->bench) {
		hs_bench_halt(s->bench);
		hs_bench_finish(s->bench);
	}
	hs_bench_free(s->bench);
	if (s->record)
		fclose(s->record);
	hs_inproc_ecu_close(s->ecu);
	hs_refecu_free(s->ref);
	hs_live_free(s->live);
	free(s);
}

/* ---- driving ---- */

static hs_status rows_ok(const hs_session *s, hs_err *err)
{
	size_t n;
	hs_bench_rows(s->bench, &n);
	if (!hs_bench_rows_ok(s->bench))
		return hs_fail(err, HS_ERR_NOMEM, "session: out of memory for the trace (%zu rows)",
			       n);
	return HS_OK;
}

hs_status hs_session_run(hs_session *s, uint64_t n, hs_err *err)
{
	if (s->cfg.realtime)
		return hs_fail(err, HS_ERR_INVALID,
			       "session: free-run: start it, it runs on the wall clock");
	hs_status st = n ? hs_bench_run(s->bench, n, err) : HS_OK;
	if (st)
		return st;
	int rc = hs_inproc_ecu_error(s->ecu);
	if (rc)
		return hs_fail(err, HS_ERR_INVALID, "session: the ECU's step returned %d", rc);
	return rows_ok(s, err);
}

hs_status hs_session_start(hs_session *s, hs_err *err)
{
	if (!s->cfg.realtime)
		return hs_fail(err, HS_ERR_INVALID, "session: lockstep: run it step by step");
	if (hs_bench_running(s->bench))
		return hs_fail(err, HS_ERR_INVALID, "session: already running");
	return hs_bench_start(s->bench, err);
}

void hs_session_stop(hs_session *s)
{
	hs_bench_halt(s->bench);
}

size_t hs_session_poll(hs_session *s)
{
	return hs_bench_poll(s->bench);
}

void hs_session_set_setpoint(hs_session *s, double rpm)
{
	if (s->ref)
		hs_refecu_set_setpoint(s->ref, rpm);
}

void hs_session_set_duty(hs_session *s, unsigned axis, double duty)
{
	if (axis < s->cfg.n_axes)
		atomic_store_explicit(&s->duty[axis], bits(duty), memory_order_relaxed);
}

hs_status hs_session_set_load(hs_session *s, unsigned axis, double load_Nm, hs_err *err)
{
	return hs_live_set_load(s->live, axis, load_Nm, err);
}

hs_status hs_session_set_vbat(hs_session *s, double vbat_V, hs_err *err)
{
	return hs_live_set_vbat(s->live, vbat_V, err);
}

hs_status hs_session_inject(hs_session *s, const char *name, const char *type,
			    const char *const *pairs, int n, hs_err *err)
{
	return hs_live_fault_on(s->live, name, type, pairs, n, err);
}

hs_status hs_session_clear(hs_session *s, const char *name, hs_err *err)
{
	return hs_live_fault_off(s->live, name, err);
}

/* ---- reading ---- */

const hs_trace_row *hs_session_rows(const hs_session *s, size_t *n)
{
	return hs_bench_rows(s->bench, n);
}

double hs_session_time_s(const hs_session *s)
{
	return (double)hs_hil_steps(hs_bench_hil(s->bench)) * s->cfg.period_s;
}

double hs_session_setpoint(const hs_session *s)
{
	return s->ref ? hs_refecu_setpoint(s->ref, hs_session_time_s(s)) : 0.0;
}

void hs_session_counts(const hs_session *s, hs_hil_counts *out)
{
	hs_hil_counts_get(hs_bench_hil(s->bench), out);
}

void hs_session_fault_stats(const hs_session *s, hs_fault_stats *out)
{
	hs_live_fault_stats(s->live, out);
}

int hs_session_fault_count(const hs_session *s)
{
	return hs_faults_count(hs_live_faults(s->live));
}

const hs_fault *hs_session_fault(const hs_session *s, int k)
{
	return hs_faults_get(hs_live_faults(s->live), k);
}
