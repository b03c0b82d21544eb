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
