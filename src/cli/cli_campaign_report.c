/* hilsim campaign report: OUT's runs.tsv and every OUT/ID/result.json into
 * OUT/report/: junit.xml (each run a case, named by its id and overrides),
 * summary.md (pass rates with Wilson 95 % intervals per scenario, fault
 * kind and parameter; the failing runs with the command that re-runs
 * each), and plots of the pass rate against each swept parameter (a heat
 * map for a two-dimensional grid). */
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "hilsim/campaign.h"
#include "hilsim/junit.h"
#include "hilsim/run_result.h"

#define Z95 1.959963984540054 /* the normal 97.5 % quantile */

typedef struct row {
	hs_run_line line;
	bool found; /* a whole result of the run's own (a damaged one is none) */
	hs_run_result res;
} row;

static void read_result(const char *out, row *r)
{
	char why[256];
	hs_run_result_state st = hs_run_result_read(out, &r->line, &r->res, why, sizeof why);
	r->found = st == HS_RUN_RESULT_OK;
	if (st == HS_RUN_RESULT_DAMAGED)
		snprintf(r->res.why, sizeof r->res.why, "result.json damaged: %s", why);
}

static bool passed(const row *r)
{
	return r->found && !strcmp(r->res.status, "pass");
}

/* Inconclusive (host): the host lost the time, the run says nothing of the
 * ECU. Counted apart, and left out of every rate and its interval. */
static bool inconclusive(const row *r)
{
	return r->found && !strcmp(r->res.status, "inconclusive");
}

/* One table line: label, passed/n, rate, interval. */
static void rate_line(FILE *f, const char *label, uint64_t pass, uint64_t n)
{
	double lo, hi;
	hs_wilson(pass, n, Z95, &lo, &hi);
	fprintf(f, "| %s | %" PRIu64 " / %" PRIu64 " | %.1f %% | %.1f to %.1f %% |\n", label, pass,
		n, n ? 100.0 * (double)pass / (double)n : 0.0, 100.0 * lo, 100.0 * hi);
}

static void table_head(FILE *f, const char *what)
{
	fprintf(f, "\n| %s | passed | rate | Wilson 95 %% |\n|---|---:|---:|---|\n", what);
}

/* The value of override `key` in r ("" if none). */
static const char *set_value(const row *r, const char *key)
{
	size_t n = strlen(key);
	for (int k = 0; k < r->line.n_sets; k++)
		if (!strncmp(r->line.set[k], key, n) && r->line.set[k][n] == '=')
			return r->line.set[k] + n + 1;
	return "";
}

