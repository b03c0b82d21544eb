/* Excitation profiles for identification, deterministic for a seed. */
#include <math.h>

#include "../util/hs_rng.h"
#include "hilsim/ident.h"
#include "hilsim/units.h"

hs_status hs_excite(const hs_excite_opts *o, double *duty, size_t n, hs_err *err)
{
	if (!(o->dt_s > 0) || !(o->duration_s > 0) || !(o->hold_s > 0))
		return hs_fail(err, HS_ERR_INVALID, "excite: duration, dt and hold must be > 0");
	if (o->f1_hz <= o->f0_hz || o->f0_hz <= 0)
		return hs_fail(err, HS_ERR_INVALID, "excite: need 0 < f0 < f1 (got %g, %g Hz)",
			       o->f0_hz, o->f1_hz);
	const double pi2 = HS_TWO_PI;
	uint64_t rng = o->seed ? o->seed : 1;
	/* PRBS: a 15-bit maximum-length LFSR (x^15 + x^14 + 1), seeded state */
	uint32_t lfsr = (uint32_t)(o->seed % 32767u) + 1u;
	double level = 0;
	long last_hold = -1;
	for (size_t k = 0; k < n; k++) {
		double t = (double)k * o->dt_s, u = 0;
		long hold = (long)floor(t / o->hold_s + 1e-9);
		switch (o->kind) {
		case HS_EXC_PRBS:
			if (hold != last_hold) {
				uint32_t bit = ((lfsr >> 14) ^ (lfsr >> 13)) & 1u;
				lfsr = ((lfsr << 1) | bit) & 0x7fffu;
				level = bit ? 1.0 : -1.0;
			}
			u = level;
			break;
		case HS_EXC_STEPS:
			if (hold != last_hold)
				level = 2.0 * hs_rng_uniform(&rng) - 1.0;
			u = level;
			break;
		case HS_EXC_CHIRP: {
			double k_hz = (o->f1_hz - o->f0_hz) / o->duration_s;
			u = sin(pi2 * (o->f0_hz * t + 0.5 * k_hz * t * t));
			break;
		}
		case HS_EXC_MULTISINE: {
			/* 10 log-spaced tones, Schroeder phases for a low crest factor */
			const int m = 10;
			double s = 0;
			for (int j = 0; j < m; j++) {
				double f = o->f0_hz * pow(o->f1_hz / o->f0_hz, (double)j / (m - 1));
				s += cos(pi2 * f * t - HS_PI * j * (j - 1) / m);
			}
			u = s / 4.0; /* about the peak of 10 Schroeder tones */
			u = u > 1 ? 1 : u < -1 ? -1 : u;
			break;
		}
		}
		last_hold = hold;
		duty[k] = o->offset + o->amplitude * u;
	}
	return HS_OK;
}
