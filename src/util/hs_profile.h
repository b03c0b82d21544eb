/* A piecewise-constant signal: value[k] holds from t[k] until t[k+1].
 * Before the first point the value is `before` (0 for a duty: coasting).
 * Lookups walk forward with a cursor, so a whole run costs O(points + steps)
 * and a lookup is RT-safe. */
#ifndef HS_PROFILE_H
#define HS_PROFILE_H

#include <stddef.h>

#include "hilsim/status.h"

typedef struct hs_profile {
	size_t n;
	double *t_s;
	double *value;
	double before;
} hs_profile;

/* Reads columns time_col and value_col of a CSV file (see hs_csv.h). Times
 * must be >= 0 and strictly increasing; errors name file and line. */
hs_status hs_profile_load_csv(const char *path, const char *time_col, const char *value_col,
			      hs_profile *out, hs_err *err);
void hs_profile_free(hs_profile *p);

/* Value at time t_s. *cursor starts at 0 and only moves forward, so t_s
 * must not decrease between calls with the same cursor. A point counts as
 * reached within 1e-9 s, so t = n*dt rounding does not delay a switch by a
 * step. */
double hs_profile_at(const hs_profile *p, size_t *cursor, double t_s);

#endif
