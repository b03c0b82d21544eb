#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include <libgen.h>
#include <limits.h>
#include <unistd.h>

#include "../util/hs_csv.h"
#include "cli.h"

bool hs_opt_double(const char *cmd, const char *flag, const char *s, double lo, double hi,
		   double *out)
{
	char *end;
	errno = 0;
	double v = strtod(s, &end);
	if (end == s || *end != '\0' || !isfinite(v) || errno == ERANGE) {
		fprintf(stderr, "hilsim %s: %s '%s': not a finite number\n", cmd, flag, s);
		return false;
	}
	if (v < lo || v > hi) {
		fprintf(stderr, "hilsim %s: %s %s: must be within [%g, %g]\n", cmd, flag, s, lo, hi);
		return false;
	}
	*out = v;
	return true;
}

bool hs_opt_u64(const char *cmd, const char *flag, const char *s, uint64_t lo, uint64_t hi,
		uint64_t *out)
{
	char *end;
	errno = 0;
	unsigned long long v = strtoull(s, &end, 10);
	if (end == s || *end != '\0' || errno == ERANGE || *s == '-') {
		fprintf(stderr, "hilsim %s: %s '%s': not a whole number\n", cmd, flag, s);
		return false;
	}
	if (v < lo || v > hi) {
		fprintf(stderr, "hilsim %s: %s %s: must be within [%" PRIu64 ", %" PRIu64 "]\n", cmd,
			flag, s, lo, hi);
		return false;
	}
	*out = v;
	return true;
}

int hs_usage_error(const char *cmd)
{
	fprintf(stderr, "hilsim %s: try 'hilsim %s --help'\n", cmd, cmd);
	return HS_EXIT_USAGE;
}

double hs_now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

double hs_cli_ecu_offset(const char *path, double *end_s)
{
	hs_csv t;
	hs_err err;
	*end_s = 0.0;
	if (hs_csv_read(path, &t, &err)) {
		fprintf(stderr, "hilsim: %s\n", err.msg);
		return 0.0;
	}
	int ct = hs_csv_col(&t, "t_s"), cs = hs_csv_col(&t, "sim_t_s");
	double *d = malloc((t.nrows + 1) * sizeof *d);
	size_t n = 0;
	for (size_t r = 0; d && ct >= 0 && cs >= 0 && r < t.nrows; r++)
		if (hs_csv_at(&t, r, (size_t)cs) >= 0.0)
			d[n++] = hs_csv_at(&t, r, (size_t)cs) - hs_csv_at(&t, r, (size_t)ct);
	*end_s = t.nrows && ct >= 0 ? hs_csv_at(&t, t.nrows - 1, (size_t)ct) : 0.0;
	qsort(d, n, sizeof *d, cmp_d);
	double off = n ? d[n / 2] : 0.0;
	free(d);
	hs_csv_free(&t);
	return off;
}

bool hs_cli_exe_dir(char *dir, size_t len)
{
	char path[PATH_MAX];
	ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
	if (n <= 0)
		return false;
	path[n] = '\0';
	snprintf(dir, len, "%s", dirname(path));
	return true;
}
