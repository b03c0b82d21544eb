/* Campaign plans, runs and their lines (see hilsim/campaign.h). */
#include <inttypes.h>
#include <libgen.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../config/hs_ini.h"
#include "../util/hs_parse.h"
#include "../util/hs_rng.h"
#include "hilsim/campaign.h"
#include "hilsim/units.h"

uint64_t hs_campaign_seed(uint64_t campaign_seed, uint64_t id)
{
	uint64_t s = campaign_seed;
	uint64_t a = hs_rng_next(&s); /* decorrelate nearby campaign seeds */
	s = a ^ (id * 0xd1b54a32d192ed03ULL);
	return hs_rng_next(&s) >> 11; /* 53 bits: a scenario seed is at most 1e18 */
}

static char *trim(char *s)
{
	while (*s == ' ' || *s == '\t')
		s++;
	size_t n = strlen(s);
	while (n && (s[n - 1] == ' ' || s[n - 1] == '\t'))
		s[--n] = '\0';
	return s;
}

static bool has_control(const char *s)
{
	for (; *s; s++)
		if ((unsigned char)*s < 0x20 || *s == 0x7f)
			return true;
	return false;
}

/* "LO:STEP:HI", inclusive (within a millionth of a step), or "A, B, C". */
static hs_status grid_values(hs_plan_grid *g, const char *value, hs_err *err)
{
	char buf[256];
	snprintf(buf, sizeof buf, "%s", value);
	double lo, step, hi;
	char *c1 = strchr(buf, ':'), *c2 = c1 ? strchr(c1 + 1, ':') : NULL;
	if (c1 && c2) {
		*c1 = *c2 = '\0';
		if (hs_parse_double(trim(buf), &lo) || hs_parse_double(trim(c1 + 1), &step) ||
		    hs_parse_double(trim(c2 + 1), &hi) || !(step > 0) || hi < lo)
			return hs_fail(err, HS_ERR_INVALID,
				       "%s = %s: LO:STEP:HI needs numbers, STEP > 0, HI >= LO",
				       g->key, value);
		for (int k = 0;; k++) {
			double v = lo + k * step;
			if (v > hi + 1e-6 * step)
				break;
			if (g->n == HS_PLAN_MAX_VALUES)
				return hs_fail(err, HS_ERR_INVALID, "%s = %s: more than %d values",
					       g->key, value, HS_PLAN_MAX_VALUES);
			snprintf(g->value[g->n++], sizeof g->value[0], "%.10g", v);
		}
		return HS_OK;
	}
	for (char *save, *tok = strtok_r(buf, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		tok = trim(tok);
		if (has_control(tok))
			return hs_fail(err, HS_ERR_INVALID,
				       "%s = %s: a value holds a tab or another control character "
				       "(a run line's fields are tab-separated)",
				       g->key, value);
		if (!*tok || strlen(tok) >= sizeof g->value[0] || g->n == HS_PLAN_MAX_VALUES)
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "%s = %s: values must be non-empty, under %zu characters, at "
			    "most %d",
			    g->key, value, sizeof g->value[0], HS_PLAN_MAX_VALUES);
		snprintf(g->value[g->n++], sizeof g->value[0], "%s", tok);
	}
	return g->n ? HS_OK : hs_fail(err, HS_ERR_INVALID, "%s: no value", g->key);
}

