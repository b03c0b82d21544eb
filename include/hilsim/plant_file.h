/* A plant read from a file, as a scenario's `plant = FILE` names it: the
 * kinds are registered by the parts that read them (libhilsim-fmi's
 * hs_fmi_register() adds FMUs), so the core runs such a plant without
 * linking their libraries. A kind is matched by the file's suffix.
 *
 * Init time only: register before the first run, from one thread. */
#ifndef HILSIM_PLANT_FILE_H
#define HILSIM_PLANT_FILE_H

#include <stdbool.h>
#include <stdint.h>

#include "hilsim/motor.h"
#include "hilsim/plant_model.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A warm-up's timing of the plant's step. */
typedef struct hs_plant_file_timing {
	uint64_t steps;
	double p50_us, p99_us, max_us;
	double limit_fraction; /* the share of the period its p99 must stay under */
} hs_plant_file_timing;

typedef struct hs_plant_file_kind {
	const char *suffix; /* ".fmu" */
	const char *what;   /* "FMU", for messages */
	const char *step;   /* what its step is called: "doStep" */
	/* Opens path, bound by map, for steps of period_s; in_process: the
	 * plant's code in this process rather than its helper (when it has one). */
	hs_status (*open)(const char *path, const char *map, double period_s, bool in_process,
			  void **obj, hs_err *err);
	unsigned (*axes)(const void *obj);
	/* Times a warm-up, then puts the plant back to its start. */
	hs_status (*warmup)(void *obj, hs_plant_file_timing *out, hs_err *err);
	/* The motor INFO and the record header give for each axis. */
	void (*info_motor)(const void *obj, hs_motor_params *out);
	const char *(*model_name)(void *obj);
	/* The model the cycle steps (borrowed: obj outlives the session). */
	hs_plant_model (*model)(void *obj);
	/* Why it stopped, once a step failed; NULL: it did not. */
	const char *(*error)(const void *obj);
	void (*close)(void *obj);
} hs_plant_file_kind;

/* Adds a kind (borrowed; a kind already there, by suffix, is kept).
 * HS_ERR_INVALID when the table of 8 is full. */
HS_API hs_status hs_plant_file_register(const hs_plant_file_kind *kind);
/* The kind that reads path, or NULL (err says which suffixes are known and
 * that a part's hs_..._register() adds more). */
HS_API const hs_plant_file_kind *hs_plant_file_find(const char *path, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
