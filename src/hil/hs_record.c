/* Session records: the header, the reader and the replay. */
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/record.h"

/* one X per motor parameter, laid out by hand */
/* clang-format off */
#define PARAMS(X)                                                                                  \
	X(R_ohm) X(L_H) X(Kt_Nm_per_A) X(Ke_V_s_per_rad) X(Vbat_V) X(J_kg_m2)                      \
	X(b_Nm_s_per_rad) X(tau_coulomb_Nm) X(gear_ratio)
/* clang-format on */

hs_status hs_record_write_header(FILE *f, const hs_hil_cfg *c)
{
	fprintf(f,
		"#! version=1\n#! axes=%u\n#! solver=%s\n#! dt_s=%a\n#! watchdog_periods=%" PRIu32
		"\n#! watchdog_zero=%d\n#! load_Nm=%a\n",
		c->n_axes, hs_solver_name(c->solver), c->dt_s, c->watchdog_periods,
		c->watchdog_zero ? 1 : 0, c->load_Nm);
#define W(k) fprintf(f, "#! " #k "=%a\n", c->motor.k);
	PARAMS(W)
#undef W
	fprintf(f, "#! cpr=%u\n#! counter_bits=%u\n#! duty_mode=%s\n", (unsigned)c->motor.cpr,
		c->motor.counter_bits, hs_duty_mode_name(c->motor.duty_mode));
	return ferror(f) ? HS_ERR_IO : HS_OK;
}

static bool header_key(hs_hil_cfg *c, const char *k, const char *v)
{
	char *end;
#define R(f)                                                                                       \
	if (strcmp(k, #f) == 0) {                                                                  \
		c->motor.f = strtod(v, &end);                                                      \
		return *end == '\0' || *end == '\n';                                               \
	}
	PARAMS(R)
#undef R
	if (!strcmp(k, "version"))
		return atoi(v) == 1;
	if (!strcmp(k, "axes"))
		return (c->n_axes = (unsigned)atoi(v)) >= 1;
	if (!strcmp(k, "solver")) {
		char s[32];
		snprintf(s, sizeof s, "%s", v);
		s[strcspn(s, "\n")] = '\0';
		return hs_solver_from_name(s, &c->solver) == HS_OK;
	}
	if (!strcmp(k, "dt_s"))
		return (c->dt_s = strtod(v, NULL)) > 0;
	if (!strcmp(k, "watchdog_periods"))
		return (c->watchdog_periods = (uint32_t)strtoul(v, NULL, 10)), true;
	if (!strcmp(k, "watchdog_zero"))
		return (c->watchdog_zero = atoi(v) != 0), true;
	if (!strcmp(k, "load_Nm"))
		return (c->load_Nm = strtod(v, NULL)), true;
	if (!strcmp(k, "cpr"))
		return (c->motor.cpr = (uint32_t)strtoul(v, NULL, 10)) > 0;
	if (!strcmp(k, "counter_bits"))
		return (c->motor.counter_bits = (unsigned)atoi(v)) > 0;
	if (!strcmp(k, "duty_mode")) {
		char s[32];
		snprintf(s, sizeof s, "%s", v);
		s[strcspn(s, "\n")] = '\0';
		return hs_duty_mode_from_name(s, &c->motor.duty_mode) == HS_OK;
	}
	return false;
}

hs_status hs_record_read(const char *path, hs_record *r, hs_err *err)
{
	memset(r, 0, sizeof *r);
	hs_hil_cfg_defaults(&r->cfg);
	r->cfg.trace_every = 1;
	FILE *f = fopen(path, "r");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "%s: cannot open", path);
	char line[1024];
	int ln = 0;
	size_t cap_c = 0, cap_s = 0;
	bool ended = false;
	hs_status st = HS_OK;
	while (fgets(line, sizeof line, f)) {
		ln++;
		if (strncmp(line, "#!", 2) == 0) {
			char *k = line + 2, *eq;
			while (*k == ' ')
				k++;
			if (!(eq = strchr(k, '='))) {
				st = hs_fail(err, HS_ERR_PARSE, "%s:%d: expected '#! key=value'",
					     path, ln);
				break;
			}
			*eq = '\0';
			if (!header_key(&r->cfg, k, eq + 1)) {
				st = hs_fail(err, HS_ERR_PARSE, "%s:%d: bad header %s=%s", path, ln,
					     k, eq + 1);
				break;
			}
			continue;
		}
		if (line[0] == '#' || line[0] == '\n')
			continue;
		if (strncmp(line, "end,", 4) == 0) {
			if (sscanf(line + 4, "%" SCNu64 ",%" SCNu64, &r->steps, &r->lost) != 2) {
				st = hs_fail(err, HS_ERR_PARSE, "%s:%d: bad end line", path, ln);
				break;
			}
			ended = true;
			continue;
		}
		if (strncmp(line, "skip,", 5) == 0) {
			if (r->n_skips == cap_s) {
				cap_s = cap_s ? 2 * cap_s : 64;
				r->skips = realloc(r->skips, cap_s * sizeof *r->skips);
			}
			hs_record_skip *s = &r->skips[r->n_skips];
			if (sscanf(line + 5, "%" SCNu64 ",%" SCNu64, &s->from, &s->to) != 2 ||
			    s->to < s->from) {
				st = hs_fail(err, HS_ERR_PARSE, "%s:%d: bad skip line", path, ln);
				break;
			}
			r->n_skips++;
			continue;
		}
		if (r->n_cmds == cap_c) {
			cap_c = cap_c ? 2 * cap_c : 1024;
			r->cmds = realloc(r->cmds, cap_c * sizeof *r->cmds);
		}
		hs_record_cmd *c = &r->cmds[r->n_cmds];
		memset(c, 0, sizeof *c);
		long long t;
		int used = 0;
		if (sscanf(line, "%" SCNu64 ",%lld,%" SCNu32 "%n", &c->cycle, &t, &c->cmd.seq,
			   &used) != 3) {
			st = hs_fail(err, HS_ERR_PARSE, "%s:%d: expected CYCLE,T_NS,SEQ,DUTY...",
				     path, ln);
			break;
		}
		c->cmd.t_ns = t;
		char *p = line + used;
		while (*p == ',' && c->cmd.n_axes < HS_PROTO_MAX_AXES) {
			char *end;
			c->cmd.duty[c->cmd.n_axes++] = strtod(p + 1, &end);
			p = end;
		}
		if (c->cmd.n_axes != r->cfg.n_axes) {
			st = hs_fail(err, HS_ERR_PARSE, "%s:%d: %u duties, the session has %u axes",
				     path, ln, c->cmd.n_axes, r->cfg.n_axes);
			break;
		}
		r->n_cmds++;
	}
	fclose(f);
	if (!st && !ended)
		st = hs_fail(err, HS_ERR_PARSE, "%s: no end line: the recording was cut short",
			     path);
	if (!st && r->lost)
		st = hs_fail(err, HS_ERR_PARSE,
			     "%s: %" PRIu64 " commands were lost while recording", path, r->lost);
	if (!st) {
		hs_err e;
		if (hs_motor_params_validate(&r->cfg.motor, &e))
			st = hs_fail(err, HS_ERR_PARSE, "%s: motor: %s", path, e.msg);
	}
	if (st)
		hs_record_free(r);
	return st;
}

