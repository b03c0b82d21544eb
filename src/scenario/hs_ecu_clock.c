/* The ECU's clock against the plant's (hilsim/scenario.h): from a
 * hilsim-ecu log, or from the command numbers of an ECU that numbers
 * them by its period. */
#include <math.h>
#include <stdlib.h>

#include "../util/hs_csv.h"
#include "hilsim/scenario.h"

static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

bool hs_seq_offset(const double *t_s, const double *seq, size_t n, double dt_s, double *offset_s,
		   double *end_s)
{
	*offset_s = *end_s = 0.0;
	double *d = malloc((n + 1) * sizeof *d), last = 0.0;
	size_t m = 0;
	/* a row whose command is the one before it (held over a stall, or after
	 * the ECU stopped) says when the cycle ran, not when the ECU sent it */
	for (size_t r = 0; d && r < n; r++)
		if (seq[r] > 0 && (r == 0 || seq[r] != seq[r - 1])) {
			d[m++] = t_s[r] - (seq[r] - 1.0) * dt_s;
			last = fmax(last, seq[r]);
		}
	if (m) {
		qsort(d, m, sizeof *d, cmp_d);
		*offset_s = d[m / 2];
		*end_s = (last - 1.0) * dt_s;
	}
	free(d);
	return m > 0;
}

hs_status hs_ecu_log_offset(const char *path, double *offset_s, double *end_s, hs_err *err)
{
	hs_csv t;
	*offset_s = 0.0;
	*end_s = 0.0;
	hs_status st = hs_csv_read(path, &t, err);
	if (st)
		return st;
	int ct = hs_csv_col(&t, "t_s"), cs = hs_csv_col(&t, "sim_t_s");
	if (ct < 0 || cs < 0) {
		hs_csv_free(&t);
		return hs_fail(err, HS_ERR_PARSE, "%s: needs columns t_s and sim_t_s", path);
	}
	double *d = malloc((t.nrows + 1) * sizeof *d);
	if (!d) {
		hs_csv_free(&t);
		return hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
	}
	size_t n = 0;
	for (size_t r = 0; r < t.nrows; r++)
		if (hs_csv_at(&t, r, (size_t)cs) >= 0.0)
			d[n++] = hs_csv_at(&t, r, (size_t)cs) - hs_csv_at(&t, r, (size_t)ct);
	*end_s = t.nrows ? hs_csv_at(&t, t.nrows - 1, (size_t)ct) : 0.0;
	qsort(d, n, sizeof *d, cmp_d);
	*offset_s = n ? d[n / 2] : 0.0;
	free(d);
	hs_csv_free(&t);
	return HS_OK;
}
