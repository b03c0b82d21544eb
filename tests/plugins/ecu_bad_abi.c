/* A test plugin built for another ABI version: must be refused. */
#include "hilsim/ecu_plugin.h"

static int init(const hs_info *i, const char *a, void **s)
{
	(void)i, (void)a, (void)s;
	return 0;
}
static int step(void *s, const hs_reply *r, double t, double *d)
{
	(void)s, (void)r, (void)t, (void)d;
	return 0;
}
HS_PLUGIN_EXPORT const hs_ecu_plugin hs_ecu_plugin_v1 = {HS_ECU_PLUGIN_ABI + 1, "old", init, step,
							 NULL};
