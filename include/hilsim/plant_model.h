/* A plant model as the HIL cycle sees it: step with inputs, read outputs.
 *
 * The DC motor bank (hilsim/plant.h) is one; an FMU (hilsim/fmu_plant.h)
 * is another. The cycle (hilsim/hil.h) calls these ops and nothing else,
 * so a new kind of plant never copies the cycle. Every op is called on the
 * cycle's thread (the RT thread in free-run) and must be as RT-safe as the
 * plant can be: the bank's are; an FMU's are what its doStep is.
 */
#ifndef HILSIM_PLANT_MODEL_H
#define HILSIM_PLANT_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/plant.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_plant_model {
	/* One step of dt for every axis; pre[k] gets axis k's sample at the
	 * step's start with duty[k] applied (as hs_plant_step). */
	void (*step)(void *ctx, const double *duty, const double *load_Nm, hs_axis_sample *pre);
	/* The sensor view of one axis after the latest step. */
	void (*sensor)(const void *ctx, size_t axis, hs_axis_sensor *out);
	/* Optional: what was corrected per axis (zeros when NULL). */
	void (*counters)(const void *ctx, size_t axis, hs_axis_counters *out);
	/* Steps taken; sim time is steps*dt. */
	uint64_t (*steps)(const void *ctx);
	/* Back to the start (RESET). */
	void (*reset)(void *ctx);
	/* Optional: true once the plant cannot go on (an FMU's call failed);
	 * the session then ends as if max_steps were reached. */
	bool (*failed)(const void *ctx);
	/* Optional: frees ctx (the session owns the model). */
	void (*free)(void *ctx);
	void *ctx;
	/* The motor bank behind the ops, when it is one: the plant faults
	 * (battery, lock, parameter sets) act on it. NULL for other plants. */
	hs_plant *bank;
} hs_plant_model;

#ifdef __cplusplus
}
#endif
#endif
