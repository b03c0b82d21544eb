/* A test plugin whose every other duty is NaN: counted, sent as 0. */
#include <math.h>

#include "hilsim/ecu_plugin.h"

static int k;
static int init(const hs_info *i, const char *a, void **s)
{
	(void)i, (void)a;
	*s = &k;
	k = 0;
	return 0;
}
static int step(void *s, const hs_reply *r, double t, double *d)
{
	(void)s, (void)r, (void)t;
	d[0] = (k++ % 2) ? NAN : 0.3;
	return 0;
}
HS_PLUGIN_EXPORT const hs_ecu_plugin hs_ecu_plugin_v1 = {HS_ECU_PLUGIN_ABI, "nan", init, step,
							 NULL};
