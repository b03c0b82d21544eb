/* Real-time set-up steps: each says in one line what it did or why not. */
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "hs_rt_setup.h"

static const char *errname(int e)
{
	switch (e) {
	case EPERM: return "EPERM";
	case EACCES: return "EACCES";
	case EINVAL: return "EINVAL";
	case ENOMEM: return "ENOMEM";
	case ENOENT: return "ENOENT";
	case EAGAIN: return "EAGAIN";
	default: return "error";
	}
}

bool hs_rt_lock_memory(char *line, size_t len)
{
	if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
		snprintf(line, len, "mlockall: ok (current and future pages locked)");
		return true;
	}
	int e = errno;
	snprintf(line, len,
		 "mlockall: failed, %s (%s): needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK",
		 strerror(e), errname(e));
	return false;
}

bool hs_rt_dma_latency(int *fd, char *line, size_t len)
{
	*fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
	if (*fd < 0) {
		int e = errno;
		snprintf(line, len, "/dev/cpu_dma_latency: cannot open, %s (%s)", strerror(e),
			 errname(e));
		return false;
	}
	int32_t zero = 0;
	if (write(*fd, &zero, sizeof zero) != (ssize_t)sizeof zero) {
		int e = errno;
		snprintf(line, len, "/dev/cpu_dma_latency: write failed, %s (%s)", strerror(e),
			 errname(e));
		close(*fd);
		*fd = -1;
		return false;
	}
	snprintf(line, len, "/dev/cpu_dma_latency: held at 0 us while running");
	return true;
}

bool hs_rt_fifo(int prio, char *line, size_t len)
{
	struct sched_param sp = {.sched_priority = prio};
	int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
	if (e == 0) {
		snprintf(line, len, "SCHED_FIFO priority %d: ok", prio);
		return true;
	}
	snprintf(
	    line, len,
	    "SCHED_FIFO priority %d: failed, %s (%s): needs root, CAP_SYS_NICE or an rtprio limit",
	    prio, strerror(e), errname(e));
	return false;
}

bool hs_rt_affinity(int cpu, char *line, size_t len)
{
	cpu_set_t set;
	CPU_ZERO(&set);
	CPU_SET(cpu, &set);
	int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
	if (e == 0) {
		snprintf(line, len, "affinity: pinned to CPU %d", cpu);
		return true;
	}
	snprintf(line, len, "affinity CPU %d: failed, %s (%s)", cpu, strerror(e), errname(e));
	return false;
}

void hs_rt_prefault_stack(size_t bytes)
{
	/* volatile so the compiler cannot drop the writes */
	volatile unsigned char buf[256 * 1024];
	if (bytes > sizeof buf)
		bytes = sizeof buf;
	for (size_t k = 0; k < bytes; k += 4096)
		buf[k] = 1;
}

static bool read_i64(const char *path, int64_t *out)
{
	FILE *f = fopen(path, "r");
	if (!f)
		return false;
	long long v;
	bool ok = fscanf(f, "%lld", &v) == 1;
	fclose(f);
	if (ok)
		*out = v;
	return ok;
}

bool hs_rt_throttling(int64_t *runtime_us, int64_t *period_us)
{
	*runtime_us = -1;
	*period_us = 0;
	if (!read_i64("/proc/sys/kernel/sched_rt_runtime_us", runtime_us) ||
	    !read_i64("/proc/sys/kernel/sched_rt_period_us", period_us))
		return false;
	return *runtime_us >= 0 && *runtime_us < *period_us;
}
