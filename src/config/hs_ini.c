/* libinih with line numbers: inih reads through our reader, which counts
 * the newlines it hands out, so the handler knows the current line. */
#include <errno.h>
#include <ini.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
	const char *c = str;
	while (*c == ' ' || *c == '\t')
		c++;
	if (*c == '[')
		r->section_line = r->line;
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
	reader r = {.pos = text, .next_line = 1, .line = 1, .name = name, .h = h, .user = user,
		    .st = HS_OK, .err = err};
	int rc = ini_parse_stream(read_line, &r, on_key, &r);
	if (r.st != HS_OK)
		return r.st;
	if (rc > 0)
		return hs_fail(err, HS_ERR_PARSE,
			       "%s:%d: syntax error: expected '[section]' or 'key = value'", name, rc);
	if (rc < 0)
		return hs_fail(err, HS_ERR_NOMEM, "%s: parser could not allocate", name);
	return HS_OK;
}

hs_status hs_read_file(const char *path, char **out, hs_err *err)
{
	*out = NULL;
	FILE *f = fopen(path, "rb");
	if (!f)
		return hs_fail(err, HS_ERR_IO, "%s: %s", path, strerror(errno));
	size_t cap = 4096, len = 0;
	char *buf = malloc(cap);
	while (buf) {
		len += fread(buf + len, 1, cap - len - 1, f);
		if (len < cap - 1)
			break;
		char *bigger = realloc(buf, cap * 2);
		if (!bigger) {
			free(buf);
			buf = NULL;
			break;
		}
		buf = bigger;
		cap *= 2;
	}
	int failed = ferror(f);
	fclose(f);
	if (!buf)
		return hs_fail(err, HS_ERR_NOMEM, "%s: out of memory", path);
	if (failed) {
		free(buf);
		return hs_fail(err, HS_ERR_IO, "%s: read error", path);
	}
	buf[len] = '\0';
	*out = buf;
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

hs_status hs_parse_double(const char *s, double *out)
{
	char *end;
	errno = 0;
	double v = strtod(s, &end);
	/* ERANGE with a tiny result is underflow to a subnormal: a fine value */
	if (end == s || *end != '\0' || !isfinite(v) || (errno == ERANGE && fabs(v) > 1.0))
		return HS_ERR_PARSE;
	*out = v;
	return HS_OK;
}

hs_status hs_parse_uint(const char *s, unsigned long max, unsigned long *out)
{
	char *end;
	errno = 0;
	if (*s == '-' || *s == '+' || *s == '\0')
		return HS_ERR_PARSE;
	unsigned long v = strtoul(s, &end, 10);
	if (*end != '\0' || errno == ERANGE || v > max)
		return HS_ERR_PARSE;
	*out = v;
	return HS_OK;
}