/* "normal(MU, SIGMA)" or "uniform(LO, HI)", then maybe "* nominal". */
static hs_status draw_spec(hs_plan_draw *d, const char *value, hs_err *err)
{
	char buf[256], name[16];
	snprintf(buf, sizeof buf, "%s", value);
	char *open = strchr(buf, '('), *close = open ? strchr(open, ')') : NULL,
	     *comma = open ? strchr(open, ',') : NULL;
	if (!open || !close || !comma || comma > close || (size_t)(open - buf) >= sizeof name)
		goto bad;
	memcpy(name, buf, (size_t)(open - buf));
	name[open - buf] = '\0';
	*comma = *close = '\0';
	char *rest = trim(close + 1);
	if (!strcmp(trim(name), "normal"))
		d->kind = HS_DRAW_NORMAL;
	else if (!strcmp(trim(name), "uniform"))
		d->kind = HS_DRAW_UNIFORM;
	else
		goto bad;
	if (hs_parse_double(trim(open + 1), &d->a) || hs_parse_double(trim(comma + 1), &d->b))
		goto bad;
	if (*rest) {
		if (rest[0] != '*' || strcmp(trim(rest + 1), "nominal"))
			goto bad;
		d->nominal = true;
	}
	if (d->kind == HS_DRAW_NORMAL ? !(d->b >= 0) : !(d->b >= d->a))
		return hs_fail(err, HS_ERR_INVALID, "%s = %s: %s", d->key, value,
			       d->kind == HS_DRAW_NORMAL ? "SIGMA must be >= 0"
							 : "HI must be >= LO");
	return HS_OK;
bad:
	return hs_fail(err, HS_ERR_INVALID,
		       "%s = %s: must be normal(MU, SIGMA) or uniform(LO, HI), optionally "
		       "followed by * nominal",
		       d->key, value);
}

static hs_status on_plan_key(void *user, const char *section, const char *key, const char *value,
			     int *line, int section_line, hs_err *err)
{
	hs_plan *p = user;
	if (!key) {
		if (strcmp(section, "campaign") && strcmp(section, "grid") &&
		    strcmp(section, "draw"))
			return hs_fail(
			    err, HS_ERR_PARSE,
			    "[%s]: unknown section (expected [campaign], [grid], [draw])", section);
		return HS_OK;
	}
	(void)line;
	(void)section_line;
	if (!strcmp(section, "grid") || !strcmp(section, "draw")) {
		bool grid = !strcmp(section, "grid");
		if (has_control(key))
			return hs_fail(err, HS_ERR_INVALID,
				       "[%s] %s: a key holds a tab or another control character",
				       section, key);
		if ((grid ? p->n_grid : p->n_draw) == HS_PLAN_MAX_KEYS ||
		    strlen(key) >= sizeof p->grid[0].key)
			return hs_fail(err, HS_ERR_INVALID,
				       "[%s] %s: at most %d keys, of under %zu "
				       "characters",
				       section, key, HS_PLAN_MAX_KEYS, sizeof p->grid[0].key);
		for (int k = 0; k < p->n_grid; k++)
			if (!strcmp(p->grid[k].key, key))
				return hs_fail(err, HS_ERR_INVALID, "[%s] %s: given twice", section,
					       key);
		for (int k = 0; k < p->n_draw; k++)
			if (!strcmp(p->draw[k].key, key))
				return hs_fail(err, HS_ERR_INVALID, "[%s] %s: given twice", section,
					       key);
		if (grid) {
			hs_plan_grid *g = &p->grid[p->n_grid++];
			snprintf(g->key, sizeof g->key, "%s", key);
			return grid_values(g, value, err);
		}
		hs_plan_draw *d = &p->draw[p->n_draw++];
		snprintf(d->key, sizeof d->key, "%s", key);
		return draw_spec(d, value, err);
	}
	if (strcmp(section, "campaign"))
		return hs_fail(err, HS_ERR_PARSE, "%s = %s: outside [campaign], [grid] or [draw]",
			       key, value);
	uint64_t v;
	if (!strcmp(key, "seed")) {
		if (hs_parse_u64(value, UINT64_MAX, &p->seed))
			return hs_fail(err, HS_ERR_INVALID,
				       "seed = %s: a whole number 0..18446744073709551615", value);
	} else if (!strcmp(key, "draws")) {
		if (hs_parse_u64(value, HS_PLAN_MAX_RUNS, &v) || v < 1)
			return hs_fail(err, HS_ERR_INVALID, "draws = %s: a whole number 1..%d",
				       value, HS_PLAN_MAX_RUNS);
		p->draws = (unsigned)v;
	} else if (!strcmp(key, "run_timeout_s")) {
		if (hs_parse_double(value, &p->run_timeout_s) || !(p->run_timeout_s > 0) ||
		    p->run_timeout_s > 1e6)
			return hs_fail(err, HS_ERR_INVALID,
				       "run_timeout_s = %s: a number in (0, 1e6]", value);
	} else if (!strcmp(key, "scenarios")) {
		char buf[1024];
		snprintf(buf, sizeof buf, "%s", value);
		for (char *save, *tok = strtok_r(buf, ",", &save); tok;
		     tok = strtok_r(NULL, ",", &save)) {
			tok = trim(tok);
			if (has_control(tok))
				return hs_fail(
				    err, HS_ERR_INVALID,
				    "scenarios = %s: a name holds a tab or another control "
				    "character",
				    value);
			if (p->n_scenarios == HS_PLAN_MAX_SCENARIOS)
				return hs_fail(err, HS_ERR_INVALID, "scenarios: at most %d",
					       HS_PLAN_MAX_SCENARIOS);
			char *dst = p->scenario[p->n_scenarios++];
			if (tok[0] == '/')
				snprintf(dst, sizeof p->scenario[0], "%s", tok);
			else
				snprintf(dst, sizeof p->scenario[0], "%.250s/%.250s", p->dir, tok);
		}
	} else {
		return hs_fail(err, HS_ERR_PARSE,
			       "[campaign] %s = %s: unknown key (seed, draws, scenarios, "
			       "run_timeout_s)",
			       key, value);
	}
	return HS_OK;
}

