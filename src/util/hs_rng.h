/* splitmix64 (Steele, Lea and Flood 2014): a tiny generator whose whole
 * state is one 64-bit word, the same sequence everywhere for a seed. Used
 * wherever a run must repeat exactly (fault injection, excitation). RT-safe. */
#ifndef HS_RNG_H
#define HS_RNG_H

#include <stdint.h>

static inline uint64_t hs_rng_next(uint64_t *state)
{
	uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
	return z ^ (z >> 31);
}

/* Uniform in [0, 1), 53 bits. */
static inline double hs_rng_uniform(uint64_t *state)
{
	return (double)(hs_rng_next(state) >> 11) * 0x1.0p-53;
}

#endif
