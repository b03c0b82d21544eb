/* libinih with line numbers: inih reads through our reader, which counts
 * the newlines it hands out, so the handler knows the current line. */
#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/hs_parse.h"
#include "hs_ini.h"

typedef struct reader {
	const char *pos;
	int next_line; /* line number of the text at pos */
	int line;      /* line of the chunk inih is looking at */
	int section_line;
	const char *name;
	hs_ini_handler h;
	void *user;
	hs_status st;
	hs_err *err;
} reader;

/* The syntax gate: before libinih sees the text, every line must be
 * blank, a comment, "[name]" (a comment may follow) or "key = value" at
 * the start of the line. Refused, with the line: lines over
 * HS_INI_MAX_LINE (libinih would cut them into pieces), an indented line
 * (libinih would glue it onto the previous value), "key : value", text
 * after a section header, and a line with no "=". */
static hs_status check_syntax(const char *text, const char *name, hs_err *err)
{
	int ln = 0;
	for (const char *p = text; *p;) {
		ln++;
		const char *nl = strchr(p, '\n');
		size_t n = nl ? (size_t)(nl - p) : strlen(p);
		size_t len = n > 0 && p[n - 1] == '\r' ? n - 1 : n;
		if (len > HS_INI_MAX_LINE)
			return hs_fail(err, HS_ERR_PARSE,
				       "%s:%d: the line is %zu characters long: at most %d", name,
				       ln, len, HS_INI_MAX_LINE);
		size_t i = 0;
		while (i < len && (p[i] == ' ' || p[i] == '\t'))
			i++;
		if (i == len || p[i] == ';' || p[i] == '#') {
			/* blank or a comment */
		} else if (i > 0) {
			return hs_fail(err, HS_ERR_PARSE,
				       "%s:%d: an indented line: continuation lines are not "
				       "supported; write 'key = value' at the start of a line",
				       name, ln);
		} else if (p[0] == '[') {
			const char *close = memchr(p, ']', len);
			if (!close || close == p + 1)
				return hs_fail(err, HS_ERR_PARSE, "%s:%d: expected '[name]'", name,
					       ln);
			const char *q = close + 1;
			while (q < p + len && (*q == ' ' || *q == '\t'))
				q++;
			if (q < p + len && *q != ';' && *q != '#')
				return hs_fail(err, HS_ERR_PARSE,
					       "%s:%d: text after the section header: '%.*s'", name,
					       ln, (int)(p + len - q), q);
		} else {
			const char *eq = memchr(p, '=', len), *colon = memchr(p, ':', len);
			if (!eq || (colon && colon < eq))
				return hs_fail(err, HS_ERR_PARSE, "%s:%d: expected 'key = value'%s",
					       name, ln,
					       colon && (!eq || colon < eq)
						   ? " ('key : value' is not accepted)"
						   : "");
		}
		p = nl ? nl + 1 : p + n;
	}
	return HS_OK;
}

static char *read_line(char *str, int num, void *stream)
{
	reader *r = stream;
	if (*r->pos == '\0')
		return NULL;
	r->line = r->next_line;
	int n = 0;
	while (n < num - 1 && r->pos[n] != '\0') {
		str[n] = r->pos[n];
		if (r->pos[n++] == '\n') {
			r->next_line++;
			break;
		}
	}
	str[n] = '\0';
	r->pos += n;
	if (str[0] == '[') { /* tell the handler of every section, keys or not */
		r->section_line = r->line;
		char sec[HS_INI_MAX_LINE + 1];
		const char *close = strchr(str, ']');
		size_t l = close ? (size_t)(close - str - 1) : 0;
		memcpy(sec, str + 1, l);
		sec[l] = '\0';
		int line = r->line;
		hs_err e;
		if (r->st == HS_OK) {
			hs_status st = r->h(r->user, sec, NULL, NULL, &line, r->line, &e);
			if (st != HS_OK) {
				r->st = st;
				hs_fail(r->err, st, "%s:%d: %s", r->name, line, e.msg);
			}
		}
	}
	return str;
}

