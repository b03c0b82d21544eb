/* The HIL session: link -> watchdog -> plant -> reply, per cycle. */
#include <inttypes.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../util/hs_format.h"
#include "hilsim/hil.h"
#include "hilsim/ring.h"

typedef struct hs_record_entry {
	uint64_t cycle; /* the cycle that received it; for a skip, the first skipped */
	uint64_t skip_to; /* cmd.n_axes == 0: cycles cycle..skip_to were skipped */
	int64_t t_ns;
	hs_command cmd;
} hs_record_entry;

struct hs_hil {
	hs_hil_cfg cfg;
	hs_link *link;
	hs_plant *plant;
	hs_ring trace;
	hs_ring rec_ring;

	/* RT-thread state */
	double duty[HS_PROTO_MAX_AXES];   /* applied: the command in force, after the watchdog */
	double cmd_duty[HS_PROTO_MAX_AXES];
	double load[HS_PROTO_MAX_AXES];
	uint32_t cmd_seq;
	bool armed;                       /* a first command has arrived */
	uint64_t last_cmd_cycle;
	bool fresh;                       /* a new command this cycle */
	bool safe;
	hs_reply pending, last_good;
	bool have_good;
	uint32_t reply_seq;

	uint32_t faults_now;
	uint64_t next_cycle; /* the cycle expected next; a larger one means skipped cycles */
	_Atomic uint64_t steps, timeouts;
	_Atomic bool timeout_active, safe_flag;
};

void hs_hil_cfg_defaults(hs_hil_cfg *c)
{
	memset(c, 0, sizeof *c);
	hs_motor_params_defaults(&c->motor);
	c->n_axes = 1;
	c->solver = HS_SOLVER_ZOH;
	c->dt_s = 1e-3;
	c->watchdog_periods = 0;
	c->watchdog_zero = true;
	c->telemetry = true;
	c->trace_every = 1;
	c->trace_capacity = 1 << 17;
}

hs_status hs_hil_new(const hs_hil_cfg *cfg, hs_link *link, hs_hil **out, hs_err *err)
{
	*out = NULL;
	if (cfg->n_axes < 1 || cfg->n_axes > HS_PROTO_MAX_AXES)
		return hs_fail(err, HS_ERR_INVALID, "axes = %u: must be 1..%u", cfg->n_axes,
			       HS_PROTO_MAX_AXES);
	hs_hil *h = calloc(1, sizeof *h);
	if (!h)
		return hs_fail(err, HS_ERR_NOMEM, "hil: out of memory");
	h->cfg = *cfg;
	hs_status st = hs_plant_new(cfg->n_axes, &h->plant, err);
	for (unsigned k = 0; !st && k < cfg->n_axes; k++)
		st = hs_plant_configure(h->plant, k, &cfg->motor, cfg->solver, cfg->dt_s, cfg->force, err);
	if (!st && cfg->trace_every)
		st = hs_ring_init(&h->trace, cfg->trace_capacity, sizeof(hs_trace_row), err);
	if (!st && cfg->record)
		st = hs_ring_init(&h->rec_ring, 1 << 15, sizeof(hs_record_entry), err);
	if (st) {
		hs_plant_free(h->plant);
		free(h);
		return st;
	}
	for (unsigned k = 0; k < cfg->n_axes; k++)
		h->load[k] = cfg->load_Nm;
	h->link = link;
	*out = h;
	return HS_OK;
}

void hs_hil_free(hs_hil *h)
{
	if (!h)
		return;
	if (h->link)
		hs_link_free(h->link);
	hs_plant_free(h->plant);
	if (h->cfg.trace_every)
		hs_ring_deinit(&h->trace);
	if (h->cfg.record)
		hs_ring_deinit(&h->rec_ring);
	free(h);
}

static int64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void take_command(hs_hil *h, const hs_command *c, uint64_t cycle)
{
	for (unsigned k = 0; k < h->cfg.n_axes; k++)
		h->cmd_duty[k] = c->duty[k];
	h->cmd_seq = c->h.seq;
	h->armed = true;
	h->last_cmd_cycle = cycle;
	h->fresh = true;
	atomic_store_explicit(&h->timeout_active, false, memory_order_relaxed);
}

