/* Strict number parsing, whole-file reads and mkdir -p, for every reader and writer. */
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "hs_parse.h"

hs_status hs_read_file(const char *path, char **out, hs_err *err)
{
	*out = NULL;
	struct stat sb;
	if (stat(path, &sb) == 0 && S_ISDIR(sb.st_mode))
		return hs_fail(err, HS_ERR_IO, "%s: is a directory, not a file", path);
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
	/* a text file holds no NUL: everything after one would go unread */
	const char *nul = memchr(buf, '\0', len);
	if (nul) {
		int line = 1;
		for (const char *p = buf; p < nul; p++)
			line += *p == '\n';
		free(buf);
		return hs_fail(err, HS_ERR_PARSE, "%s:%d: a NUL byte: not a text file", path, line);
	}
	buf[len] = '\0';
	*out = buf;
	return HS_OK;
}

hs_status hs_parse_double(const char *s, double *out)
{
	/* decimal only: strtod would also take leading white space and hex
	 * floats ("0x10", "0x1p-3"), which no config or control means */
	if (!(isdigit((unsigned char)*s) || *s == '-' || *s == '+' || *s == '.') ||
	    strpbrk(s, "xX"))
		return HS_ERR_PARSE;
	char *end;
	errno = 0;
	double v = strtod(s, &end);
	/* ERANGE with a tiny result is underflow to a subnormal: a fine value */
	if (end == s || *end != '\0' || !isfinite(v) || (errno == ERANGE && fabs(v) > 1.0))
		return HS_ERR_PARSE;
	/* -0 is 0: it passes every range check as 0 and writes back as "0" */
	*out = v == 0.0 ? 0.0 : v;
	return HS_OK;
}

hs_status hs_parse_u64(const char *s, uint64_t max, uint64_t *out)
{
	/* digits only: strtoull would take white space and a sign ("+3", " 4",
	 * "-1" as 2^64 - 1), and clamps an overflow to 2^64 - 1 */
	if (!isdigit((unsigned char)*s))
		return HS_ERR_PARSE;
	char *end;
	errno = 0;
	unsigned long long v = strtoull(s, &end, 10);
	if (*end != '\0' || errno == ERANGE || v > max)
		return HS_ERR_PARSE;
	*out = (uint64_t)v;
	return HS_OK;
}

hs_status hs_parse_uint(const char *s, unsigned long max, unsigned long *out)
{
	uint64_t v;
	if (hs_parse_u64(s, max, &v))
		return HS_ERR_PARSE;
	*out = (unsigned long)v;
	return HS_OK;
}

bool hs_exe_dir(char *dir, size_t len)
{
	char path[PATH_MAX];
	ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
	if (n <= 0)
		return false;
	path[n] = '\0';
	char *slash = strrchr(path, '/');
	if (!slash)
		return false;
	*slash = '\0';
	snprintf(dir, len, "%s", path);
	return true;
}

bool hs_mkdir_p(const char *path, unsigned mode)
{
	char p[PATH_MAX];
	if (snprintf(p, sizeof p, "%s", path) >= (int)sizeof p) {
		errno = ENAMETOOLONG;
		return false;
	}
	for (char *c = p + 1; *c; c++) {
		if (*c != '/')
			continue;
		*c = '\0';
		if (mkdir(p, (mode_t)mode) != 0 && errno != EEXIST)
			return false;
		*c = '/';
	}
	return mkdir(p, (mode_t)mode) == 0 || errno == EEXIST;
}

bool hs_ends_with(const char *s, const char *suffix)
{
	size_t n = strlen(s), k = strlen(suffix);
	return n >= k && strcmp(s + n - k, suffix) == 0;
}