hs_status hs_plan_load(const char *path, hs_plan *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	snprintf(out->path, sizeof out->path, "%s", path);
	char tmp[512];
	snprintf(tmp, sizeof tmp, "%s", path);
	snprintf(out->dir, sizeof out->dir, "%s", dirname(tmp));
	out->draws = 1;
	out->run_timeout_s = 120.0;
	hs_status st = hs_ini_parse_file(path, on_plan_key, out, err);
	if (st)
		return st;
	if (out->n_scenarios == 0)
		return hs_fail(err, HS_ERR_PARSE, "%s: [campaign] scenarios = ...: none given",
			       path);
	/* the product in a double: 8 keys of 64 values and 65536 draws is
	 * 2^64, which wraps a uint64_t to 0 runs */
	double runs = (double)out->n_scenarios * out->draws;
	for (int k = 0; k < out->n_grid; k++)
		runs *= out->grid[k].n;
	if (runs > HS_PLAN_MAX_RUNS)
		return hs_fail(err, HS_ERR_INVALID,
			       "%s: %d scenarios x %u draws x the grid's points is %.4g runs, more "
			       "than a campaign's %d: split it into several plans",
			       path, out->n_scenarios, out->draws, runs, HS_PLAN_MAX_RUNS);
	return HS_OK;
}

uint64_t hs_plan_count(const hs_plan *p)
{
	uint64_t n = (uint64_t)p->n_scenarios * p->draws;
	for (int k = 0; k < p->n_grid; k++)
		n *= (uint64_t)p->grid[k].n;
	return n;
}

static double gauss(uint64_t *s)
{
	double u1 = 1.0 - hs_rng_uniform(s), u2 = hs_rng_uniform(s); /* u1 in (0, 1] */
	return sqrt(-2.0 * log(u1)) * cos(HS_TWO_PI * u2);
}

void hs_plan_run(const hs_plan *p, uint64_t id, hs_run_line *out)
{
	memset(out, 0, sizeof *out);
	out->id = id;
	out->seed = hs_campaign_seed(p->seed, id);
	uint64_t points = 1;
	for (int k = 0; k < p->n_grid; k++)
		points *= (uint64_t)p->grid[k].n;
	uint64_t i = id - 1, per_scenario = points * p->draws;
	snprintf(out->scenario, sizeof out->scenario, "%s", p->scenario[i / per_scenario]);
	uint64_t gi = (i % per_scenario) / p->draws;
	/* mixed radix, the first key slowest */
	uint64_t div = points;
	for (int k = 0; k < p->n_grid; k++) {
		div /= (uint64_t)p->grid[k].n;
		snprintf(out->set[out->n_sets++], sizeof out->set[0], "%s=%s", p->grid[k].key,
			 p->grid[k].value[(gi / div) % (uint64_t)p->grid[k].n]);
	}
	for (int k = 0; k < p->n_draw; k++) {
		const hs_plan_draw *d = &p->draw[k];
		uint64_t s = hs_campaign_seed(out->seed, (uint64_t)k + 1); /* one stream a key */
		double v = d->kind == HS_DRAW_NORMAL ? d->a + d->b * gauss(&s)
						     : d->a + (d->b - d->a) * hs_rng_uniform(&s);
		snprintf(out->set[out->n_sets++], sizeof out->set[0], "%s=%s%.10g", d->key,
			 d->nominal ? "*" : "", v);
	}
}