/* The watchdog and the safe state decide what duty is applied. */
static void apply_policy(hs_hil *h, uint64_t cycle)
{
	bool timed_out = false;
	if (h->armed && h->cfg.watchdog_periods && cycle - h->last_cmd_cycle >= h->cfg.watchdog_periods) {
		timed_out = true;
		if (!atomic_load_explicit(&h->timeout_active, memory_order_relaxed)) {
			atomic_store_explicit(&h->timeout_active, true, memory_order_relaxed);
			atomic_fetch_add_explicit(&h->timeouts, 1, memory_order_relaxed);
		}
	}
	for (unsigned k = 0; k < h->cfg.n_axes; k++) {
		double d = h->cmd_duty[k];
		if (h->safe || (timed_out && h->cfg.watchdog_zero))
			d = 0.0;
		h->duty[k] = d;
	}
}

static uint8_t status_bits(const hs_hil *h)
{
	uint8_t st = 0;
	if (atomic_load_explicit(&h->timeout_active, memory_order_relaxed))
		st |= HS_ST_TIMEOUT;
	if (h->safe)
		st |= HS_ST_SAFE;
	for (unsigned k = 0; k < h->cfg.n_axes; k++) {
		hs_axis_sensor s;
		hs_plant_sensor(h->plant, k, &s);
		if (s.flags & HS_AXIS_ENC_SATURATED)
			st |= HS_ST_ENC_SATURATED;
		if (s.flags & HS_AXIS_FAULT_NONFINITE)
			st |= HS_ST_FAULT;
	}
	return st;
}

/* One plant step with the applied duty; trace rows for it. */
static void plant_step(hs_hil *h)
{
	hs_axis_sample pre[HS_PROTO_MAX_AXES];
	uint64_t n = hs_plant_steps(h->plant);
	double duty[HS_PROTO_MAX_AXES], load[HS_PROTO_MAX_AXES];
	memcpy(duty, h->duty, sizeof duty);
	memcpy(load, h->load, sizeof load);
	if (h->cfg.hooks.before_step)
		h->faults_now = h->cfg.hooks.before_step(h->cfg.hooks.user, n, (double)n * h->cfg.dt_s,
							  duty, load, h->plant);
	hs_plant_step(h->plant, duty, load, pre);
	atomic_store_explicit(&h->steps, n + 1, memory_order_relaxed);
	if (!h->cfg.trace_every || n % h->cfg.trace_every != 0)
		return;
	uint8_t st = status_bits(h);
	for (unsigned k = 0; k < h->cfg.n_axes; k++) {
		hs_trace_row r = {.t_s = (double)n * h->cfg.dt_s, .cmd_seq = h->cmd_seq,
				  .axis = (uint8_t)k, .status = st, .faults = h->faults_now, .s = pre[k]};
		hs_ring_push(&h->trace, &r);
	}
}

static void build_reply(hs_hil *h, hs_reply *r, uint64_t time_ns)
{
	memset(r, 0, sizeof *r);
	r->h.seq = h->reply_seq++;
	r->h.time_ns = time_ns;
	r->echo_seq = h->cmd_seq;
	r->n_axes = (uint8_t)h->cfg.n_axes;
	r->reply_flags = h->cfg.telemetry ? HS_REPLY_TELEMETRY : 0;
	r->sim_time_ns = (uint64_t)llround((double)hs_plant_steps(h->plant) * h->cfg.dt_s * 1e9);
	r->status = status_bits(h);
	for (unsigned k = 0; k < h->cfg.n_axes; k++) {
		hs_axis_sensor s;
		hs_plant_sensor(h->plant, k, &s);
		r->axis[k].count = s.count;
		r->axis[k].io = (uint8_t)((s.ab & 3u) | (s.index ? HS_IO_INDEX : 0u));
		r->axis[k].flags = (uint8_t)s.flags;
		r->axis[k].omega_rad_s = (float)s.omega_rad_s;
		r->axis[k].current_A = (float)s.current_A;
		r->axis[k].voltage_V = (float)s.voltage_V;
	}
	if (h->faults_now)
		r->status |= HS_ST_FAULT;
	if (h->cfg.hooks.sensor)
		h->cfg.hooks.sensor(h->cfg.hooks.user, hs_plant_steps(h->plant), r);
}

