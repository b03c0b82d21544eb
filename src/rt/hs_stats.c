#include <math.h>
#include <string.h>

#include "hilsim/stats.h"

void hs_stats_init(hs_stats *s, uint64_t *bins, size_t n_bins)
{
	memset(s, 0, sizeof *s);
	s->bins = bins;
	s->n_bins = n_bins;
	s->min_ns = INT64_MAX;
	s->max_ns = INT64_MIN;
	memset(bins, 0, n_bins * sizeof *bins);
}

void hs_stats_add(hs_stats *s, int64_t v)
{
	s->n++;
	s->sum_ns += (double)v;
	if (v < s->min_ns)
		s->min_ns = v;
	if (v > s->max_ns)
		s->max_ns = v;
	if (v < 0)
		s->below++;
	else if ((uint64_t)(v / 1000) >= s->n_bins)
		s->overflow++;
	else
		s->bins[v / 1000]++;
}

double hs_stats_avg_ns(const hs_stats *s)
{
	return s->n ? s->sum_ns / (double)s->n : 0.0;
}

int64_t hs_stats_quantile_ns(const hs_stats *s, double q)
{
	if (s->n == 0)
		return 0;
	/* 1-based rank; the epsilon keeps 0.99*100 from rounding up to 100 */
	uint64_t rank = (uint64_t)ceil(q * (double)s->n - 1e-9);
	if (rank < 1)
		rank = 1;
	uint64_t seen = s->below;
	if (seen >= rank)
		return -1;
	for (size_t k = 0; k < s->n_bins; k++) {
		seen += s->bins[k];
		if (seen >= rank)
			return (int64_t)k * 1000;
	}
	return s->max_ns;
}
