#include <stdlib.h>
#include <string.h>

#include "hs_csv.h"
#include "hs_profile.h"

hs_status hs_profile_load_csv(const char *path, const char *time_col, const char *value_col,
			      hs_profile *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	hs_csv t;
	hs_status st = hs_csv_read(path, &t, err);
	if (st)
		return st;
	int ct = hs_csv_col(&t, time_col), cv = hs_csv_col(&t, value_col);
	if (ct < 0 || cv < 0) {
		st = hs_fail(err, HS_ERR_PARSE, "%s:1: missing column '%s' (header needs %s,%s)", path,
			     ct < 0 ? time_col : value_col, time_col, value_col);
		goto out;
	}
	if (t.nrows == 0) {
		st = hs_fail(err, HS_ERR_PARSE, "%s: no data rows", path);
		goto out;
	}
	out->t_s = malloc(t.nrows * sizeof *out->t_s);
	out->value = malloc(t.nrows * sizeof *out->value);
	if (!out->t_s || !out->value) {
		st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
		goto out;
	}
	for (size_t r = 0; r < t.nrows; r++) {
		double tr = hs_csv_at(&t, r, (size_t)ct);
		if (tr < 0.0 || (r > 0 && tr <= out->t_s[r - 1])) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "%s:%d: %s = %g: times must be >= 0 and strictly increasing", path,
				     t.line[r], time_col, tr);
			goto out;
		}
		out->t_s[r] = tr;
		out->value[r] = hs_csv_at(&t, r, (size_t)cv);
	}
	out->n = t.nrows;
out:
	hs_csv_free(&t);
	if (st)
		hs_profile_free(out);
	return st;
}

void hs_profile_free(hs_profile *p)
{
	free(p->t_s);
	free(p->value);
	memset(p, 0, sizeof *p);
}

double hs_profile_at(const hs_profile *p, size_t *cursor, double t_s)
{
	size_t c = *cursor;
	while (c < p->n && p->t_s[c] <= t_s + 1e-9)
		c++;
	*cursor = c;
	return c == 0 ? p->before : p->value[c - 1];
}
