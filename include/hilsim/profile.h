/* A signal given by points: value[k] holds from t[k] until t[k+1], or,
 * where ramp[k+1] is set, goes linearly from value[k] at t[k] to
 * value[k+1] at t[k+1]. Before the first point the value is `before` (0
 * for a duty: coasting); after the last it holds. Lookups walk forward
 * with a cursor, so a whole run costs O(points + steps) and a lookup is
 * RT-safe. */
#ifndef HILSIM_PROFILE_H
#define HILSIM_PROFILE_H

#include <stdbool.h>

#include <stddef.h>

#include "hilsim/status.h"

typedef struct hs_profile {
	size_t n;
	double *t_s;
	double *value;
	bool *ramp; /* ramp[k]: reach value[k] linearly from point k-1; NULL = all steps */
	double before;
} hs_profile;

/* Parses "T=V,T~V,...": T=V steps to V at T seconds, T~V ramps to reach V
 * at T. Times >= 0 and strictly increasing. */
HS_API hs_status hs_profile_parse(const char *list, hs_profile *out, hs_err *err);

/* Time of the last point (0 when empty). */
HS_API double hs_profile_end_s(const hs_profile *p);

/* Reads columns time_col and value_col of a CSV file, and an optional
 * column "ramp" (1 = ramp to this point). Times must be >= 0 and strictly
 * increasing; errors name file and line. */
HS_API hs_status hs_profile_load_csv(const char *path, const char *time_col, const char *value_col,
				     hs_profile *out, hs_err *err);
HS_API void hs_profile_free(hs_profile *p);

/* Value at time t_s. *cursor starts at 0 and only moves forward, so t_s
 * must not decrease between calls with the same cursor. A point counts as
 * reached within 1e-9 s, so t = n*dt rounding does not delay a switch by a
 * step. */
HS_API double hs_profile_at(const hs_profile *p, size_t *cursor, double t_s);

#endif
