/* Timing statistics of one quantity (wake latency, compute time, slack):
 * min/avg/max, a histogram in 1 us bins with an overflow count, and
 * percentiles read off the histogram. The caller allocates the struct and
 * the bins; hs_stats_add is RT-safe (no allocation, O(1)).
 */
#ifndef HILSIM_STATS_H
#define HILSIM_STATS_H

#include "hilsim/status.h"
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_stats {
	uint64_t n;
	int64_t min_ns, max_ns;
	double sum_ns;
	uint64_t *bins;    /* bins[k] counts samples in [k, k+1) us; caller-owned */
	size_t n_bins;     /* histogram range is [0, n_bins) us */
	uint64_t below;    /* samples < 0 (a negative slack, say) */
	uint64_t overflow; /* samples >= n_bins us */
} hs_stats;

/* bins must hold n_bins entries and outlive s; they are zeroed here. */
HS_API void hs_stats_init(hs_stats *s, uint64_t *bins, size_t n_bins);
HS_API void hs_stats_add(hs_stats *s, int64_t v_ns);

/* Mean in ns (0 when empty). */
HS_API double hs_stats_avg_ns(const hs_stats *s);

/* The q-quantile (0 < q <= 1) by nearest rank: the smallest value x with
 * at least ceil(q*n) samples <= x, to the histogram's resolution. Returns
 * the lower edge, in ns, of the 1 us bin that holds that sample, so it is
 * floor(x in us) * 1000; -1 if the sample is below 0, and the exact max
 * when it lies in the overflow. 0 when empty. */
HS_API int64_t hs_stats_quantile_ns(const hs_stats *s, double q);

#ifdef __cplusplus
}
#endif
#endif
