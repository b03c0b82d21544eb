/* The reference ECU in process (see hilsim/refecu.h). */
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/refecu.h"
#include "hilsim/units.h"

struct hs_refecu {
	hs_refecu_cfg cfg;
	hs_ctl ctl;
	uint64_t n_cycles;
	uint64_t next_cmd;     /* the index of the next command */
	uint64_t served_cycle; /* one command per cycle */
	bool served_any;
	size_t sp_cursor;
	hs_reply reply; /* the newest reply, not yet taken */
	bool have_reply;
	uint8_t status;
	uint64_t replies, missed;
};

hs_status hs_refecu_new(const hs_refecu_cfg *cfg, hs_refecu **out, hs_err *err)
{
	*out = NULL;
	hs_refecu *e = calloc(1, sizeof *e);
	if (!e)
		return hs_fail(err, HS_ERR_NOMEM, "refecu: out of memory");
	e->cfg = *cfg;
	hs_status st = hs_ctl_init(&e->ctl, &cfg->ctl, err);
	if (st) {
		free(e);
		return st;
	}
	e->n_cycles = (uint64_t)llround(cfg->duration_s / cfg->ctl.period_s);
	if (cfg->log)
		fprintf(cfg->log, "t_s,sim_t_s,setpoint_rpm,speed_rpm,duty,count,status\n");
	*out = e;
	return HS_OK;
}

void hs_refecu_free(hs_refecu *e)
{
	free(e);
}

static bool refecu_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)frames_left;
	hs_refecu *e = ctx;
	if ((e->served_any && cycle == e->served_cycle) || e->next_cmd > e->n_cycles + 1)
		return false;
	e->served_any = true;
	e->served_cycle = cycle;
	double duty[HS_PROTO_MAX_AXES] = {0};
	if (e->next_cmd > 0) { /* the answer at t = (j-1) dt to the reply to command j-1 */
		uint64_t k = e->next_cmd - 1;
		if (e->have_reply) {
			hs_ctl_take_reply(&e->ctl, &e->reply);
			e->status = e->reply.status;
			e->have_reply = false;
			e->replies++;
		} else {
			e->missed++;
		}
		double t = (double)k * e->cfg.ctl.period_s;
		double sp_rpm =
		    e->cfg.setpoint ? hs_profile_at(e->cfg.setpoint, &e->sp_cursor, t) : 0.0;
		hs_ctl_compute(&e->ctl, sp_rpm * HS_TWO_PI / 60.0, k == e->n_cycles, duty);
		if (e->cfg.log)
			fprintf(e->cfg.log, "%.6f,%.6f,%.3f,%.3f,%.6f,%" PRId64 ",%u\n", t,
				e->ctl.have_prev ? (double)e->ctl.prev_sim_ns * 1e-9 : -1.0, sp_rpm,
				e->ctl.ax[0].speed_f * 60.0 / HS_TWO_PI, duty[0],
				e->ctl.have_prev ? e->ctl.ax[0].prev_count : 0, e->status);
	}
	out->seq = (uint32_t)(e->next_cmd + 1); /* hilsim-ecu: HELLO is 0 */
	out->n_axes = e->cfg.ctl.axes;
	out->t_ns = 0;
	for (unsigned a = 0; a < e->cfg.ctl.axes; a++)
		out->duty[a] = (double)(float)duty[a]; /* the wire carries f32 */
	e->next_cmd++;
	return true;
}

static bool refecu_send(void *ctx, const hs_reply *r)
{
	hs_refecu *e = ctx;
	e->reply = *r;
	/* the f32 telemetry and fields as the wire would give them */
	e->have_reply = true;
	return true;
}

/* An encoded reply (through the send fault hook): decoded as the client
 * would, so a corrupted one is dropped. */
static bool refecu_send_frame(void *ctx, const uint8_t *frame, size_t len)
{
	hs_refecu *e = ctx;
	hs_reply r;
	if (hs_proto_decode_reply(frame, len, &r) != HS_REJ_NONE)
		return true; /* sent, and lost on the way */
	e->reply = r;
	e->have_reply = true;
	return true;
}

hs_cmd_source hs_refecu_source(hs_refecu *e)
{
	return (hs_cmd_source){.next = refecu_next, .ctx = e};
}

hs_reply_sink hs_refecu_sink(hs_refecu *e)
{
	return (hs_reply_sink){.send = refecu_send, .send_frame = refecu_send_frame, .ctx = e};
}

void hs_refecu_counts(const hs_refecu *e, uint64_t *replies, uint64_t *missed)
{
	*replies = e->replies;
	*missed = e->missed;
}
