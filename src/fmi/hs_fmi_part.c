/* The FMI part's plant-file kind: an FMU (with its map) as a scenario's
 * plant, for the core's table (hilsim/plant_file.h). */
#include "hilsim/fmu_plant.h"
#include "hilsim/plant_file.h"

static hs_status fmu_open(const char *path, const char *map, double period_s, bool in_process,
			  void **obj, hs_err *err)
{
	hs_fmu_opts lim;
	hs_fmu_opts_defaults(&lim);
	lim.in_process = in_process;
	hs_fmu_plant *fp = NULL;
	hs_status st = hs_fmu_plant_new_opts(path, map, NULL, 0, period_s, &lim, &fp, err);
	*obj = fp;
	return st;
}

static unsigned fmu_axes(const void *obj)
{
	return hs_fmu_plant_axes(obj);
}

static hs_status fmu_warmup(void *obj, hs_plant_file_timing *out, hs_err *err)
{
	hs_fmu_timing t;
	hs_status st = hs_fmu_plant_warmup(obj, &t, err);
	*out = (hs_plant_file_timing){.steps = t.steps,
				      .p50_us = t.p50_us,
				      .p99_us = t.p99_us,
				      .max_us = t.max_us,
				      .limit_fraction = t.limit_fraction};
	return st;
}

static void fmu_info_motor(const void *obj, hs_motor_params *out)
{
	hs_fmu_plant_info_motor(obj, out);
}

static const char *fmu_model_name(void *obj)
{
	return hs_fmu_model_name(hs_fmu_plant_fmu(obj));
}

static hs_plant_model fmu_model(void *obj)
{
	return hs_fmu_plant_model(obj);
}

static const char *fmu_error(const void *obj)
{
	return hs_fmu_plant_error(obj);
}

static void fmu_close(void *obj)
{
	hs_fmu_plant_free(obj);
}

static const hs_plant_file_kind fmu_kind = {
    .suffix = ".fmu",
    .what = "FMU",
    .step = "doStep",
    .open = fmu_open,
    .axes = fmu_axes,
    .warmup = fmu_warmup,
    .info_motor = fmu_info_motor,
    .model_name = fmu_model_name,
    .model = fmu_model,
    .error = fmu_error,
    .close = fmu_close,
};

hs_status hs_fmi_register(void)
{
	return hs_plant_file_register(&fmu_kind);
}