bool hs_run_line_format(const hs_run_line *r, char *buf, size_t cap)
{
	int n = snprintf(buf, cap, "%" PRIu64 "\t%s\t%" PRIu64, r->id, r->scenario, r->seed);
	for (int k = 0; k < r->n_sets && n >= 0 && (size_t)n < cap; k++)
		n += snprintf(buf + n, cap - (size_t)n, "\t%s", r->set[k]);
	return n >= 0 && (size_t)n < cap;
}

hs_status hs_run_line_parse(const char *line, hs_run_line *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	char buf[4096];
	if (strlen(line) >= sizeof buf)
		return hs_fail(err, HS_ERR_PARSE, "run line: longer than %zu", sizeof buf - 1);
	snprintf(buf, sizeof buf, "%s", line);
	size_t len = strlen(buf); /* the line's end; any other control character is refused */
	if (len && buf[len - 1] == '\n')
		buf[--len] = '\0';
	if (len && buf[len - 1] == '\r')
		buf[--len] = '\0';
	char shown[64]; /* the line in messages, without its end */
	snprintf(shown, sizeof shown, "%.60s", buf);
	int field = 0;
	/* strsep, not strtok: two tabs are an empty field, refused, not one tab */
	for (char *rest = buf, *tok; (tok = strsep(&rest, "\t")) != NULL; field++) {
		if (!*tok || has_control(tok))
			return hs_fail(err, HS_ERR_PARSE,
				       "run line '%s': field %d is empty or holds a control "
				       "character",
				       shown, field + 1);
		if (field == 0 || field == 2) {
			uint64_t v;
			if (hs_parse_u64(tok, field ? HS_RUN_MAX_SEED : UINT64_MAX, &v) ||
			    (field == 0 && v == 0))
				return hs_fail(err, HS_ERR_PARSE, "run line '%s': %s '%s' (%s)",
					       shown, field ? "seed" : "id", tok,
					       field ? "digits alone, at most 1e18"
						     : "digits alone, 1 to 2^64 - 1");
			*(field ? &out->seed : &out->id) = v;
		} else if (field == 1) {
			if (strlen(tok) >= sizeof out->scenario)
				return hs_fail(err, HS_ERR_PARSE,
					       "run line '%s': the scenario's name is longer "
					       "than %zu",
					       shown, sizeof out->scenario - 1);
			snprintf(out->scenario, sizeof out->scenario, "%s", tok);
		} else {
			if (out->n_sets == HS_RUN_MAX_SETS || !strchr(tok, '=') ||
			    strlen(tok) >= sizeof out->set[0])
				return hs_fail(err, HS_ERR_PARSE,
					       "run line '%s': override '%s' (NAME=VALUE, at most "
					       "%d)",
					       shown, tok, HS_RUN_MAX_SETS);
			snprintf(out->set[out->n_sets++], sizeof out->set[0], "%s", tok);
		}
	}
	if (field < 3)
		return hs_fail(err, HS_ERR_PARSE, "run line '%s': needs ID, SCENARIO and SEED",
			       shown);
	return HS_OK;
}

void hs_wilson(uint64_t pass, uint64_t n, double z, double *lo, double *hi)
{
	if (n == 0) {
		*lo = 0.0;
		*hi = 1.0;
		return;
	}
	double p = (double)pass / (double)n, nn = (double)n, z2 = z * z;
	double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
	double half = z / (1 + z2 / nn) * sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
	*lo = fmax(0.0, centre - half);
	*hi = fmin(1.0, centre + half);
}