void hs_record_free(hs_record *r)
{
	free(r->cmds);
	free(r->skips);
	r->cmds = NULL;
	r->skips = NULL;
}

static bool rec_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)frames_left;
	hs_record_source *rs = ctx;
	if (rs->next_cmd >= rs->r->n_cmds || rs->r->cmds[rs->next_cmd].cycle > cycle)
		return false;
	*out = rs->r->cmds[rs->next_cmd++].cmd;
	return true;
}

static bool rec_skipped(void *ctx, uint64_t cycle)
{
	hs_record_source *rs = ctx;
	const hs_record *r = rs->r;
	while (rs->next_skip < r->n_skips && r->skips[rs->next_skip].to < cycle)
		rs->next_skip++;
	return rs->next_skip < r->n_skips && cycle >= r->skips[rs->next_skip].from;
}

void hs_record_source_init(hs_record_source *rs, const hs_record *r)
{
	*rs = (hs_record_source){.r = r};
}

hs_cmd_source hs_record_source_ops(hs_record_source *rs)
{
	return (hs_cmd_source){.next = rec_next, .skipped = rec_skipped, .ctx = rs};
}

hs_status hs_record_replay(const hs_record *r, FILE *trace, hs_err *err)
{
	hs_hil_cfg cfg = r->cfg;
	hs_trace_csv w;
	cfg.trace_every = trace ? 1 : 0;
	cfg.trace_capacity = 1 << 12;
	cfg.record = NULL;
	cfg.hooks = (hs_hil_hooks){0};
	cfg.max_steps = r->steps;
	if (trace) {
		hs_trace_csv_init(&w, trace, HS_TRACE_COLS_HIL);
		cfg.trace_sink = hs_trace_csv_sink(&w);
	}
	hs_record_source rs;
	hs_record_source_init(&rs, r);
	hs_cmd_source src = hs_record_source_ops(&rs);
	hs_hil *h;
	hs_status st = hs_hil_new_io(&cfg, &src, NULL, &h, err);
	if (st)
		return st;
	while (r->steps && !hs_hil_offline(h, 1u << 16))
		;
	hs_hil_counts c;
	hs_hil_counts_get(h, &c);
	hs_hil_free(h);
	if (c.steps != r->steps)
		return hs_fail(err, HS_ERR_PARSE,
			       "replay made %" PRIu64 " steps, the record says %" PRIu64, c.steps,
			       r->steps);
	return HS_OK;
}
