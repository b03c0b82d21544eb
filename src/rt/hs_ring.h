/* A lock-free single-producer/single-consumer ring of fixed-size records.
 *
 * One thread pushes (the real-time thread), one other thread pops (a
 * logger). Capacity is a power of two; the indices are free-running 64-bit
 * counters published with release stores and read with acquire loads, so
 * a popped record is always completely written. A push onto a full ring
 * never blocks: the record is dropped and counted.
 */
#ifndef HS_RING_H
#define HS_RING_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_ring {
	/* producer and consumer indices on their own cache lines */
	_Alignas(64) _Atomic uint64_t head;    /* next slot to write; producer only writes */
	_Alignas(64) _Atomic uint64_t tail;    /* next slot to read; consumer only writes */
	_Alignas(64) _Atomic uint64_t dropped; /* pushes refused because full */
	size_t mask;                           /* capacity - 1 */
	size_t rec_size;                       /* bytes per record */
	unsigned char *buf;                    /* capacity * rec_size, owned */
} hs_ring;

/* Allocates capacity records of rec_size bytes (capacity a power of two,
 * >= 2) and touches every page, so the real-time side never faults on it.
 * Init time. */
hs_status hs_ring_init(hs_ring *r, size_t capacity, size_t rec_size, hs_err *err);
void hs_ring_deinit(hs_ring *r);

/* Producer only. Copies rec in; false (and dropped + 1) when full. RT-safe:
 * no allocation, no lock, no system call. */
bool hs_ring_push(hs_ring *r, const void *rec);

/* Consumer only. Copies the oldest record out; false when empty. */
bool hs_ring_pop(hs_ring *r, void *rec);

/* Records waiting, and records dropped so far. Any thread. */
size_t hs_ring_used(const hs_ring *r);
uint64_t hs_ring_dropped(const hs_ring *r);

#ifdef __cplusplus
}
#endif
#endif
