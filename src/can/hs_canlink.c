/* CAN as the session's command source and reply sink (hilsim/canlink.h). */
#include <math.h>
#include <poll.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hilsim/canlink.h"
#include "hilsim/units.h"

#define DELAY_MAX 128

struct hs_can_link {
	hs_can_bus *bus;
	const hs_can_map *map;
	double dt_s;
	uint64_t period_steps[HS_CAN_MAX_TX];
	hs_can_tx_state tx[HS_CAN_MAX_TX];
	hs_can_rx_state rx; /* the command's E2E */
	uint64_t last_step; /* of the previous send */
	bool sent_any;
	hs_frame_faults faults; /* .active NULL: none */
	/* can_frame_delay: frames held until their step */
	struct {
		hs_can_frame f;
		uint64_t at_step;
	} delay[DELAY_MAX];
	size_t d_head, d_n;
	uint32_t seq;
	/* counters: written by the cycle, read by any thread */
	_Atomic uint64_t commands, unknown_id, bad_dlc, rtr, fd_mismatch, e2e_crc, e2e_repeated,
	    e2e_lost, frames_sent, saturated, fault_dropped, fault_delayed, fault_corrupted,
	    fault_stuck, bus_off_suppressed;
};

static void store(_Atomic uint64_t *c, uint64_t v)
{
	atomic_store_explicit(c, v, memory_order_relaxed);
}

static void inc(_Atomic uint64_t *c)
{
	atomic_fetch_add_explicit(c, 1, memory_order_relaxed);
}

hs_status hs_can_link_new(hs_can_bus *bus, const hs_can_map *map, double dt_s, hs_can_link **out,
			  hs_err *err)
{
	*out = NULL;
	hs_can_link *l = calloc(1, sizeof *l);
	if (!l)
		return hs_fail(err, HS_ERR_NOMEM, "CAN link: out of memory");
	l->bus = bus;
	l->map = map;
	l->dt_s = dt_s;
	for (int k = 0; k < map->n_tx; k++) {
		double n = map->tx[k].period_s / dt_s;
		l->period_steps[k] = n < 1.0 ? 1 : (uint64_t)llround(n);
		if (fabs((double)l->period_steps[k] * dt_s - map->tx[k].period_s) >
		    1e-9 + 1e-6 * map->tx[k].period_s) {
			free(l);
			return hs_fail(err, HS_ERR_INVALID,
				       "%s:%d: [frame %s]: period %g ms is not a whole number of "
				       "the %g ms step",
				       map->path, map->tx[k].line, map->tx[k].msg->name,
				       map->tx[k].period_s * 1e3, dt_s * 1e3);
		}
	}
	*out = l;
	return HS_OK;
}

void hs_can_link_free(hs_can_link *l)
{
	if (!l)
		return;
	hs_can_bus_close(l->bus);
	free(l);
}

/* ---- the command source ---- */

static bool can_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)cycle;
	hs_can_link *l = ctx;
	const hs_can_map *m = l->map;
	bool got = false;
	while (*frames_left > 0) {
		hs_can_frame f;
		if (hs_can_bus_recv(l->bus, &f) != 1)
			break;
		(*frames_left)--;
		if (f.id != m->cmd->id || f.extended != m->cmd->extended) {
			inc(&l->unknown_id);
			continue;
		}
		if (f.rtr) {
			inc(&l->rtr);
			continue;
		}
		if (f.len != m->cmd->dlc) {
			inc(&l->bad_dlc);
			continue;
		}
		if (f.fd != (m->cmd->dlc > 8)) {
			inc(&l->fd_mismatch);
			continue;
		}
		bool ok = hs_can_e2e_check(&m->cmd_e2e, f.data, f.len, &l->rx);
		store(&l->e2e_crc, l->rx.crc_errors);
		store(&l->e2e_repeated, l->rx.repeated);
		store(&l->e2e_lost, l->rx.lost);
		if (!ok)
			continue;
		inc(&l->commands);
		out->seq = ++l->seq;
		/* the kernel's receive stamp (CLOCK_REALTIME) on the session's
		 * clock (CLOCK_MONOTONIC): now, less the time since the stamp */
		struct timespec mono, real;
		clock_gettime(CLOCK_MONOTONIC, &mono);
		clock_gettime(CLOCK_REALTIME, &real);
		int64_t mono_ns = (int64_t)mono.tv_sec * 1000000000 + mono.tv_nsec;
		int64_t real_ns = (int64_t)real.tv_sec * 1000000000 + real.tv_nsec;
		int64_t age = f.t_ns ? real_ns - f.t_ns : 0;
		out->t_ns = mono_ns - (age > 0 ? age : 0);
		out->n = 0;
		for (unsigned a = 0; a < m->n_axes; a++)
			hs_hil_cmd_add(out, HS_ROLE_DUTY, a, hs_dbc_decode(f.data, m->duty[a]));
		got = true;
		break; /* one command per call: the cycle asks again for the newest */
	}
	return got;
}