static int on_key(void *user, const char *section, const char *key, const char *value)
{
	reader *r = user;
	if (r->st != HS_OK)
		return 1; /* report the first error only */
	hs_err e;
	int line = r->line;
	hs_status st = r->h(r->user, section, key, value, &line, r->section_line, &e);
	if (st != HS_OK) {
		r->st = st;
		hs_fail(r->err, st, "%s:%d: %s", r->name, line, e.msg);
	}
	return 1;
}

hs_status hs_ini_parse_string(const char *text, const char *name, hs_ini_handler h, void *user,
			      hs_err *err)
{
	hs_status gate = check_syntax(text, name, err);
	if (gate)
		return gate;
	reader r = {.pos = text,
		    .next_line = 1,
		    .line = 1,
		    .name = name,
		    .h = h,
		    .user = user,
		    .st = HS_OK,
		    .err = err};
	int rc = ini_parse_stream(read_line, &r, on_key, &r);
	if (r.st != HS_OK)
		return r.st;
	if (rc > 0)
		return hs_fail(err, HS_ERR_PARSE,
			       "%s:%d: syntax error: expected '[section]' or 'key = value'", name,
			       rc);
	if (rc < 0)
		return hs_fail(err, HS_ERR_NOMEM, "%s: parser could not allocate", name);
	return HS_OK;
}

hs_status hs_ini_parse_file(const char *path, hs_ini_handler h, void *user, hs_err *err)
{
	char *text;
	hs_status st = hs_read_file(path, &text, err);
	if (st)
		return st;
	st = hs_ini_parse_string(text, path, h, user, err);
	free(text);
	return st;
}

/* ---- the key table ---- */

hs_status hs_ini_table_add(void *user, const char *section, const char *key, const char *value,
			   int *line, int section_line, hs_err *err)
{
	hs_ini_table *t = user;
	if (!key) {
		key = "";
		value = "";
	}
	if (strlen(section) >= sizeof t->kv[0].section || strlen(key) >= sizeof t->kv[0].key)
		return hs_fail(err, HS_ERR_PARSE,
			       "[%.40s] %.40s: a name longer than %zu characters", section, key,
			       strlen(section) >= sizeof t->kv[0].section
				   ? sizeof t->kv[0].section - 1
				   : sizeof t->kv[0].key - 1);
	if (strlen(value) >= sizeof t->kv[0].value)
		return hs_fail(err, HS_ERR_PARSE, "[%s] %s: a value longer than %zu characters",
			       section, key, sizeof t->kv[0].value - 1);
	for (int k = 0; k < t->n; k++)
		if (!strcmp(t->kv[k].section, section) && !strcmp(t->kv[k].key, key))
			return key[0] ? hs_fail(err, HS_ERR_PARSE,
						"[%s] %s: given twice (first on line %d)", section,
						key, t->kv[k].line)
				      : hs_fail(err, HS_ERR_PARSE,
						"[%s]: section given twice (first on line %d)",
						section, t->kv[k].line);
	if (t->n == t->cap) {
		int cap = t->cap ? 2 * t->cap : 64;
		hs_ini_kv *p = realloc(t->kv, (size_t)cap * sizeof *p);
		if (!p)
			return hs_fail(err, HS_ERR_NOMEM, "out of memory");
		t->kv = p;
		t->cap = cap;
	}
	hs_ini_kv *e = &t->kv[t->n++];
	snprintf(e->section, sizeof e->section, "%s", section);
	snprintf(e->key, sizeof e->key, "%s", key);
	snprintf(e->value, sizeof e->value, "%s", value);
	e->line = *line;
	e->section_line = section_line;
	e->used = key[0] == '\0'; /* the header entry needs no reader */
	return HS_OK;
}

hs_ini_kv *hs_ini_table_find(hs_ini_table *t, const char *section, const char *key)
{
	for (int k = 0; k < t->n; k++)
		if (!strcmp(t->kv[k].section, section) && !strcmp(t->kv[k].key, key)) {
			t->kv[k].used = true;
			return &t->kv[k];
		}
	return NULL;
}

int hs_ini_table_section_line(const hs_ini_table *t, const char *section)
{
	for (int k = 0; k < t->n; k++)
		if (!strcmp(t->kv[k].section, section))
			return t->kv[k].section_line;
	return 0;
}

void hs_ini_table_free(hs_ini_table *t)
{
	free(t->kv);
	t->kv = NULL;
	t->n = t->cap = 0;
}
