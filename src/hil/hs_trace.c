/* The one trace writer: a column set per mode. */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>

#include "../util/hs_format.h"
#include "hilsim/trace.h"

#define HS_TRACE_COL_FLAGS (HS_TRACE_COL_THERMAL | HS_TRACE_COL_SAMPLED)

const char *hs_trace_header(hs_trace_cols cols)
{
	static const char *const h[2][4] = {{HS_TRACE_HEADER, HS_TRACE_HEADER ",winding_C",
					     HS_TRACE_HEADER ",current_sampled_A",
					     HS_TRACE_HEADER ",winding_C,current_sampled_A"},
					    {HS_TRACE_HEADER_SIM, HS_TRACE_HEADER_SIM ",winding_C",
					     HS_TRACE_HEADER_SIM ",current_sampled_A",
					     HS_TRACE_HEADER_SIM ",winding_C,current_sampled_A"}};
	const bool sim = (cols & ~HS_TRACE_COL_FLAGS) == HS_TRACE_COLS_SIM;
	return h[sim]
		[(cols & HS_TRACE_COL_THERMAL ? 1 : 0) | (cols & HS_TRACE_COL_SAMPLED ? 2 : 0)];
}

hs_trace_cols hs_trace_cols_for(hs_trace_cols cols, const hs_motor_params *motors, size_t n)
{
	unsigned c = (unsigned)cols;
	for (size_t k = 0; k < n; k++) {
		if (hs_motor_has_thermal(&motors[k]))
			c |= HS_TRACE_COL_THERMAL;
		if (hs_motor_has_driver(&motors[k]) && motors[k].resolve == HS_RESOLVE_SWITCHING)
			c |= HS_TRACE_COL_SAMPLED;
	}
	return (hs_trace_cols)c;
}

void hs_trace_csv_init(hs_trace_csv *w, FILE *f, hs_trace_cols cols)
{
	*w = (hs_trace_csv){.f = f, .cols = cols};
	fprintf(f, "%s\n", hs_trace_header(cols));
}

void hs_trace_csv_row(void *ctx, const hs_trace_row *r)
{
	hs_trace_csv *w = ctx;
	char b[9][32];
	/* t = n*dt to 15 digits (0.009, not 0.009000000000000001) */
	snprintf(b[0], 32, "%.15g", r->t_s);
	hs_format_double(b[1], 32, r->s.duty);
	hs_format_double(b[2], 32, r->s.voltage_V);
	hs_format_double(b[3], 32, r->s.current_A);
	hs_format_double(b[4], 32, r->s.torque_Nm);
	hs_format_double(b[5], 32, r->s.omega_rad_s);
	hs_format_double(b[6], 32, r->s.theta_rad);
	/* the optional columns' text, each with its comma */
	char opt[2 * 33] = "";
	size_t n = 0;
	if (w->cols & HS_TRACE_COL_THERMAL) {
		hs_format_double(b[7], 32, r->s.winding_C);
		n += (size_t)snprintf(opt + n, sizeof opt - n, ",%s", b[7]);
	}
	if (w->cols & HS_TRACE_COL_SAMPLED) {
		hs_format_double(b[8], 32, r->s.current_sampled_A);
		snprintf(opt + n, sizeof opt - n, ",%s", b[8]);
	}
	if ((w->cols & ~HS_TRACE_COL_FLAGS) == HS_TRACE_COLS_SIM)
		fprintf(w->f, "%s,%s,%s,%s,%s,%s,%s,%" PRId64 "%s\n", b[0], b[1], b[2], b[3], b[4],
			b[5], b[6], r->s.count, opt);
	else
		fprintf(w->f, "%s,%u,%s,%s,%s,%s,%s,%s,%" PRId64 ",%" PRIu32 ",%u,%" PRIu32 "%s\n",
			b[0], r->axis, b[1], b[2], b[3], b[4], b[5], b[6], r->s.count, r->cmd_seq,
			r->status, r->faults, opt);
	w->rows++;
	if (!w->failed && ferror(w->f)) {
		w->failed = true;
		w->error = errno;
		w->failed_at = w->rows;
	}
}

hs_trace_sink hs_trace_csv_sink(hs_trace_csv *w)
{
	return (hs_trace_sink){.fn = hs_trace_csv_row, .ctx = w};
}
