/* PIL: QEMU with the firmware (see hilsim/pil.h). */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_clock.h"
#include "hilsim/ctl.h"
#include "hilsim/pil.h"
#include "hilsim/profile.h"
#include "hs_pil_lockstep.h"

extern char **environ;

struct hs_pil {
	pid_t pid;
	bool exited;
	int status;
	char pty[64];
	char console[PATH_MAX], log[PATH_MAX];
	hs_pil_poker *poker; /* lockstep: until the session starts */
};

hs_status hs_pil_params(const char *setpoint, const char *ecu_args, double duration_s,
			unsigned time_scale, hs_ecu_params *out, hs_err *err)
{
	hs_ctl_cfg c;
	hs_ctl_cfg_defaults(&c);
	hs_status st = hs_ctl_parse_args(ecu_args ? ecu_args : "", &c, err);
	if (st)
		return st;
	if (c.cpr != 2000 || c.counter_bits != 32 || c.bipolar)
		return hs_fail(err, HS_ERR_INVALID,
			       "PIL: --cpr, --counter-bits and --bipolar come from hilsim's INFO; "
			       "the firmware takes no such flag");
	hs_profile sp;
	if ((st = hs_profile_parse(setpoint, &sp, err)))
		return st;
	if (sp.n > HS_ECU_PARAMS_MAX_POINTS) {
		hs_profile_free(&sp);
		return hs_fail(err, HS_ERR_INVALID,
			       "PIL: setpoint: %zu points; the firmware takes %u", sp.n,
			       HS_ECU_PARAMS_MAX_POINTS);
	}
	if (time_scale < 1 || time_scale > HS_ECU_PARAMS_MAX_SCALE || !(duration_s > 0) ||
	    duration_s > 4e6) {
		hs_profile_free(&sp);
		return hs_fail(err, HS_ERR_INVALID,
			       "PIL: time scale %u (1..%u), duration %g s (0..4e6)", time_scale,
			       HS_ECU_PARAMS_MAX_SCALE, duration_s);
	}
	*out = (hs_ecu_params){.kp = (float)c.kp,
			       .ki = (float)c.ki,
			       .kd = (float)c.kd,
			       .lpf_hz = (float)c.lpf_hz,
			       .stall_ms = (float)c.stall_ms,
			       .current_limit_A = (float)c.current_limit_A,
			       .duration_ms = (uint32_t)(duration_s * 1e3 + 0.5),
			       .time_scale = time_scale,
			       .n_points = (uint8_t)sp.n};
	for (size_t k = 0; k < sp.n; k++) {
		out->t_s[k] = (float)sp.t_s[k];
		out->rpm[k] = (float)sp.value[k];
		out->ramp[k] = sp.ramp && sp.ramp[k];
	}
	hs_profile_free(&sp);
	return HS_OK;
}

static bool write_all(const char *path, const uint8_t *p, size_t n)
{
	FILE *f = fopen(path, "wb");
	if (!f)
		return false;
	bool ok = fwrite(p, 1, n, f) == n;
	return fclose(f) == 0 && ok;
}

/* QEMU says "char device redirected to /dev/pts/N (label serial0)". */
static bool find_pty(const char *log, char *pty, size_t cap)
{
	FILE *f = fopen(log, "r");
	if (!f)
		return false;
	char line[512];
	bool found = false;
	while (!found && fgets(line, sizeof line, f)) {
		const char *at = strstr(line, "redirected to /dev/pts/");
		if (at && strstr(line, "serial0")) {
			at += strlen("redirected to ");
			size_t n = strcspn(at, " \n");
			if (n < cap) {
				memcpy(pty, at, n);
				pty[n] = '\0';
				found = true;
			}
		}
	}
	fclose(f);
	return found;
}

