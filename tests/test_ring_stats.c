/* The SPSC ring under a concurrent producer and consumer, its exact drop
 * count when full, and the histogram/percentile maths against sorted
 * arrays. */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/stats.h"
#include "hs_test.h"
#include "rt/hs_ring.h"

typedef struct rec {
	uint64_t seq;
	uint64_t check; /* a function of seq: a torn or early read shows */
	char pad[16];
} rec;

static uint64_t mix(uint64_t x)
{
	x ^= x >> 33;
	x *= 0xff51afd7ed558ccdULL;
	return x ^ (x >> 33);
}

enum { N_RECS = 2000000 };

static void *producer(void *arg)
{
	hs_ring *r = arg;
	for (uint64_t s = 0; s < N_RECS; s++) {
		rec x = {.seq = s, .check = mix(s)};
		while (!hs_ring_push(r, &x)) /* full: wait for the consumer */
			;
	}
	return NULL;
}

static void test_ring_delivers_every_record_in_order_under_stress(void **state)
{
	(void)state;
	hs_ring r;
	hs_err e;
	assert_int_equal(hs_ring_init(&r, 1024, sizeof(rec), &e), HS_OK);
	pthread_t th;
	pthread_create(&th, NULL, producer, &r);
	uint64_t want = 0;
	while (want < N_RECS) {
		rec x;
		if (!hs_ring_pop(&r, &x))
			continue;
		if (x.seq != want || x.check != mix(want))
			fail_msg("record %llu: got seq %llu", (unsigned long long)want,
				 (unsigned long long)x.seq);
		want++;
	}
	pthread_join(th, NULL);
	rec x;
	assert_false(hs_ring_pop(&r, &x));
	/* the producer's retries on a full ring are counted as refused pushes,
	 * but nothing that was accepted was lost */
	hs_ring_deinit(&r);
}

static void test_ring_drops_and_counts_exactly_when_full(void **state)
{
	(void)state;
	hs_ring r;
	hs_err e;
	assert_int_equal(hs_ring_init(&r, 8, sizeof(rec), &e), HS_OK);
	for (uint64_t s = 0; s < 13; s++) {
		rec x = {.seq = s};
		assert_int_equal(hs_ring_push(&r, &x), s < 8);
	}
	assert_int_equal(hs_ring_dropped(&r), 5);
	assert_int_equal(hs_ring_used(&r), 8);
	for (uint64_t s = 0; s < 8; s++) {
		rec x;
		assert_true(hs_ring_pop(&r, &x));
		assert_int_equal(x.seq, s);
	}
	rec x = {.seq = 99};
	assert_true(hs_ring_push(&r, &x)); /* room again */
	assert_int_equal(hs_ring_dropped(&r), 5);
	hs_ring_deinit(&r);
	assert_int_equal(hs_ring_init(&r, 12, sizeof(rec), &e), HS_ERR_INVALID);
}

static int cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
	return (x > y) - (x < y);
}

/* Nearest rank on a sorted array: the element at 1-based rank
 * ceil(q*n), with q given as parts per 1000 to stay in integers. */
static int64_t sorted_rank(const int64_t *v, size_t n, unsigned q_permille)
{
	size_t rank = (n * q_permille + 999) / 1000;
	return v[(rank ? rank : 1) - 1];
}

static void test_percentiles_and_histogram_agree_with_sorted_arrays(void **state)
{
	(void)state;
	const size_t sizes[] = {1, 7, 100, 1000, 12345};
	uint32_t lcg = 42;
	for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++) {
		size_t n = sizes[z];
		int64_t *v = malloc(n * sizeof *v);
		uint64_t bins[200];
		hs_stats s;
		hs_stats_init(&s, bins, 200);
		double sum = 0;
		for (size_t k = 0; k < n; k++) {
			lcg = lcg * 1664525u + 1013904223u;
			/* mostly 0..50 us, a few negative, a tail past the 200 us range */
			int64_t x = (int64_t)(lcg >> 16) % 50000;
			if (k % 97 == 3)
				x = -(int64_t)(lcg % 5000);
			if (k % 101 == 5)
				x = 200000 + (int64_t)(lcg % 100000);
			v[k] = x;
			sum += (double)x;
			hs_stats_add(&s, x);
		}
		qsort(v, n, sizeof *v, cmp_i64);
		assert_int_equal(s.n, n);
		assert_int_equal(s.min_ns, v[0]);
		assert_int_equal(s.max_ns, v[n - 1]);
		assert_close(hs_stats_avg_ns(&s), sum / (double)n, 1e-6);
		const unsigned qs[] = {500, 990, 999, 1000};
		for (size_t j = 0; j < 4; j++) {
			int64_t x = sorted_rank(v, n, qs[j]);
			int64_t want = x < 0 ? -1 : x >= 200000 ? v[n - 1] : (x / 1000) * 1000;
			int64_t got = hs_stats_quantile_ns(&s, qs[j] / 1000.0);
			if (got != want)
				fail_msg("n=%zu q=%u: got %lld, sorted array says %lld (x=%lld)", n,
					 qs[j], (long long)got, (long long)want, (long long)x);
		}
		/* the bins hold exactly the samples in their 1 us ranges */
		uint64_t in_range = 0, over = 0, below = 0;
		for (size_t k = 0; k < n; k++) {
			if (v[k] < 0)
				below++;
			else if (v[k] >= 200000)
				over++;
			else
				in_range++;
		}
		uint64_t binned = 0;
		for (size_t b = 0; b < 200; b++)
			binned += bins[b];
		assert_int_equal(binned, in_range);
		assert_int_equal(s.overflow, over);
		assert_int_equal(s.below, below);
		free(v);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_ring_delivers_every_record_in_order_under_stress),
	    cmocka_unit_test(test_ring_drops_and_counts_exactly_when_full),
	    cmocka_unit_test(test_percentiles_and_histogram_agree_with_sorted_arrays),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
