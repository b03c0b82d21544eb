/* The reference ECU in process (see hilsim/refecu.h). */
#include <inttypes.h>
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/refecu.h"
#include "hilsim/units.h"

struct hs_refecu {
	hs_refecu_cfg cfg;
	hs_ctl ctl;
	uint64_t n_cycles;
	uint64_t next_cmd; /* the index of the command the next step gives */
	size_t sp_cursor;
	uint8_t status;               /* of the newest reply taken */
	_Atomic uint64_t sp_override; /* bits of a double rpm; NaN bits: the profile */
};

static uint64_t bits_of(double v)
{
	uint64_t b;
	memcpy(&b, &v, sizeof b);
	return b;
}

hs_status hs_refecu_new(const hs_refecu_cfg *cfg, hs_refecu **out, hs_err *err)
{
	*out = NULL;
	hs_refecu *e = calloc(1, sizeof *e);
	if (!e)
		return hs_fail(err, HS_ERR_NOMEM, "refecu: out of memory");
	e->cfg = *cfg;
	atomic_init(&e->sp_override, bits_of(NAN));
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

/* One command (the plugin ABI's step): command 0 is duty 0; command j is
 * the law's answer at t = (j-1) dt to r, the reply to command j-1. */
static int refecu_step(void *state, const hs_reply *r, double t_s, double *duty)
{
	(void)t_s; /* the law's own time is one period behind: see above */
	hs_refecu *e = state;
	for (unsigned a = 0; a < e->cfg.ctl.axes; a++)
		duty[a] = 0.0;
	if (e->next_cmd++ == 0)
		return 0;
	uint64_t k = e->next_cmd - 2;
	if (r) {
		hs_ctl_take_reply(&e->ctl, r);
		e->status = r->status;
	}
	double t = (double)k * e->cfg.ctl.period_s;
	double sp_rpm = e->cfg.setpoint ? hs_profile_at(e->cfg.setpoint, &e->sp_cursor, t) : 0.0;
	uint64_t ob = atomic_load_explicit(&e->sp_override, memory_order_relaxed);
	double over;
	memcpy(&over, &ob, sizeof over);
	if (!isnan(over))
		sp_rpm = over;
	hs_ctl_compute(&e->ctl, sp_rpm * HS_TWO_PI / 60.0, k == e->n_cycles, duty);
	if (e->cfg.log)
		fprintf(e->cfg.log, "%.6f,%.6f,%.3f,%.3f,%.6f,%" PRId64 ",%u\n", t,
			e->ctl.have_prev ? (double)e->ctl.prev_sim_ns * 1e-9 : -1.0, sp_rpm,
			e->ctl.ax[0].speed_f * 60.0 / HS_TWO_PI, duty[0],
			e->ctl.have_prev ? e->ctl.ax[0].prev_count : 0, e->status);
	return 0;
}

void hs_refecu_set_setpoint(hs_refecu *e, double rpm)
{
	atomic_store_explicit(&e->sp_override, bits_of(rpm), memory_order_relaxed);
}

double hs_refecu_setpoint(hs_refecu *e, double t_s)
{
	uint64_t ob = atomic_load_explicit(&e->sp_override, memory_order_relaxed);
	double over;
	memcpy(&over, &ob, sizeof over);
	if (!isnan(over) || !e->cfg.setpoint)
		return isnan(over) ? 0.0 : over;
	size_t cur = 0;
	return hs_profile_at(e->cfg.setpoint, &cur, t_s);
}

const hs_ecu_plugin *hs_refecu_plugin(void)
{
	static const hs_ecu_plugin api = {HS_ECU_PLUGIN_ABI, "hilsim reference", NULL, refecu_step,
					  NULL};
	return &api;
}