static void file_tail(const char *path, int lines, char *buf, size_t cap)
{
	buf[0] = '\0';
	FILE *f = fopen(path, "r");
	if (!f || cap < 2) {
		if (f)
			fclose(f);
		return;
	}
	char tail[4096];
	fseek(f, 0, SEEK_END);
	long size = ftell(f);
	long from = size > (long)sizeof tail - 1 ? size - (long)sizeof tail + 1 : 0;
	fseek(f, from, SEEK_SET);
	size_t n = fread(tail, 1, sizeof tail - 1, f);
	fclose(f);
	tail[n] = '\0';
	while (n > 0 && tail[n - 1] == '\n')
		tail[--n] = '\0';
	const char *start = tail + n;
	for (int seen = 0; start > tail; start--)
		if (start[-1] == '\n' && ++seen == lines)
			break;
	snprintf(buf, cap, "%s", start);
}

/* s as the value of a QEMU -device option: a comma doubled, so that a
 * folder name cannot end the value and add properties. */
static bool qemu_opt_value(const char *s, char *buf, size_t cap)
{
	size_t n = 0;
	for (; *s; s++) {
		if (n + 3 > cap)
			return false;
		if (*s == ',')
			buf[n++] = ',';
		buf[n++] = *s;
	}
	buf[n] = '\0';
	return true;
}

hs_status hs_pil_start(const hs_pil_cfg *cfg, hs_pil **out, hs_err *err)
{
	*out = NULL;
	if (access(cfg->firmware, R_OK) != 0)
		return hs_fail(err, HS_ERR_IO, "PIL: firmware %s: %s", cfg->firmware,
			       strerror(errno));
	hs_pil *p = calloc(1, sizeof *p);
	if (!p)
		return hs_fail(err, HS_ERR_NOMEM, "PIL: out of memory");
	char params[PATH_MAX + 32], serial2[PATH_MAX + 32], qparams[2 * PATH_MAX + 64],
	    loader[2 * PATH_MAX + 96];
	snprintf(p->console, sizeof p->console, "%s/console.log", cfg->dir);
	snprintf(p->log, sizeof p->log, "%s/qemu.log", cfg->dir);
	snprintf(params, sizeof params, "%s/params.bin", cfg->dir);
	snprintf(serial2, sizeof serial2, "file:%s", p->console);
	if (!qemu_opt_value(params, qparams, sizeof qparams)) {
		free(p);
		return hs_fail(err, HS_ERR_INVALID, "PIL: the folder name %s is too long",
			       cfg->dir);
	}
	snprintf(loader, sizeof loader, "loader,file=%s,addr=0x%08x", qparams, HS_ECU_PARAMS_ADDR);
	uint8_t block[HS_ECU_PARAMS_SIZE];
	if (hs_ecu_params_encode(&cfg->params, block, sizeof block) == 0 ||
	    !write_all(params, block, sizeof block)) {
		free(p);
		return hs_fail(err, HS_ERR_IO, "PIL: cannot write the parameter block %s: %s",
			       params, strerror(errno));
	}
	unlink(p->console);
	/* -display none -monitor none: nothing but the two UARTs on the host;
	 * -serial pty: USART1, the link; -serial file: USART2, the console */
	/* lockstep: instructions counted, idle time jumped over (hilsim/pil.h) */
	bool lockstep = cfg->params.pace == HS_ECU_PACE_LOCKSTEP;
	char icount[] = "shift=" HS_PIL_ICOUNT_SHIFT_S ",sleep=off";
	char *argv[] = {"qemu-system-arm",
			"-M",
			"netduinoplus2",
			"-display",
			"none",
			"-monitor",
			"none",
			"-kernel",
			(char *)cfg->firmware,
			"-serial",
			"pty",
			"-serial",
			serial2,
			"-device",
			loader,
			lockstep || cfg->icount ? "-icount" : NULL,
			lockstep ? icount : "shift=auto,sleep=on",
			NULL};
	posix_spawn_file_actions_t fa;
	posix_spawn_file_actions_init(&fa);
	posix_spawn_file_actions_addopen(&fa, 1, p->log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
	posix_spawn_file_actions_adddup2(&fa, 1, 2);
	posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
	posix_spawnattr_t at;
	posix_spawnattr_init(&at);
	if (cfg->rt_priority > 0) {
		struct sched_param sp = {.sched_priority = cfg->rt_priority};
		posix_spawnattr_setschedpolicy(&at, SCHED_FIFO);
		posix_spawnattr_setschedparam(&at, &sp);
		posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSCHEDULER);
	}
	int rc = posix_spawnp(&p->pid, argv[0], &fa, &at, argv, environ);
	if (rc == EPERM && cfg->rt_priority > 0) { /* not allowed here: SCHED_OTHER */
		posix_spawnattr_setflags(&at, 0);
		rc = posix_spawnp(&p->pid, argv[0], &fa, &at, argv, environ);
	}
	posix_spawnattr_destroy(&at);
	posix_spawn_file_actions_destroy(&fa);
	if (rc != 0) {
		free(p);
		return hs_fail(err, HS_ERR_IO,
			       "PIL: cannot run qemu-system-arm: %s (scripts/install-deps.sh "
			       "installs it)",
			       strerror(rc));
	}
	double timeout = cfg->start_timeout_s > 0 ? cfg->start_timeout_s : 5.0;
	double until = hs_mono_s() + timeout;
	struct timespec nap = {0, 10 * 1000 * 1000};
	while (!find_pty(p->log, p->pty, sizeof p->pty)) {
		int st;
		if (!hs_pil_alive(p, &st) || hs_mono_s() > until) {
			char tail[1024];
			file_tail(p->log, 6, tail, sizeof tail);
			bool dead = p->exited;
			hs_pil_stop(p);
			return hs_fail(err, HS_ERR_IO, "PIL: QEMU %s with %s: %s",
				       dead ? "exited" : "gave no pty within the time",
				       cfg->firmware, tail[0] ? tail : "(it said nothing)");
		}
		nanosleep(&nap, NULL);
	}
	if (lockstep && !(p->poker = hs_pil_poker_start(p->pty, p->console))) {
		hs_pil_stop(p);
		return hs_fail(err, HS_ERR_NOMEM, "PIL: no thread to start the lockstep session");
	}
	*out = p;
	return HS_OK;
}