static void send_reply(hs_hil *h, const hs_reply *r)
{
	if (!h->cfg.hooks.send) {
		hs_link_send_reply(h->link, r);
		return;
	}
	uint8_t frame[HS_PROTO_MAX_FRAME];
	size_t len = hs_proto_encode_reply(r, frame, sizeof frame);
	if (len)
		h->cfg.hooks.send(h->cfg.hooks.user, h->link, frame, len);
}

/* --record: every valid command, in arrival order, through a ring to the
 * draining thread (the cycle never writes files). */
static void record(hs_hil *h, const hs_command *c, uint64_t cycle)
{
	if (!h->cfg.record)
		return;
	hs_record_entry e = {.cycle = cycle, .t_ns = mono_ns(), .cmd = *c};
	hs_ring_push(&h->rec_ring, &e);
}

/* The body of a free-run cycle once its command (if any) is known; the
 * replay calls it with recorded commands. */
static void cycle_core(hs_hil *h, uint64_t n, const hs_command *taken)
{
	h->fresh = false;
	if (taken)
		take_command(h, taken, n);
	apply_policy(h, n);
	/* through cycle n inclusive: late steps for cycles the engine skipped */
	while (hs_plant_steps(h->plant) <= n)
		plant_step(h);
	h->next_cycle = n + 1;
}

static bool hil_step(void *user, const hs_cycle *c)
{
	hs_hil *h = user;
	if (h->cfg.record && c->n > h->next_cycle) {
		hs_record_entry e = {.cycle = h->next_cycle, .skip_to = c->n - 1};
		hs_ring_push(&h->rec_ring, &e);
	}
	/* every valid command waiting is recorded; the newest one is taken */
	hs_command cmd;
	bool got = false;
	while (hs_link_recv_one(h->link, &cmd)) {
		record(h, &cmd, c->n);
		got = true;
	}
	cycle_core(h, c->n, got ? &cmd : NULL);
	build_reply(h, &h->pending, (uint64_t)mono_ns());
	return true;
}

void hs_hil_replay_cycle(hs_hil *h, uint64_t cycle, const hs_command *taken)
{
	cycle_core(h, cycle, taken);
}

static void hil_publish(void *user, const hs_cycle *c, unsigned pf)
{
	(void)c;
	hs_hil *h = user;
	if (h->cfg.reply_on_command && !h->fresh && !(pf & HS_PUB_SAFE))
		return;
	hs_reply *r = &h->pending;
	if ((pf & HS_PUB_STALE) && h->have_good) {
		/* the late result is not trusted: repeat the last good one */
		uint32_t seq = h->pending.h.seq;
		h->pending = h->last_good;
		h->pending.h.seq = seq;
		r = &h->pending;
		r->status |= HS_ST_STALE;
	}
	if (pf & HS_PUB_OVERRUN)
		r->status |= HS_ST_OVERRUN;
	if (pf & HS_PUB_SAFE)
		r->status |= HS_ST_SAFE;
	send_reply(h, r);
	if (!(pf & (HS_PUB_STALE | HS_PUB_OVERRUN))) {
		h->last_good = h->pending;
		h->have_good = true;
	}
}

static void hil_safe(void *user)
{
	hs_hil *h = user;
	h->safe = true;
	atomic_store(&h->safe_flag, true);
	for (unsigned k = 0; k < h->cfg.n_axes; k++)
		h->duty[k] = 0.0;
	h->pending.status |= HS_ST_SAFE;
}

hs_engine_ops hs_hil_engine_ops(hs_hil *h)
{
	return (hs_engine_ops){.step = hil_step, .publish = hil_publish, .safe_state = hil_safe,
			       .user = h};
}

