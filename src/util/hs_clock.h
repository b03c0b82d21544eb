/* CLOCK_MONOTONIC in ns and s, the one helper every module uses (vDSO: no
 * system call, RT-safe). Header-only, so libhilsim-ecu needs no util. */
#ifndef HS_CLOCK_H
#define HS_CLOCK_H

#include <stdint.h>
#include <time.h>

static inline int64_t hs_mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static inline double hs_mono_s(void)
{
	return (double)hs_mono_ns() * 1e-9;
}

#endif
