/* SPSC ring: acquire/release on free-running indices. */
#include <stdlib.h>
#include <string.h>

#include "hs_ring.h"

hs_status hs_ring_init(hs_ring *r, size_t capacity, size_t rec_size, hs_err *err)
{
	memset(r, 0, sizeof *r);
	if (capacity < 2 || (capacity & (capacity - 1)) != 0)
		return hs_fail(err, HS_ERR_INVALID,
			       "ring capacity %zu: must be a power of two >= 2", capacity);
	if (rec_size == 0 || capacity > SIZE_MAX / rec_size)
		return hs_fail(err, HS_ERR_INVALID, "ring record size %zu: invalid", rec_size);
	r->buf = aligned_alloc(64, ((capacity * rec_size + 63) / 64) * 64);
	if (!r->buf)
		return hs_fail(err, HS_ERR_NOMEM, "ring: out of memory for %zu records", capacity);
	memset(r->buf, 0, capacity * rec_size); /* prefault */
	r->mask = capacity - 1;
	r->rec_size = rec_size;
	atomic_init(&r->head, 0);
	atomic_init(&r->tail, 0);
	atomic_init(&r->dropped, 0);
	return HS_OK;
}

void hs_ring_deinit(hs_ring *r)
{
	free(r->buf);
	r->buf = NULL;
}

bool hs_ring_push(hs_ring *r, const void *rec)
{
	uint64_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	if (head - tail > r->mask) {
		atomic_fetch_add_explicit(&r->dropped, 1, memory_order_relaxed);
		return false;
	}
	memcpy(r->buf + (head & r->mask) * r->rec_size, rec, r->rec_size);
	atomic_store_explicit(&r->head, head + 1, memory_order_release);
	return true;
}

bool hs_ring_pop(hs_ring *r, void *rec)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	if (tail == head)
		return false;
	memcpy(rec, r->buf + (tail & r->mask) * r->rec_size, r->rec_size);
	atomic_store_explicit(&r->tail, tail + 1, memory_order_release);
	return true;
}

size_t hs_ring_used(const hs_ring *r)
{
	uint64_t head = atomic_load_explicit(&((hs_ring *)r)->head, memory_order_acquire);
	uint64_t tail = atomic_load_explicit(&((hs_ring *)r)->tail, memory_order_acquire);
	return (size_t)(head - tail);
}

uint64_t hs_ring_dropped(const hs_ring *r)
{
	return atomic_load_explicit(&((hs_ring *)r)->dropped, memory_order_relaxed);
}