static bool can_wait(void *ctx, int timeout_ms)
{
	hs_can_link *l = ctx;
	struct pollfd p = {.fd = hs_can_bus_fd(l->bus), .events = POLLIN};
	return poll(&p, 1, timeout_ms) > 0;
}

hs_cmd_source hs_can_link_source(hs_can_link *l)
{
	return (hs_cmd_source){.next = can_next, .wait = can_wait, .ctx = l};
}

void hs_can_link_set_faults(hs_can_link *l, const hs_frame_faults *f)
{
	l->faults = *f;
}

static bool fault_on(hs_can_link *l, hs_frame_fault kind, double *p, double *value)
{
	double p_, v_;
	return l->faults.active(l->faults.ctx, kind, p ? p : &p_, value ? value : &v_);
}

static double draw(hs_can_link *l)
{
	return l->faults.draw(l->faults.ctx);
}

/* Sends frames the delay fault held whose step has come. */
static void release_delayed(hs_can_link *l, uint64_t step)
{
	while (l->d_n && l->delay[l->d_head].at_step <= step) {
		if (hs_can_bus_send(l->bus, &l->delay[l->d_head].f))
			inc(&l->frames_sent);
		l->d_head = (l->d_head + 1) % DELAY_MAX;
		l->d_n--;
	}
}

/* The faults that act on one frame about to go out; false: not sent now. */
static bool fault_frame(hs_can_link *l, int k, hs_can_frame *f, uint64_t alive_before,
			uint64_t step)
{
	const hs_can_tx *t = &l->map->tx[k];
	double p, steps;
	if (t->e2e.alive && fault_on(l, HS_FRAME_COUNTER_STUCK, NULL, NULL)) {
		/* the counter stays: the frame carries the value before, and so
		 * does the next one; the CRC is computed again for it */
		hs_dbc_set_raw(f->data, t->e2e.alive, alive_before);
		hs_dbc_set_raw(f->data, t->e2e.crc, hs_can_e2e_crc(&t->e2e, f->data, f->len));
		l->tx[k].alive = alive_before;
		inc(&l->fault_stuck);
	}
	if (t->e2e.crc && fault_on(l, HS_FRAME_CRC_CORRUPT, &p, NULL) && draw(l) < p) {
		hs_dbc_set_raw(f->data, t->e2e.crc, hs_dbc_get_raw(f->data, t->e2e.crc) ^ 0x5Au);
		inc(&l->fault_corrupted);
	}
	if (fault_on(l, HS_FRAME_DROP, &p, NULL) && draw(l) < p) {
		inc(&l->fault_dropped);
		return false;
	}
	if (fault_on(l, HS_FRAME_DELAY, NULL, &steps)) {
		if (l->d_n == DELAY_MAX) {
			inc(&l->fault_dropped);
			return false;
		}
		size_t at = (l->d_head + l->d_n) % DELAY_MAX;
		l->delay[at].f = *f;
		l->delay[at].at_step = step + (uint64_t)steps;
		l->d_n++;
		inc(&l->fault_delayed);
		return false;
	}
	return true;
}

/* ---- the reply sink: the frames due at this step ---- */

static bool can_send(void *ctx, const hs_hil_reply *r)
{
	hs_can_link *l = ctx;
	const hs_can_map *m = l->map;
	uint64_t step = (uint64_t)llround((double)r->sim_time_ns * 1e-9 / l->dt_s);
	bool all = true;
	bool bus_off = l->faults.active && fault_on(l, HS_FRAME_BUS_OFF, NULL, NULL);
	if (!bus_off)
		release_delayed(l, step);
	for (int k = 0; k < m->n_tx; k++) {
		/* due when a multiple of its period was reached since the last
		 * send: late steps made in one cycle skip none */
		uint64_t p = l->period_steps[k];
		if (l->sent_any && step / p == l->last_step / p)
			continue;
		/* periods that passed unsent (late steps made in one cycle) advance
		 * the alive counter too: the receiver sees them as lost frames, and
		 * counter x period stays the plant time between two it got */
		if (l->sent_any)
			l->tx[k].alive += step / p - l->last_step / p - 1;
		hs_can_frame f = {.id = m->tx[k].msg->id,
				  .extended = m->tx[k].msg->extended,
				  .fd = m->tx[k].msg->dlc > 8,
				  .brs = m->brs,
				  .len = (uint8_t)m->tx[k].msg->dlc};
		uint64_t alive_before = l->tx[k].alive;
		hs_can_tx_fill(m, k, r, &l->tx[k], f.data);
		if (bus_off) {
			inc(&l->bus_off_suppressed);
			continue;
		}
		if (l->faults.active && !fault_frame(l, k, &f, alive_before, step))
			continue;
		if (hs_can_bus_send(l->bus, &f))
			inc(&l->frames_sent);
		else
			all = false;
	}
	l->last_step = step;
	l->sent_any = true;
	uint64_t sat = 0;
	for (int k = 0; k < m->n_tx; k++)
		sat += l->tx[k].saturated;
	store(&l->saturated, sat);
	return all;
}

