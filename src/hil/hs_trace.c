/* The one trace writer: a column set per mode. */
#include <errno.h>
#include <inttypes.h>
#include <stdio.h>

#include "../util/hs_format.h"
#include "hilsim/trace.h"

const char *hs_trace_header(hs_trace_cols cols)
{
	bool sim = (cols & ~HS_TRACE_COL_THERMAL) == HS_TRACE_COLS_SIM;
	if (cols & HS_TRACE_COL_THERMAL)
		return sim ? HS_TRACE_HEADER_SIM ",winding_C" : HS_TRACE_HEADER ",winding_C";
	return sim ? HS_TRACE_HEADER_SIM : HS_TRACE_HEADER;
}

hs_trace_cols hs_trace_cols_for(hs_trace_cols cols, const hs_motor_params *motors, size_t n)
{
	for (size_t k = 0; k < n; k++)
		if (hs_motor_has_thermal(&motors[k]))
			return (hs_trace_cols)(cols | HS_TRACE_COL_THERMAL);
	return cols;
}

void hs_trace_csv_init(hs_trace_csv *w, FILE *f, hs_trace_cols cols)
{
	*w = (hs_trace_csv){.f = f, .cols = cols};
	fprintf(f, "%s\n", hs_trace_header(cols));
}

void hs_trace_csv_row(void *ctx, const hs_trace_row *r)
{
	hs_trace_csv *w = ctx;
	char b[8][32];
	/* t = n*dt to 15 digits (0.009, not 0.009000000000000001) */
	snprintf(b[0], 32, "%.15g", r->t_s);
	hs_format_double(b[1], 32, r->s.duty);
	hs_format_double(b[2], 32, r->s.voltage_V);
	hs_format_double(b[3], 32, r->s.current_A);
	hs_format_double(b[4], 32, r->s.torque_Nm);
	hs_format_double(b[5], 32, r->s.omega_rad_s);
	hs_format_double(b[6], 32, r->s.theta_rad);
	bool thermal = w->cols & HS_TRACE_COL_THERMAL;
	if (thermal)
		hs_format_double(b[7], 32, r->s.winding_C);
	if ((w->cols & ~HS_TRACE_COL_THERMAL) == HS_TRACE_COLS_SIM)
		fprintf(w->f, "%s,%s,%s,%s,%s,%s,%s,%" PRId64 "%s%s\n", b[0], b[1], b[2], b[3],
			b[4], b[5], b[6], r->s.count, thermal ? "," : "", thermal ? b[7] : "");
	else
		fprintf(w->f,
			"%s,%u,%s,%s,%s,%s,%s,%s,%" PRId64 ",%" PRIu32 ",%u,%" PRIu32 "%s%s\n",
			b[0], r->axis, b[1], b[2], b[3], b[4], b[5], b[6], r->s.count, r->cmd_seq,
			r->status, r->faults, thermal ? "," : "", thermal ? b[7] : "");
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