const char *hs_pil_pty(const hs_pil *p)
{
	return p->pty;
}

const char *hs_pil_console(const hs_pil *p)
{
	return p->console;
}

bool hs_pil_alive(hs_pil *p, int *status)
{
	int st;
	if (!p->exited && waitpid(p->pid, &st, WNOHANG) == p->pid) {
		p->exited = true;
		p->status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
	}
	if (status)
		*status = p->status;
	return !p->exited;
}

int hs_pil_stop(hs_pil *p)
{
	if (!p)
		return 0;
	int status = 0;
	if (hs_pil_alive(p, &status)) {
		kill(p->pid, SIGTERM);
		double until = hs_mono_s() + 3.0;
		struct timespec nap = {0, 10 * 1000 * 1000};
		while (hs_pil_alive(p, &status) && hs_mono_s() < until)
			nanosleep(&nap, NULL);
		if (hs_pil_alive(p, &status)) {
			kill(p->pid, SIGKILL);
			waitpid(p->pid, NULL, 0);
			status = -1;
		}
	}
	hs_pil_poker_stop(p->poker);
	free(p);
	return status;
}

void hs_pil_console_tail(const hs_pil *p, int lines, char *buf, size_t cap)
{
	file_tail(p->console, lines, buf, cap);
}

void hs_pil_log_tail(const hs_pil *p, int lines, char *buf, size_t cap)
{
	file_tail(p->log, lines, buf, cap);
}

bool hs_pil_default_firmware(const char *exe_dir, char *path, size_t cap)
{
	static const char *const where[] = {"firmware/hilsim-fw.elf",
					    "../share/hilsim/hilsim-fw.elf"};
	for (size_t k = 0; k < sizeof where / sizeof where[0]; k++)
		if ((size_t)snprintf(path, cap, "%s/%s", exe_dir, where[k]) < cap &&
		    access(path, R_OK) == 0)
			return true;
	return false;
}

bool hs_pil_needs_telemetry(const char *args)
{
	return args && strstr(args, "--current-limit") != NULL;
}
