/* The operating-system side of real-time set-up, one best-effort step per
 * function. Each returns true on success and writes one line saying what
 * happened ("mlockall: ok", "SCHED_FIFO 80: not permitted (EPERM) ..."). */
#ifndef HS_RT_SETUP_H
#define HS_RT_SETUP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

bool hs_rt_lock_memory(char *line, size_t len);
/* Opens /dev/cpu_dma_latency and writes 0; *fd stays open (close to release). */
bool hs_rt_dma_latency(int *fd, char *line, size_t len);
/* SCHED_FIFO at prio, for the calling thread. */
bool hs_rt_fifo(int prio, char *line, size_t len);
/* Pins the calling thread to cpu. */
bool hs_rt_affinity(int cpu, char *line, size_t len);
/* Touches `bytes` of the calling thread's stack so it is resident. */
void hs_rt_prefault_stack(size_t bytes);
/* Reads /proc/sys/kernel/sched_rt_{runtime,period}_us; true if throttling
 * is on (runtime >= 0 and < period). */
bool hs_rt_throttling(int64_t *runtime_us, int64_t *period_us);

#endif
