/* A spawned ECU process as an endpoint's peer (hilsim/ecu_process.h). */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../util/hs_clock.h"
#include "hilsim/ecu_process.h"

struct hs_ecu_process {
	pid_t pid;
	bool exited;
	int code;
	char gone[64];
};

hs_status hs_ecu_process_start(char *const *argv, const char *shell_cmd, const char *dir,
			       hs_ecu_process **out, hs_err *err)
{
	*out = NULL;
	hs_ecu_process *p = calloc(1, sizeof *p);
	if (!p)
		return hs_fail(err, HS_ERR_NOMEM, "out of memory");
	p->pid = fork();
	if (p->pid < 0) {
		int e = errno;
		free(p);
		return hs_fail(err, HS_ERR_IO, "fork: %s", strerror(e));
	}
	if (p->pid == 0) {
		if (!argv) {
			if (dir && chdir(dir) != 0)
				_exit(127);
			execl("/bin/sh", "sh", "-c", shell_cmd, (char *)NULL);
		} else {
			execv(argv[0], argv);
		}
		_exit(127);
	}
	*out = p;
	return HS_OK;
}

bool hs_ecu_process_exited(hs_ecu_process *p, int *code)
{
	int status;
	if (!p->exited && waitpid(p->pid, &status, WNOHANG) == p->pid) {
		p->exited = true;
		p->code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
	}
	if (code)
		*code = p->code;
	return p->exited;
}

int hs_ecu_process_wait(hs_ecu_process *p, double timeout_s)
{
	double until = hs_mono_s() + timeout_s;
	struct timespec nap = {0, 10 * 1000 * 1000};
	while (!hs_ecu_process_exited(p, NULL)) {
		if (hs_mono_s() > until) {
			kill(p->pid, SIGKILL);
			waitpid(p->pid, NULL, 0);
			p->exited = true;
			p->code = -1;
			break;
		}
		nanosleep(&nap, NULL);
	}
	return p->code;
}

void hs_ecu_process_free(hs_ecu_process *p)
{
	if (!p)
		return;
	if (!hs_ecu_process_exited(p, NULL)) {
		kill(p->pid, SIGKILL);
		waitpid(p->pid, NULL, 0);
	}
	free(p);
}

static const char *process_gone(void *ctx)
{
	hs_ecu_process *p = ctx;
	int code;
	if (!hs_ecu_process_exited(p, &code))
		return NULL;
	if (!p->gone[0])
		snprintf(p->gone, sizeof p->gone, "the ECU exited with %d", code);
	return p->gone;
}

static void process_close(void *ctx)
{
	hs_ecu_process_free(ctx);
}

static const hs_peer_ops process_peer = {.gone = process_gone, .close = process_close};

void hs_ecu_process_attach(hs_ecu_process *p, hs_endpoint *ep)
{
	hs_endpoint_attach_peer(ep, &process_peer, p);
}
