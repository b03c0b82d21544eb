/* Helpers shared by the tests. Oracles live in the tests themselves. */
#ifndef HS_TEST_H
#define HS_TEST_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* cmocka needs the headers above first */
#include <cmocka.h>

#include "hilsim/config.h"
#include "hilsim/plant.h"
#include "hilsim/units.h"

/* Fails the test with a message unless |got - want| <= tol. */
#define assert_close(got, want, tol)                                                               \
	do {                                                                                       \
		double g_ = (got), w_ = (want), t_ = (tol);                                        \
		if (!(fabs(g_ - w_) <= t_))                                                        \
			fail_msg("%s = %.17g, expected %.17g within %g", #got, g_, w_, t_);        \
	} while (0)

static inline hs_motor_params test_preset(const char *name)
{
	hs_motor_params p;
	hs_err e;
	if (hs_motor_load(name, &p, &e) != HS_OK)
		fail_msg("preset %s: %s", name, e.msg);
	return p;
}

/* A one-axis plant configured with p, solver s, step dt. */
static inline hs_plant *test_plant(const hs_motor_params *p, hs_solver s, double dt, bool force)
{
	hs_plant *pl;
	hs_err e;
	if (hs_plant_new(1, &pl, &e) != HS_OK ||
	    hs_plant_configure(pl, 0, p, s, dt, force, &e) != HS_OK)
		fail_msg("plant: %s", e.msg);
	return pl;
}

#endif
