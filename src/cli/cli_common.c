#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>

#include <limits.h>
#include <unistd.h>

#include "../util/hs_clock.h"
#include "cli.h"
#include "hilsim/scenario.h"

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
		fprintf(stderr, "hilsim %s: %s %s: must be within [%g, %g]\n", cmd, flag, s, lo,
			hi);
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
		fprintf(stderr, "hilsim %s: %s %s: must be within [%" PRIu64 ", %" PRIu64 "]\n",
			cmd, flag, s, lo, hi);
		return false;
	}
	*out = v;
	return true;
}

bool hs_opt_pick(const char *cmd, const char *flag, const char *s, const char *first,
		 const char *second, bool *is_second)
{
	if (strcmp(s, first) != 0 && strcmp(s, second) != 0) {
		fprintf(stderr, "hilsim %s: %s '%s': must be %s or %s\n", cmd, flag, s, first,
			second);
		return false;
	}
	*is_second = strcmp(s, second) == 0;
	return true;
}

int hs_usage_error(const char *cmd)
{
	fprintf(stderr, "hilsim %s: try 'hilsim %s --help'\n", cmd, cmd);
	return HS_EXIT_USAGE;
}

double hs_now_s(void)
{
	return hs_mono_s();
}

double hs_cli_ecu_offset(const char *path, double *end_s)
{
	double off;
	hs_err err;
	if (hs_ecu_log_offset(path, &off, end_s, &err)) {
		fprintf(stderr, "hilsim: %s\n", err.msg);
		return 0.0;
	}
	return off;
}

bool hs_cli_gnuplot(const char *script)
{
	pid_t pid;
	char *argv[] = {"gnuplot", (char *)script, NULL};
	posix_spawn_file_actions_t fa;
	posix_spawn_file_actions_init(&fa);
	posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
	int rc = posix_spawnp(&pid, "gnuplot", &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	if (rc != 0)
		return false;
	int status;
	if (waitpid(pid, &status, 0) != pid)
		return false;
	return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

void hs_cli_gp_str(FILE *f, const char *s)
{
	fputc('\'', f);
	for (; *s; s++) {
		unsigned char c = (unsigned char)*s;
		if (c < 0x20 || c == 0x7f)
			fprintf(f, "'.\"\\%03o\".'", c);
		else if (c == '\'')
			fputs("''", f);
		else
			fputc(c, f);
	}
	fputc('\'', f);
}

void hs_cli_gp_path(FILE *f, const char *dir, const char *file)
{
	hs_cli_gp_str(f, dir);
	fprintf(f, ".'/%s'", file); /* file: a name of ours, no quote in it */
}

void hs_cli_gp_axes(FILE *f, const char *dir, const char *file, unsigned n_axes, const char *using,
		    const char *title)
{
	unsigned n = n_axes ? n_axes : 1;
	for (unsigned a = 0; a < n; a++) {
		if (a)
			fprintf(f, ", ");
		hs_cli_gp_path(f, dir, file);
		fprintf(f, " every %u::%u using %s with lines lw 1.5 title '%s", n, 1 + a, using,
			title);
		if (n > 1)
			fprintf(f, ", axis %u", a);
		fprintf(f, "'");
	}
}
