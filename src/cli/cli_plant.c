/* --plant/--map/--set: an FMU as the plant (see cli_plant.h). */
#include "cli_plant.h"

#include <inttypes.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli.h"

int hs_cli_plant_option(const char *cmd, int c, const char *arg, hs_cli_plant *p)
{
	switch (c) {
	case HS_OPT_PLANT: p->fmu = arg; return 1;
	case HS_OPT_MAP: p->map = arg; return 1;
	case HS_OPT_FORCE_TIMING: p->force_timing = true; return 1;
	case HS_OPT_FMU_MAX_MB:
		return hs_opt_u64(cmd, "--fmu-max-mb", arg, 1, 1u << 20, &p->max_mb) ? 1 : -1;
	case HS_OPT_FMU_TIMEOUT:
		return hs_opt_double(cmd, "--fmu-timeout", arg, 0.01, 1e6, &p->timeout_s) ? 1 : -1;
	case HS_OPT_FMU_HELPER: p->helper = true; return 1;
	case HS_OPT_FMU_IN_PROCESS: p->in_process = true; return 1;
	case HS_OPT_SET:
		if (p->n_sets == HS_PLANT_MAX_SETS) {
			fprintf(stderr, "hilsim %s: --set: at most %d\n", cmd, HS_PLANT_MAX_SETS);
			return -1;
		}
		p->sets[p->n_sets++] = arg;
		return 1;
	default: return 0;
	}
}

bool hs_cli_plant_check(const char *cmd, const hs_cli_plant *p)
{
	if (p->fmu && !p->map) {
		fprintf(stderr,
			"hilsim %s: --plant %s needs --map (which variables are the duty "
			"and the counts)\n",
			cmd, p->fmu);
		return false;
	}
	if (p->fmu && p->bank_opt) {
		fprintf(
		    stderr,
		    "hilsim %s: %s describes the motor bank; an FMU plant has its own (the map's "
		    "axes, --set NAME=VALUE for its parameters)\n",
		    cmd, p->bank_opt);
		return false;
	}
	if (!p->fmu && (p->map || p->n_sets || p->force_timing || p->max_mb || p->timeout_s ||
			p->helper || p->in_process)) {
		fprintf(stderr,
			"hilsim %s: --map, --set, --force-timing and the --fmu-* options go with "
			"--plant\n",
			cmd);
		return false;
	}
	if (p->in_process && (p->helper || p->timeout_s)) {
		fprintf(stderr,
			"hilsim %s: --fmu-in-process runs the FMU in hilsim itself: %s is the "
			"helper's\n",
			cmd, p->helper ? "--fmu-helper" : "--fmu-timeout");
		return false;
	}
	return true;
}

int hs_cli_plant_setup(const char *cmd, hs_cli_plant *p, double dt_s, bool realtime,
		       hs_hil_cfg *cfg)
{
	if (!p->fmu)
		return HS_EXIT_OK;
	hs_err e;
	hs_fmu_opts lim;
	hs_fmu_opts_defaults(&lim);
	hs_fmu_opts_raise(&lim, p->max_mb);
	lim.in_process = p->in_process;
	if (p->timeout_s > 0)
		lim.call_timeout_s = p->timeout_s;
	if (hs_fmu_plant_new_opts(p->fmu, p->map, p->sets, p->n_sets, dt_s, &lim, &p->fp, &e)) {
		fprintf(stderr, "hilsim %s: %s\n", cmd, e.msg);
		return HS_EXIT_USAGE;
	}
	hs_fmu_timing t;
	if (hs_fmu_plant_warmup(p->fp, &t, &e)) {
		fprintf(stderr, "hilsim %s: warm-up: %s\n", cmd, e.msg);
		return HS_EXIT_USAGE;
	}
	hs_fmu *f = hs_fmu_plant_fmu(p->fp);
	double period_us = dt_s * 1e6;
	if (p->quiet)
		; /* -q: the figures are not asked for; a refusal below still is said */
	else if (!t.steps)
		fprintf(stderr,
			"hilsim %s: plant: FMU %s (%s, FMI %d), %u %s; no warm-up timing "
			"([fmu] warmup_steps = 0)\n",
			cmd, hs_fmu_path(f), hs_fmu_model_name(f), hs_fmu_version(f),
			hs_fmu_plant_axes(p->fp), hs_fmu_plant_axes(p->fp) == 1 ? "axis" : "axes");
	else
		fprintf(
		    stderr,
		    "hilsim %s: plant: FMU %s (%s, FMI %d), %u %s; doStep over %" PRIu64
		    " warm-up steps: p50 %.2f us, p99 %.2f us, max %.2f us; period %.2f us (p99 is "
		    "%.1f%%, limit %.0f%%)\n",
		    cmd, hs_fmu_path(f), hs_fmu_model_name(f), hs_fmu_version(f),
		    hs_fmu_plant_axes(p->fp), hs_fmu_plant_axes(p->fp) == 1 ? "axis" : "axes",
		    t.steps, t.p50_us, t.p99_us, t.max_us, period_us, 100.0 * t.p99_us / period_us,
		    100.0 * t.limit_fraction);
	if (realtime && t.steps && t.p99_us > t.limit_fraction * period_us) {
		if (!p->force_timing) {
			fprintf(stderr,
				"hilsim %s: the FMU's doStep p99 (%.2f us) is over %.0f%% of the "
				"period (%.2f us): it would miss deadlines. Lengthen the period, "
				"raise [fmu] max_step_fraction, or --force-timing\n",
				cmd, t.p99_us, 100.0 * t.limit_fraction, period_us);
			return HS_EXIT_USAGE;
		}
		fprintf(stderr, "hilsim %s: warning: --force-timing: starting anyway\n", cmd);
	}
	if (realtime && !p->in_process)
		fprintf(stderr,
			"hilsim %s: the FMU runs in its helper process (hilsim-fmu-host): each "
			"step waits for the helper's wake-up, tens of us and more on a busy "
			"machine (docs/fmi.md); --fmu-in-process runs an FMU you trust in "
			"hilsim itself\n",
			cmd);
	cfg->plant_model = hs_fmu_plant_model(p->fp);
	/* a record names the FMU wherever the replay runs from */
	if (!realpath(p->fmu, p->fmu_abs))
		snprintf(p->fmu_abs, sizeof p->fmu_abs, "%s", p->fmu);
	if (!realpath(p->map, p->map_abs))
		snprintf(p->map_abs, sizeof p->map_abs, "%s", p->map);
	cfg->n_axes = hs_fmu_plant_axes(p->fp);
	hs_fmu_plant_info_motor(p->fp, &cfg->motor);
	cfg->axis_motor = NULL;
	return HS_EXIT_OK;
}

bool hs_cli_plant_failed(const char *cmd, const hs_cli_plant *p)
{
	const char *why = p->fp ? hs_fmu_plant_error(p->fp) : NULL;
	if (why)
		fprintf(stderr, "hilsim %s: the plant stopped: %s\n", cmd, why);
	return why != NULL;
}

void hs_cli_plant_free(hs_cli_plant *p)
{
	hs_fmu_plant_free(p->fp);
	p->fp = NULL;
}

void hs_cli_plant_record_meta(const hs_cli_plant *p, hs_record_meta *meta)
{
	if (!p->fp)
		return;
	meta->plant_fmu = p->fmu_abs;
	meta->plant_map = p->map_abs;
	meta->plant_sets = p->sets;
	meta->n_plant_sets = p->n_sets;
}