hs_status hs_hil_lockstep(hs_hil *h, volatile int *stop, uint64_t max_steps, int idle_exit_ms,
			  FILE *trace)
{
	int64_t last_ns = mono_ns();
	while (!*stop && (!max_steps || hs_plant_steps(h->plant) < max_steps)) {
		hs_command cmd;
		if (!hs_link_recv_one(h->link, &cmd)) {
			if (idle_exit_ms && h->armed && mono_ns() - last_ns > (int64_t)idle_exit_ms * 1000000)
				break;
			hs_link_wait(h->link, 50);
			continue;
		}
		last_ns = mono_ns();
		uint64_t n = hs_plant_steps(h->plant);
		take_command(h, &cmd, n);
		record(h, &cmd, n);
		apply_policy(h, n);
		plant_step(h);
		/* sim time as the timestamp: the same commands, the same bytes */
		build_reply(h, &h->pending, (uint64_t)llround((double)(n + 1) * h->cfg.dt_s * 1e9));
		send_reply(h, &h->pending);
		if ((n & 255) == 255) {
			hs_hil_trace_drain(h, trace);
			hs_hil_record_drain(h);
		}
	}
	hs_hil_trace_drain(h, trace);
	hs_hil_record_drain(h);
	return HS_OK;
}

void hs_trace_write_row(FILE *f, const hs_trace_row *r)
{
	char b[7][32];
	snprintf(b[0], 32, "%.15g", r->t_s);
	fprintf(f, "%s,%u,%s,%s,%s,%s,%s,%s,%" PRId64 ",%" PRIu32 ",%u,%" PRIu32 "\n", b[0], r->axis,
		hs_format_double(b[1], 32, r->s.duty), hs_format_double(b[2], 32, r->s.voltage_V),
		hs_format_double(b[3], 32, r->s.current_A), hs_format_double(b[4], 32, r->s.torque_Nm),
		hs_format_double(b[5], 32, r->s.omega_rad_s), hs_format_double(b[6], 32, r->s.theta_rad),
		r->s.count, r->cmd_seq, r->status, r->faults);
}

size_t hs_hil_trace_drain(hs_hil *h, FILE *f)
{
	if (!h->cfg.trace_every)
		return 0;
	hs_trace_row r;
	size_t n = 0;
	while (hs_ring_pop(&h->trace, &r)) {
		if (f)
			hs_trace_write_row(f, &r);
		n++;
	}
	return n;
}

size_t hs_hil_record_drain(hs_hil *h)
{
	if (!h->cfg.record)
		return 0;
	hs_record_entry e;
	size_t n = 0;
	while (hs_ring_pop(&h->rec_ring, &e)) {
		if (e.cmd.n_axes == 0) {
			fprintf(h->cfg.record, "skip,%" PRIu64 ",%" PRIu64 "\n", e.cycle, e.skip_to);
			continue;
		}
		fprintf(h->cfg.record, "%" PRIu64 ",%lld,%" PRIu32, e.cycle, (long long)e.t_ns, e.cmd.h.seq);
		for (unsigned k = 0; k < e.cmd.n_axes; k++)
			fprintf(h->cfg.record, ",%a", (double)e.cmd.duty[k]);
		fputc('\n', h->cfg.record);
		n++;
	}
	return n;
}

void hs_hil_record_finish(hs_hil *h)
{
	if (!h->cfg.record)
		return;
	hs_hil_record_drain(h);
	fprintf(h->cfg.record, "end,%" PRIu64 ",%" PRIu64 "\n", hs_plant_steps(h->plant),
		hs_ring_dropped(&h->rec_ring));
	fflush(h->cfg.record);
}

void hs_hil_counts_get(const hs_hil *h, hs_hil_counts *out)
{
	hs_hil *m = (hs_hil *)h;
	out->steps = atomic_load_explicit(&m->steps, memory_order_relaxed);
	out->timeouts = atomic_load_explicit(&m->timeouts, memory_order_relaxed);
	out->timeout_active = atomic_load_explicit(&m->timeout_active, memory_order_relaxed);
	out->trace_dropped = h->cfg.trace_every ? hs_ring_dropped(&m->trace) : 0;
	out->record_dropped = h->cfg.record ? hs_ring_dropped(&m->rec_ring) : 0;
	out->safe_state = atomic_load(&m->safe_flag);
}

hs_link *hs_hil_link(hs_hil *h)
{
	return h->link;
}

const hs_plant *hs_hil_plant(const hs_hil *h)
{
	return h->plant;
}
