/* A test plugin that misbehaves on purpose, for the campaign tests:
 * "--crash-at N" raises SIGSEGV at step N, "--hang-at N" never returns
 * from step N; otherwise duty 0.3. */
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hilsim/ecu_plugin.h"

static long crash_at = -1, hang_at = -1, k;
static int init(const hs_info *i, const char *a, void **s)
{
	(void)i;
	const char *c = strstr(a, "--crash-at "), *h = strstr(a, "--hang-at ");
	crash_at = c ? atol(c + 11) : -1;
	hang_at = h ? atol(h + 10) : -1;
	k = 0;
	*s = &k;
	return 0;
}
static int step(void *s, const hs_reply *r, double t, double *d)
{
	(void)s, (void)r, (void)t;
	if (k == crash_at)
		raise(SIGSEGV);
	while (k == hang_at)
		sleep(1);
	k++;
	d[0] = 0.3;
	return 0;
}
HS_PLUGIN_EXPORT const hs_ecu_plugin hs_ecu_plugin_v1 = {HS_ECU_PLUGIN_ABI, "misbehave", init, step,
							 NULL};
