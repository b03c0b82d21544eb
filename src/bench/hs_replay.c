/* Replaying a record (hilsim/bench.h): the record as the command source of
 * an offline bench, its trace as the live run wrote it. */
#include <inttypes.h>

#include "hilsim/bench.h"

static hs_status replay(const hs_record *r, const hs_plant_model *pm, const hs_hil_hooks *hooks,
			FILE *trace, hs_err *err)
{
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	hs_hil_cfg *cfg = &bc.hil;
	*cfg = r->cfg;
	if (pm)
		cfg->plant_model = *pm;
	cfg->trace_every = trace ? 1 : 0;
	cfg->trace_capacity = 1 << 12;
	cfg->record = (hs_hil_record_sink){0};
	cfg->hooks = hooks ? *hooks : (hs_hil_hooks){0};
	cfg->max_steps = r->steps;
	bc.offline_chunk = 1u << 16;
	bc.trace_csv = trace;
	bc.cols = hs_hil_trace_cols(cfg, HS_TRACE_COLS_HIL);
	hs_record_source rs;
	hs_record_source_init(&rs, r);
	hs_cmd_source src = hs_record_source_ops(&rs);
	hs_bench *b;
	hs_status st = hs_bench_new_io(&bc, &src, NULL, &b, err);
	if (st)
		return st;
	if (r->steps)
		st = hs_bench_run(b, 0, err);
	hs_hil_counts c;
	hs_hil_counts_get(hs_bench_hil(b), &c);
	hs_bench_free(b);
	if (!st && c.steps != r->steps)
		return hs_fail(err, HS_ERR_PARSE,
			       "replay made %" PRIu64 " steps, the record says %" PRIu64, c.steps,
			       r->steps);
	return st;
}

hs_status hs_record_replay(const hs_record *r, FILE *trace, hs_err *err)
{
	return hs_record_replay_on(r, NULL, trace, err);
}

hs_status hs_record_replay_on(const hs_record *r, const hs_plant_model *pm, FILE *trace,
			      hs_err *err)
{
	if (r->live)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: the session had live controls: replay it with its hooks "
			       "(hs_live_replay)",
			       r->path);
	return hs_record_replay_hooks(r, pm, NULL, trace, err);
}

hs_status hs_record_replay_hooks(const hs_record *r, const hs_plant_model *pm,
				 const hs_hil_hooks *hooks, FILE *trace, hs_err *err)
{
	if (!pm && r->plant[0])
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: the session's plant was the FMU %s: open it and replay "
			       "through its model",
			       r->path, r->plant);
	return replay(r, pm, hooks, trace, err);
}
