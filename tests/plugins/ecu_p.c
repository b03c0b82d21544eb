/* A test ECU plugin: a proportional speed controller on the reply's
 * telemetry speed, towards the rpm given in its args ("--rpm N"). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/ecu_plugin.h"

typedef struct state {
	double target_rad_s;
	unsigned axes;
	double duty;
} state;

static int p_init(const hs_info *info, const char *args, void **out)
{
	state *s = calloc(1, sizeof *s);
	if (!s)
		return -1;
	double rpm = 1000;
	const char *r = strstr(args, "--rpm ");
	if (r)
		rpm = atof(r + 6);
	s->target_rad_s = rpm * 6.283185307179586 / 60.0;
	s->axes = info->n_axes;
	*out = s;
	return 0;
}

static int p_step(void *st, const hs_reply *r, double t_s, double *duty)
{
	(void)t_s;
	state *s = st;
	if (r) { /* integral action on the telemetry speed, clamped */
		s->duty += 2e-4 * (s->target_rad_s - r->axis[0].omega_rad_s);
		s->duty = s->duty < 0 ? 0 : s->duty > 1 ? 1 : s->duty;
	}
	for (unsigned a = 0; a < s->axes; a++)
		duty[a] = s->duty;
	return 0;
}

static void p_fini(void *st)
{
	free(st);
}

HS_PLUGIN_EXPORT const hs_ecu_plugin hs_ecu_plugin_v1 = {HS_ECU_PLUGIN_ABI, "test-p", p_init,
							 p_step, p_fini};