hs_reply_sink hs_can_link_sink(hs_can_link *l)
{
	return (hs_reply_sink){.send = can_send, .ctx = l};
}

void hs_can_link_counts_get(const hs_can_link *l, hs_can_link_counts *o)
{
	hs_can_link *x = (hs_can_link *)l;
	o->commands = atomic_load(&x->commands);
	o->unknown_id = atomic_load(&x->unknown_id);
	o->bad_dlc = atomic_load(&x->bad_dlc);
	o->rtr = atomic_load(&x->rtr);
	o->fd_mismatch = atomic_load(&x->fd_mismatch);
	o->e2e_crc = atomic_load(&x->e2e_crc);
	o->e2e_repeated = atomic_load(&x->e2e_repeated);
	o->e2e_lost = atomic_load(&x->e2e_lost);
	o->frames_sent = atomic_load(&x->frames_sent);
	o->saturated = atomic_load(&x->saturated);
	o->fault_dropped = atomic_load(&x->fault_dropped);
	o->fault_delayed = atomic_load(&x->fault_delayed);
	o->fault_corrupted = atomic_load(&x->fault_corrupted);
	o->fault_stuck = atomic_load(&x->fault_stuck);
	o->bus_off_suppressed = atomic_load(&x->bus_off_suppressed);
	hs_can_bus_counts_get(x->bus, &o->bus);
}

/* ---- the ECU's side ---- */

void hs_can_ecu_command(const hs_can_map *m, const double *duty, hs_can_tx_state *st,
			hs_can_frame *out)
{
	memset(out, 0, sizeof *out);
	out->id = m->cmd->id;
	out->extended = m->cmd->extended;
	out->fd = m->cmd->dlc > 8;
	out->brs = m->brs;
	out->len = (uint8_t)m->cmd->dlc;
	for (unsigned a = 0; a < m->n_axes; a++)
		if (!hs_dbc_encode(out->data, m->duty[a], duty[a]))
			st->saturated++;
	hs_can_e2e_seal(&m->cmd_e2e, out->data, out->len, st);
}

int hs_can_ecu_take(const hs_can_map *m, const hs_can_frame *f, hs_can_rx_state *rx, hs_reply *r)
{
	for (int k = 0; k < m->n_tx; k++) {
		const hs_can_tx *t = &m->tx[k];
		if (t->msg->id != f->id || t->msg->extended != f->extended)
			continue;
		if (f->len != t->msg->dlc || f->rtr ||
		    !hs_can_e2e_check(&t->e2e, f->data, f->len, &rx[k]))
			return -1;
		for (int i = 0; i < t->n_fields; i++) {
			const hs_can_field *fd = &t->field[i];
			if (fd->axis >= HS_PROTO_MAX_AXES)
				continue;
			hs_reply_axis *ax = &r->axis[fd->axis];
			if (fd->axis + 1u > r->n_axes)
				r->n_axes = (uint8_t)(fd->axis + 1u);
			switch (fd->q) {
			case HS_CQ_COUNTS:
				ax->count =
				    hs_dbc_raw_to_int(fd->sig, hs_dbc_get_raw(f->data, fd->sig));
				break;
			case HS_CQ_SPEED_RAD_S:
				ax->omega_rad_s = (float)hs_dbc_decode(f->data, fd->sig);
				r->reply_flags |= HS_REPLY_TELEMETRY;
				break;
			case HS_CQ_SPEED_RPM:
				ax->omega_rad_s =
				    (float)(hs_dbc_decode(f->data, fd->sig) * HS_TWO_PI / 60.0);
				r->reply_flags |= HS_REPLY_TELEMETRY;
				break;
			case HS_CQ_CURRENT_A:
				ax->current_A = (float)hs_dbc_decode(f->data, fd->sig);
				r->reply_flags |= HS_REPLY_TELEMETRY;
				break;
			case HS_CQ_VOLTAGE_V:
				ax->voltage_V = (float)hs_dbc_decode(f->data, fd->sig);
				break;
			case HS_CQ_STATUS:
				r->status = (uint8_t)hs_dbc_get_raw(f->data, fd->sig);
				break;
			default: break;
			}
		}
		return k;
	}
	return -1;
}
