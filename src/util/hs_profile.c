#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hs_parse.h"

#include "hilsim/ctl.h" /* the freestanding lookup the firmware runs too */
#include "hilsim/profile.h"
#include "hs_csv.h"

hs_status hs_profile_load_csv(const char *path, const char *time_col, const char *value_col,
			      hs_profile *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	hs_csv t;
	hs_status st = hs_csv_read(path, &t, err);
	if (st)
		return st;
	int ct = hs_csv_col(&t, time_col), cv = hs_csv_col(&t, value_col),
	    cr = hs_csv_col(&t, "ramp");
	if (ct < 0 || cv < 0) {
		st = hs_fail(err, HS_ERR_PARSE, "%s:1: missing column '%s' (header needs %s,%s)",
			     path, ct < 0 ? time_col : value_col, time_col, value_col);
		goto out;
	}
	if (t.nrows == 0) {
		st = hs_fail(err, HS_ERR_PARSE, "%s: no data rows", path);
		goto out;
	}
	out->t_s = malloc(t.nrows * sizeof *out->t_s);
	out->value = malloc(t.nrows * sizeof *out->value);
	out->ramp = cr >= 0 ? calloc(t.nrows, sizeof *out->ramp) : NULL;
	if (!out->t_s || !out->value || (cr >= 0 && !out->ramp)) {
		st = hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
		goto out;
	}
	for (size_t r = 0; r < t.nrows; r++) {
		double tr = hs_csv_at(&t, r, (size_t)ct);
		if (tr < 0.0 || (r > 0 && tr <= out->t_s[r - 1])) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "%s:%d: %s = %g: times must be >= 0 and strictly increasing",
				     path, t.line[r], time_col, tr);
			goto out;
		}
		out->t_s[r] = tr;
		out->value[r] = hs_csv_at(&t, r, (size_t)cv);
		if (out->ramp)
			out->ramp[r] = hs_csv_at(&t, r, (size_t)cr) != 0.0 && r > 0;
	}
	out->n = t.nrows;
out:
	hs_csv_free(&t);
	if (st)
		hs_profile_free(out);
	return st;
}

hs_status hs_profile_parse(const char *list, hs_profile *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	size_t cap = 1;
	for (const char *c = list; *c; c++)
		cap += *c == ',';
	out->t_s = malloc(cap * sizeof *out->t_s);
	out->value = malloc(cap * sizeof *out->value);
	out->ramp = calloc(cap, sizeof *out->ramp);
	char *copy = strdup(list);
	hs_status st = HS_OK;
	if (!out->t_s || !out->value || !out->ramp || !copy) {
		st = hs_fail(err, HS_ERR_NOMEM, "profile: out of memory");
		goto out;
	}
	for (char *save, *tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		char *sep = strpbrk(tok, "=~");
		double tv, vv;
		if (!sep) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "profile point '%s': expected T=VALUE or T~VALUE", tok);
			goto out;
		}
		bool ramp = *sep == '~';
		*sep = '\0';
		while (*tok == ' ')
			tok++;
		if (hs_parse_double(tok, &tv) || hs_parse_double(sep + 1, &vv)) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "profile point '%s%c%s': time and value must be numbers", tok,
				     ramp ? '~' : '=', sep + 1);
			goto out;
		}
		if (tv < 0.0 || (out->n > 0 && tv <= out->t_s[out->n - 1])) {
			st = hs_fail(
			    err, HS_ERR_PARSE,
			    "profile point at t = %g s: times must be >= 0 and strictly increasing",
			    tv);
			goto out;
		}
		out->t_s[out->n] = tv;
		out->value[out->n] = vv;
		out->ramp[out->n] = ramp && out->n > 0;
		out->n++;
	}
	if (out->n == 0)
		st = hs_fail(err, HS_ERR_PARSE, "profile '%s': no points", list);
out:
	free(copy);
	if (st)
		hs_profile_free(out);
	return st;
}

double hs_profile_end_s(const hs_profile *p)
{
	return p->n ? p->t_s[p->n - 1] : 0.0;
}

void hs_profile_free(hs_profile *p)
{
	free(p->t_s);
	free(p->value);
	free(p->ramp);
	memset(p, 0, sizeof *p);
}

double hs_profile_at(const hs_profile *p, size_t *cursor, double t_s)
{
	/* the ECU's setpoint and the plant's signals: one lookup */
	return hs_ctl_setpoint_at(p->t_s, p->value, p->ramp, p->n, p->before, cursor, t_s);
}
