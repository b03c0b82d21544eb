/* CSV reading on libcsv: the file is fed to the parser one line at a time
 * so that every field and row is known by its line number. */
#include <csv.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hs_csv.h"
#include "hs_parse.h"

typedef struct ctx {
	const char *path;
	int line;
	size_t field; /* fields seen in the current row */
	hs_csv *t;
	size_t cap_rows;
	hs_status st;
	hs_err *err;
} ctx;

static void fail(ctx *c, hs_status st, const char *fmt, const char *a, const char *b)
{
	if (c->st)
		return;
	c->st = st;
	char msg[400];
	snprintf(msg, sizeof msg, fmt, a, b);
	hs_fail(c->err, st, "%s:%d: %s", c->path, c->line, msg);
}

static void on_field(void *s, size_t len, void *data)
{
	ctx *c = data;
	hs_csv *t = c->t;
	if (c->st)
		return;
	char cell[128];
	if (len >= sizeof cell)
		len = sizeof cell - 1;
	memcpy(cell, s, len);
	cell[len] = '\0';
	if (!t->v) { /* the header row: collect the column names */
		char **names = realloc(t->names, (t->ncols + 1) * sizeof *names);
		if (!names) {
			fail(c, HS_ERR_NOMEM, "out of memory%s%s", "", "");
			return;
		}
		t->names = names;
		if (!(names[t->ncols] = strdup(cell))) {
			fail(c, HS_ERR_NOMEM, "out of memory%s%s", "", "");
			return;
		}
		t->ncols++;
		return;
	}
	if (c->field >= t->ncols) {
		c->field++;
		return; /* counted; reported at the row's end */
	}
	double v;
	if (hs_parse_double(cell, &v)) {
		fail(c, HS_ERR_PARSE, "column %s: '%s' is not a finite number", t->names[c->field],
		     cell);
		return;
	}
	t->v[t->nrows * t->ncols + c->field] = v;
	c->field++;
}

static void on_row(int term, void *data)
{
	(void)term;
	ctx *c = data;
	hs_csv *t = c->t;
	if (c->st)
		return;
	if (!t->v) { /* header finished: from now on rows hold numbers */
		if (t->ncols == 0) {
			fail(c, HS_ERR_PARSE, "empty header%s%s", "", "");
			return;
		}
		c->cap_rows = 1024;
		t->v = malloc(c->cap_rows * t->ncols * sizeof *t->v);
		t->line = malloc(c->cap_rows * sizeof *t->line);
		if (!t->v || !t->line)
			fail(c, HS_ERR_NOMEM, "out of memory%s%s", "", "");
		c->field = 0;
		return;
	}
	if (c->field != t->ncols) {
		char got[32], want[32];
		snprintf(got, sizeof got, "%zu", c->field);
		snprintf(want, sizeof want, "%zu", t->ncols);
		fail(c, HS_ERR_PARSE, "row has %s fields, the header has %s", got, want);
		return;
	}
	t->line[t->nrows] = c->line;
	t->nrows++;
	c->field = 0;
	if (t->nrows == c->cap_rows) {
		c->cap_rows *= 2;
		double *v = realloc(t->v, c->cap_rows * t->ncols * sizeof *v);
		if (v)
			t->v = v;
		int *l = realloc(t->line, c->cap_rows * sizeof *l);
		if (l)
			t->line = l;
		if (!v || !l)
			fail(c, HS_ERR_NOMEM, "out of memory%s%s", "", "");
	}
}

hs_status hs_csv_read(const char *path, hs_csv *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	FILE *f = fopen(path, "r");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "%s: %s", path, strerror(errno));
	struct csv_parser p;
	if (csv_init(&p, CSV_STRICT | CSV_APPEND_NULL) != 0) {
		fclose(f);
		return hs_fail(err, HS_ERR_NOMEM, "%s: csv parser init failed", path);
	}
	ctx c = {.path = path, .t = out, .err = err};
	char *buf = NULL;
	size_t cap = 0;
	ssize_t n;
	while (!c.st && (n = getline(&buf, &cap, f)) >= 0) {
		c.line++;
		size_t k = 0;
		while (k < (size_t)n &&
		       (buf[k] == ' ' || buf[k] == '\t' || buf[k] == '\r' || buf[k] == '\n'))
			k++;
		if (k == (size_t)n || buf[k] == '#')
			continue;
		if (csv_parse(&p, buf, (size_t)n, on_field, on_row, &c) != (size_t)n && !c.st)
			fail(&c, HS_ERR_PARSE, "malformed CSV: %s%s", csv_strerror(csv_error(&p)),
			     "");
	}
	if (!c.st)
		csv_fini(&p, on_field, on_row, &c);
	csv_free(&p);
	free(buf);
	fclose(f);
	if (!c.st && !out->v)
		hs_fail(err, c.st = HS_ERR_PARSE, "%s: no header row", path);
	if (c.st) {
		hs_csv_free(out);
		return c.st;
	}
	return HS_OK;
}

void hs_csv_free(hs_csv *t)
{
	for (size_t k = 0; t->names && k < t->ncols; k++)
		free(t->names[k]);
	free(t->names);
	free(t->v);
	free(t->line);
	memset(t, 0, sizeof *t);
}

int hs_csv_col(const hs_csv *t, const char *name)
{
	for (size_t k = 0; k < t->ncols; k++)
		if (strcmp(t->names[k], name) == 0)
			return (int)k;
	return -1;
}
