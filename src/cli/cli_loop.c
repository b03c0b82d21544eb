/* Shared by hilsim demo and hilsim pil (see cli_loop.h). */
#include <arpa/inet.h>
#include <errno.h>
#include <math.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_csv.h"
#include "cli.h"
#include "cli_loop.h"
#include "hilsim/hil.h"
#include "hilsim/profile.h"
#include "hilsim/scenario.h"
#include "hilsim/units.h"

unsigned hs_cli_free_udp_port(void)
{
	int fd = socket(AF_INET, SOCK_DGRAM, 0);
	struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
	socklen_t len = sizeof a;
	unsigned port = 0;
	if (fd >= 0 && bind(fd, (struct sockaddr *)&a, sizeof a) == 0 &&
	    getsockname(fd, (struct sockaddr *)&a, &len) == 0)
		port = ntohs(a.sin_port);
	if (fd >= 0)
		close(fd);
	return port;
}

pid_t hs_cli_spawn(char *const argv[])
{
	pid_t pid = fork();
	if (pid == 0) {
		execv(argv[0], argv);
		fprintf(stderr, "hilsim: cannot run %s: %s\n", argv[0], strerror(errno));
		_exit(127);
	}
	return pid;
}

int hs_cli_wait(pid_t pid, double timeout_s)
{
	struct timespec nap = {0, 20 * 1000 * 1000};
	double until = hs_now_s() + timeout_s;
	int status;
	while (waitpid(pid, &status, WNOHANG) == 0) {
		if (hs_now_s() > until) {
			kill(pid, SIGTERM);
			waitpid(pid, &status, 0);
			return -1;
		}
		nanosleep(&nap, NULL);
	}
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

double hs_cli_json_file_num(const char *path, const char *key)
{
	char buf[8192], pat[64];
	FILE *f = fopen(path, "r");
	if (!f)
		return NAN;
	size_t n = fread(buf, 1, sizeof buf - 1, f);
	fclose(f);
	buf[n] = '\0';
	snprintf(pat, sizeof pat, "\"%s\": ", key);
	const char *at = strstr(buf, pat);
	return at ? strtod(at + strlen(pat), NULL) : NAN;
}

int hs_cli_steps(const char *trace, const char *setpoint, double offset_s, double end_s,
		 hs_cli_step *out, int max)
{
	hs_csv t;
	hs_err err;
	hs_profile sp;
	if (hs_csv_read(trace, &t, &err)) {
		fprintf(stderr, "hilsim: %s\n", err.msg);
		return -1;
	}
	if (hs_profile_parse(setpoint, &sp, &err)) {
		fprintf(stderr, "hilsim: setpoint: %s\n", err.msg);
		hs_csv_free(&t);
		return -1;
	}
	int ct = hs_csv_col(&t, "t_s"), cw = hs_csv_col(&t, "omega_rad_s"),
	    ca = hs_csv_col(&t, "axis");
	if (ct < 0 || cw < 0) {
		fprintf(stderr, "hilsim: %s: needs columns t_s and omega_rad_s\n", trace);
		hs_csv_free(&t);
		hs_profile_free(&sp);
		return -1;
	}
	double *tt = malloc((t.nrows + 1) * sizeof *tt), *rpm = malloc((t.nrows + 1) * sizeof *rpm);
	size_t n = 0;
	for (size_t r = 0; tt && rpm && r < t.nrows; r++)
		if (ca < 0 || hs_csv_at(&t, r, (size_t)ca) == 0) {
			tt[n] = hs_csv_at(&t, r, (size_t)ct);
			rpm[n++] = hs_csv_at(&t, r, (size_t)cw) * HS_RPM_PER_RAD_S;
		}
	for (size_t k = 0; k < sp.n; k++)
		sp.t_s[k] += offset_s; /* into the plant's time */
	int judged = 0;
	for (size_t k = 1; k < sp.n && judged < max && tt && rpm; k++) {
		double from = sp.value[k - 1], to = sp.value[k];
		double t_end = k + 1 < sp.n ? sp.t_s[k + 1] : end_s + offset_s;
		hs_cli_step *s = &out[judged];
		if (from == to ||
		    hs_step_metrics_compute(tt, rpm, n, sp.t_s[k], t_end, from, to, 0.02, &s->m))
			continue;
		s->from_rpm = from;
		s->to_rpm = to;
		s->ok = s->m.rise_time_s * 1e3 <= HS_BOUND_RISE_MS &&
			s->m.settling_time_s * 1e3 <= HS_BOUND_SETTLE_MS &&
			s->m.overshoot_pct <= HS_BOUND_OVERSHOOT_PCT &&
			fabs(s->m.sse_pct) <= HS_BOUND_SSE_PCT;
		judged++;
	}
	free(tt);
	free(rpm);
	hs_csv_free(&t);
	hs_profile_free(&sp);
	return judged;
}

bool hs_cli_seq_offset(const char *trace, double dt_s, double *offset_s, double *end_s)
{
	hs_csv t;
	hs_err err;
	*offset_s = *end_s = 0.0;
	if (hs_csv_read(trace, &t, &err)) {
		fprintf(stderr, "hilsim: %s\n", err.msg);
		return false;
	}
	int ct = hs_csv_col(&t, "t_s"), cs = hs_csv_col(&t, "cmd_seq");
	double *tt = malloc((t.nrows + 1) * sizeof *tt), *seq = malloc((t.nrows + 1) * sizeof *seq);
	bool ok = false;
	if (ct >= 0 && cs >= 0 && tt && seq) {
		for (size_t r = 0; r < t.nrows; r++) {
			tt[r] = hs_csv_at(&t, r, (size_t)ct);
			seq[r] = hs_csv_at(&t, r, (size_t)cs);
		}
		ok = hs_seq_offset(tt, seq, t.nrows, dt_s, offset_s, end_s);
	}
	if (!ok)
		fprintf(stderr, "hilsim: %s: no command in the trace (column cmd_seq)\n", trace);
	free(tt);
	free(seq);
	hs_csv_free(&t);
	return ok;
}