static int cmp_str(const void *a, const void *b)
{
	double x, y;
	char *ea, *eb;
	x = strtod(*(char *const *)a + (**(char *const *)a == '*'), &ea);
	y = strtod(*(char *const *)b + (**(char *const *)b == '*'), &eb);
	if (!*ea && !*eb)
		return (x > y) - (x < y);
	return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Distinct values of key over the rows, sorted (numbers by value). */
static size_t distinct(const row *rows, size_t n, const char *key, const char **vals, size_t cap)
{
	size_t m = 0;
	for (size_t k = 0; k < n; k++) {
		const char *v = set_value(&rows[k], key);
		size_t j = 0;
		while (j < m && strcmp(vals[j], v))
			j++;
		if (j == m && m < cap)
			vals[m++] = v;
	}
	qsort(vals, m, sizeof *vals, cmp_str);
	return m;
}

static bool all_numeric(const char **vals, size_t m)
{
	for (size_t j = 0; j < m; j++) {
		char *end;
		strtod(vals[j] + (*vals[j] == '*'), &end);
		if (*end || !*vals[j])
			return false;
	}
	return true;
}

static double num(const char *v)
{
	return strtod(v + (*v == '*'), NULL);
}

/* A key's axis label: the key, and "(factor of nominal)" when its values
 * are factors (*0.8, *1.2: a plan's scaled parameters). */
static void gp_key_label(FILE *g, const char *key, const char *first_value)
{
	char label[192];
	snprintf(label, sizeof label, "%s%s", key,
		 first_value && *first_value == '*' ? " (factor of nominal)" : "");
	hs_cli_gp_str(g, label);
}

/* The gnuplot script DAT.gp (name into gp) that draws DAT.png at size:
 * opened, the terminal and output written (plain text: a key such as
 * motor.R_ohm is no subscript), a margin around the points so that those
 * at the ends keep their bars, x label the key's; NULL if it cannot be
 * written. */
static FILE *gp_begin(const char *dat, const char *size, const char *xkey, const char *xfirst,
		      char *gp, size_t cap)
{
	snprintf(gp, cap, "%s.gp", dat);
	FILE *g = fopen(gp, "w");
	if (!g)
		return NULL;
	fprintf(g, "set terminal pngcairo noenhanced size %s font ',10'\nset output ", size);
	hs_cli_gp_str(g, dat);
	fprintf(g, ".'.png'\nset offsets graph 0.05, graph 0.05, 0, 0\nset xlabel ");
	gp_key_label(g, xkey, xfirst);
	fprintf(g, "\n");
	return g;
}

/* Per value of a key (at most 12 distinct), else in 5 equal bins of its
 * numeric range (random draws); with a plot of the pass rate. */
static void by_parameter(FILE *md, const char *out, const row *rows, size_t n, const char *key)
{
	const char *vals[4096];
	size_t m = distinct(rows, n, key, vals, 4096);
	table_head(md, key);
	char dat[PATH_MAX], gp[PATH_MAX + 8], safe[128];
	size_t k = 0;
	for (const char *c = key; *c && k + 1 < sizeof safe; c++)
		safe[k++] = (*c == '/' || *c == ' ') ? '_' : *c;
	safe[k] = '\0';
	snprintf(dat, sizeof dat, "%s/report/pass-%s.dat", out, safe);
	FILE *d = fopen(dat, "w");
	bool numeric = all_numeric(vals, m);
	size_t bins = m <= 12 ? m : 5;
	double lo_v = m ? num(vals[0]) : 0, hi_v = m ? num(vals[m - 1]) : 0;
	for (size_t b = 0; b < bins; b++) {
		uint64_t pass = 0, cnt = 0;
		double b0 = lo_v + (hi_v - lo_v) * (double)b / (double)bins,
		       b1 = lo_v + (hi_v - lo_v) * (double)(b + 1) / (double)bins;
		for (size_t r = 0; r < n; r++) {
			const char *v = set_value(&rows[r], key);
			bool in = m <= 12
				      ? !strcmp(v, vals[b])
				      : numeric && num(v) >= b0 && (num(v) < b1 || b + 1 == bins);
			cnt += in && !inconclusive(&rows[r]);
			pass += in && passed(&rows[r]);
		}
		char label[96];
		if (m <= 12)
			snprintf(label, sizeof label, "%s", vals[b][0] ? vals[b] : "(unset)");
		else
			snprintf(label, sizeof label, "%s%.4g to %.4g", *vals[0] == '*' ? "*" : "",
				 b0, b1);
		rate_line(md, label, pass, cnt);
		double wl, wh;
		hs_wilson(pass, cnt, Z95, &wl, &wh);
		if (d && numeric && cnt)
			fprintf(d, "%.10g %.6f %.6f %.6f\n",
				m <= 12 ? num(vals[b]) : 0.5 * (b0 + b1),
				100.0 * (double)pass / (double)cnt, 100.0 * wl, 100.0 * wh);
	}
	if (d)
		fclose(d);
	if (!numeric || m < 2)
		return;
	FILE *g = gp_begin(dat, "800,500", key, m ? vals[0] : NULL, gp, sizeof gp);
	if (!g)
		return;
	fprintf(g, "set ylabel 'pass rate (%%)'\nset yrange [0:105]\nset grid\nplot ");
	hs_cli_gp_str(g, dat);
	fprintf(g, " using 1:2:3:4 with yerrorlines title 'pass rate, Wilson 95 %% interval'\n");
	fclose(g);
	if (hs_cli_gnuplot(gp))
		fprintf(md, "\n![pass rate against %s](pass-%s.dat.png)\n", key, safe);
}

/* Two keys with a few numeric values each: the pass rate on their grid. */
static void heat_map(FILE *md, const char *out, const row *rows, size_t n, const char *kx,
		     const char *ky)
{
	const char *xs[16], *ys[16];
	size_t mx = distinct(rows, n, kx, xs, 16), my = distinct(rows, n, ky, ys, 16);
	if (mx < 2 || my < 2 || mx > 12 || my > 12)
		return;
	char dat[PATH_MAX], gp[PATH_MAX + 8];
	snprintf(dat, sizeof dat, "%s/report/heat.dat", out);
	FILE *d = fopen(dat, "w");
	if (!d)
		return;
	for (size_t i = 0; i < mx; i++)
		for (size_t j = 0; j < my; j++) {
			uint64_t pass = 0, cnt = 0;
			for (size_t r = 0; r < n; r++)
				if (!strcmp(set_value(&rows[r], kx), xs[i]) &&
				    !strcmp(set_value(&rows[r], ky), ys[j])) {
					cnt += !inconclusive(&rows[r]);
					pass += passed(&rows[r]);
				}
			if (cnt)
				fprintf(d, "%.10g %.10g %.3f\n", num(xs[i]), num(ys[j]),
					100.0 * (double)pass / (double)cnt);
		}
	fclose(d);
	FILE *g = gp_begin(dat, "800,600", kx, xs[0], gp, sizeof gp);
	if (!g)
		return;
	fprintf(g, "set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05\nset ylabel ");
	gp_key_label(g, ky, ys[0]);
	fprintf(g, "\nset cblabel 'pass rate (%%)'\nset cbrange [0:100]\nset view map\n"
		   "set palette defined (0 'red', 50 'yellow', 100 'green')\nsplot ");
	hs_cli_gp_str(g, dat);
	fprintf(g, " using 1:2:3 with points pt 5 ps 5 palette notitle\n");
	fclose(g);
	if (hs_cli_gnuplot(gp))
		fprintf(md, "\n![pass rate on the %s x %s grid](heat.dat.png)\n", kx, ky);
}

/* runs.tsv's lines, each with its result.json (if any). */
static int read_rows(const char *out, const char *path, FILE *f, row **rows_out, size_t *n_out)
{
	char line[4096];
	row *rows = NULL;
	size_t n = 0, cap = 0;
	int lineno = 0;
	while (fgets(line, sizeof line, f)) {
		lineno++;
		if (n == cap) {
			cap = cap ? 2 * cap : 256;
			row *p = realloc(rows, cap * sizeof *p);
			if (!p) {
				fprintf(stderr, "hilsim campaign report: %s:%d: out of memory\n",
					path, lineno);
				free(rows);
				return HS_EXIT_FAIL;
			}
			rows = p;
		}
		memset(&rows[n], 0, sizeof rows[n]);
		hs_err e;
		if (hs_run_line_parse(line, &rows[n].line, &e)) {
			fprintf(stderr, "hilsim campaign report: %s:%d: %s\n", path, lineno, e.msg);
			free(rows);
			return HS_EXIT_USAGE;
		}
		read_result(out, &rows[n]);
		n++;
	}
	*rows_out = rows;
	*n_out = n;
	return HS_EXIT_OK;
}

/* The merged JUnit (each run a case) into path; the counts of runs
 * that passed, had no result and broke. */
static int write_junit(const char *path, const row *rows, size_t n, uint64_t *pass_out,
		       uint64_t *missing_out, uint64_t *broke_out)
{
	hs_junit j = {0};
	uint64_t pass = 0, missing = 0, broke = 0;
	for (size_t k = 0; k < n; k++) {
		const row *r = &rows[k];
		char name[256];
		int w = snprintf(name, sizeof name, "%" PRIu64, r->line.id);
		for (int s = 0; s < r->line.n_sets && w > 0 && (size_t)w < sizeof name; s++)
			w += snprintf(name + w, sizeof name - (size_t)w, " %s", r->line.set[s]);
		bool err =
		    !r->found || (strcmp(r->res.status, "pass") && strcmp(r->res.status, "fail"));
		hs_junit_add(&j, r->found ? r->res.name : "?", name,
			     !r->found         ? "missing"
			     : inconclusive(r) ? "host-timing"
					       : r->res.status,
			     passed(r), err && !passed(r),
			     r->found        ? (passed(r)         ? r->res.command
						: inconclusive(r) ? r->res.error
								  : r->res.why)
			     : r->res.why[0] ? r->res.why
					     : "no result.json",
			     r->res.seconds);
		pass += passed(r);
		missing += !r->found;
		broke += r->found && err && !inconclusive(r);
	}
	hs_err jerr;
	int rc = HS_EXIT_OK;
	if (hs_junit_write(path, &j, &jerr)) {
		fprintf(stderr, "hilsim: %s\n", jerr.msg);
		rc = HS_EXIT_FAIL;
	}
	free(j.r);
	*pass_out = pass;
	*missing_out = missing;
	*broke_out = broke;
	return rc;
}

/* The pass rates per scenario and per fault kind. */
static void by_scenario_and_fault(FILE *md, const row *rows, size_t n)
{
	table_head(md, "scenario");
	for (size_t k = 0; k < n; k++) {
		bool seen = false;
		for (size_t i = 0; i < k && !seen; i++)
			seen = !strcmp(rows[i].res.name, rows[k].res.name);
		if (seen)
			continue;
		uint64_t p = 0, c = 0;
		for (size_t i = 0; i < n; i++)
			if (!strcmp(rows[i].res.name, rows[k].res.name)) {
				c += !inconclusive(&rows[i]);
				p += passed(&rows[i]);
			}
		rate_line(md, rows[k].res.name[0] ? rows[k].res.name : "?", p, c);
	}
	table_head(md, "fault kind");
	for (size_t k = 0; k < n; k++) {
		char kinds[256];
		snprintf(kinds, sizeof kinds, "%s", rows[k].res.faults);
		for (char *save, *kind = strtok_r(kinds, ",", &save); kind;
		     kind = strtok_r(NULL, ",", &save)) {
			bool seen = false;
			for (size_t i = 0; i < k && !seen; i++)
				seen = strstr(rows[i].res.faults, kind) != NULL;
			if (seen)
				continue;
			uint64_t p = 0, c = 0;
			for (size_t i = 0; i < n; i++)
				if (strstr(rows[i].res.faults, kind)) {
					c += !inconclusive(&rows[i]);
					p += passed(&rows[i]);
				}
			rate_line(md, kind, p, c);
		}
	}
}

/* Each run that did not pass, with why and the command that reruns it. */
static void failing_runs(FILE *md, const row *rows, size_t n)
{
	fprintf(md, "\n## Failing runs\n\n");
	uint64_t shown = 0;
	for (size_t k = 0; k < n; k++) {
		if (passed(&rows[k]))
			continue;
		shown++;
		fprintf(md, "- run %" PRIu64 " (%s, %s): %s\n  `%s`\n", rows[k].line.id,
			rows[k].res.name[0] ? rows[k].res.name : "?",
			rows[k].found ? rows[k].res.status : "missing",
			inconclusive(&rows[k]) ? rows[k].res.error
			: rows[k].res.why[0]   ? rows[k].res.why
					       : "-",
			rows[k].res.command[0] ? rows[k].res.command : "(no result.json)");
	}
	if (!shown)
		fprintf(md, "none\n");
}

int campaign_report(const char *out)
{
	char path[PATH_MAX + 32];
	snprintf(path, sizeof path, "%s/runs.tsv", out);
	FILE *f = fopen(path, "r");
	if (!f) {
		fprintf(stderr, "hilsim campaign report: %s: %s\n", path, strerror(errno));
		return HS_EXIT_USAGE;
	}
	row *rows = NULL;
	size_t n = 0;
	int read_rc = read_rows(out, path, f, &rows, &n);
	fclose(f);
	if (read_rc)
		return read_rc;
	snprintf(path, sizeof path, "%s/report", out);
	mkdir(path, 0755);

	/* the merged JUnit: each run a case */
	uint64_t pass, missing, broke;
	snprintf(path, sizeof path, "%s/report/junit.xml", out);
	int rc = write_junit(path, rows, n, &pass, &missing, &broke);

	snprintf(path, sizeof path, "%s/report/summary.md", out);
	FILE *md = fopen(path, "w");
	if (!md) {
		fprintf(stderr, "hilsim campaign report: %s: %s\n", path, strerror(errno));
		free(rows);
		return HS_EXIT_FAIL;
	}
	uint64_t incon = 0;
	for (size_t k = 0; k < n; k++)
		incon += inconclusive(&rows[k]);
	uint64_t failed = (uint64_t)n - pass - broke - missing - incon;
	fprintf(md,
		"# Campaign %s\n\n%zu runs: %" PRIu64 " passed, %" PRIu64 " failed, %" PRIu64
		" inconclusive (host), %" PRIu64 " broke (error, timeout or crash), %" PRIu64
		" without a result.\n",
		out, n, pass, failed, incon, broke, missing);
	if (incon)
		fprintf(md,
			"\nThe %" PRIu64 " inconclusive runs are left out of every rate below: "
			"their host did not keep time, so they say nothing of the ECU. "
			"`hilsim campaign run --rerun inconclusive` runs them again.\n",
			incon);
	table_head(md, "all runs");
	rate_line(md, "all", pass, (uint64_t)n - incon);
	by_scenario_and_fault(md, rows, n);
	/* per parameter: the override keys of the first run */
	if (n) {
		const hs_run_line *l0 = &rows[0].line;
		for (int s = 0; s < l0->n_sets; s++) {
			char key[128];
			snprintf(key, sizeof key, "%.*s", (int)strcspn(l0->set[s], "="),
				 l0->set[s]);
			by_parameter(md, out, rows, n, key);
		}
		/* the heat map: the first two keys that vary (a one-value grid
		 * key is a fixed override, not an axis) */
		char keys[2][128];
		int nk = 0;
		for (int s2 = 0; s2 < l0->n_sets && nk < 2; s2++) {
			snprintf(keys[nk], sizeof keys[0], "%.*s", (int)strcspn(l0->set[s2], "="),
				 l0->set[s2]);
			const char *vals[16];
			size_t m = distinct(rows, n, keys[nk], vals, 16);
			nk += m >= 2 && all_numeric(vals, m);
		}
		if (nk == 2)
			heat_map(md, out, rows, n, keys[0], keys[1]);
	}
	failing_runs(md, rows, n);
	fclose(md);
	printf("hilsim campaign: %zu runs: %" PRIu64 " passed, %" PRIu64 " failed, %" PRIu64
	       " inconclusive (host), %" PRIu64 " broke, %" PRIu64
	       " without a result; %s/report/summary.md, junit.xml\n",
	       n, pass, failed, incon, broke, missing, out);
	free(rows);
	return rc != HS_EXIT_OK    ? rc
	       : pass == n         ? HS_EXIT_OK
	       : pass + incon == n ? HS_EXIT_INCONCLUSIVE
				   : HS_EXIT_FAIL;
}
