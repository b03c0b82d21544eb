/* The one trace writer: a column set per mode. */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>

#include "../util/hs_format.h"
#include "hilsim/trace.h"

const char *hs_trace_header(hs_trace_cols cols)
{
	return cols == HS_TRACE_COLS_SIM ? HS_TRACE_HEADER_SIM : HS_TRACE_HEADER;
}

void hs_trace_csv_init(hs_trace_csv *w, FILE *f, hs_trace_cols cols)
{
	*w = (hs_trace_csv){.f = f, .cols = cols};
	fprintf(f, "%s\n", hs_trace_header(cols));
}

void hs_trace_csv_row(void *ctx, const hs_trace_row *r)
{
	hs_trace_csv *w = ctx;
	char b[7][32];
	/* t = n*dt to 15 digits (0.009, not 0.009000000000000001) */
	snprintf(b[0], 32, "%.15g", r->t_s);
	hs_format_double(b[1], 32, r->s.duty);
	hs_format_double(b[2], 32, r->s.voltage_V);
	hs_format_double(b[3], 32, r->s.current_A);
	hs_format_double(b[4], 32, r->s.torque_Nm);
	hs_format_double(b[5], 32, r->s.omega_rad_s);
	hs_format_double(b[6], 32, r->s.theta_rad);
	if (w->cols == HS_TRACE_COLS_SIM)
		fprintf(w->f, "%s,%s,%s,%s,%s,%s,%s,%" PRId64 "\n", b[0], b[1], b[2], b[3], b[4],
			b[5], b[6], r->s.count);
	else
		fprintf(w->f, "%s,%u,%s,%s,%s,%s,%s,%s,%" PRId64 ",%" PRIu32 ",%u,%" PRIu32 "\n",
			b[0], r->axis, b[1], b[2], b[3], b[4], b[5], b[6], r->s.count, r->cmd_seq,
			r->status, r->faults);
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
