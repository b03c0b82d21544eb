/* FMI: hilsim's motor as a Co-Simulation FMU (export), and any
 * Co-Simulation FMU as the plant behind the HIL cycle (import).
 *
 * Export writes an .fmu (a zip) holding modelDescription.xml (FMI 3.0 or
 * 2.0), binaries/<platform>/hilsim_motor.so (one object with both
 * versions' entry points, the plant and nothing else) and
 * resources/hilsim-motor.txt (the start values). See docs/fmi.md.
 *
 * Import (hs_fmu_open) unzips an FMU into a private folder, reads its
 * modelDescription.xml (libxml2) and dlopens its binary; the plant model
 * over it is in hilsim/fmu_plant.h. Init time only, except where said. */
#ifndef HILSIM_FMU_H
#define HILSIM_FMU_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "hilsim/motor.h"
#include "hilsim/solver.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_fmu_export_opts {
	const hs_motor_params *motor; /* every axis runs this motor */
	unsigned n_axes;              /* 1..16 */
	hs_solver solver;             /* zoh, backward Euler or euler */
	double dt_s;                  /* fixedInternalStepSize */
	int fmi_version;              /* 3 or 2 */
	const char *so_path;          /* the built hilsim_motor.so */
	const char *motor_name;       /* for the description (a preset or file name) */
} hs_fmu_export_opts;

/* Writes the modelDescription.xml of o with its token. */
HS_API hs_status hs_fmu_write_model_description(FILE *f, const hs_fmu_export_opts *o,
						const char *token, hs_err *err);
/* Writes the FMU at out_path (replaced if there). */
HS_API hs_status hs_fmu_export(const hs_fmu_export_opts *o, const char *out_path, hs_err *err);

/* ---- import ---- */

/* A variable's type as hilsim can set and read it: FMI 3 Float64,
 * Float32, Int32, Int64, UInt32, Boolean; FMI 2 Real, Integer, Boolean.
 * Anything else is HS_FMU_OTHER (listed, never bound). */
typedef enum {
	HS_FMU_FLOAT64,
	HS_FMU_FLOAT32,
	HS_FMU_INT32, /* FMI 2 Integer too */
	HS_FMU_INT64,
	HS_FMU_UINT32,
	HS_FMU_BOOLEAN,
	HS_FMU_OTHER,
} hs_fmu_vtype;

typedef struct hs_fmu_variable {
	char *name;
	uint32_t vr;
	hs_fmu_vtype type;
	char type_name[16]; /* as the modelDescription says it ("Float64", "Real") */
	char causality[24], variability[16];
	bool has_start;
	double start;
} hs_fmu_variable;

typedef struct hs_fmu hs_fmu; /* opaque: a loaded FMU and one instance of it */

/* What an FMU may unpack to, checked while it unpacks (a zip's declared
 * sizes are not trusted): a 1.3 MB archive can hold gigabytes. */
typedef struct hs_fmu_opts {
	uint64_t max_total_bytes; /* all entries together (default 256 MiB) */
	uint64_t max_entry_bytes; /* one entry (default 256 MiB) */
	uint64_t max_entries;     /* entries in the archive (default 10000) */
	uint64_t max_xml_bytes;   /* modelDescription.xml (default 16 MiB) */
	/* false (default): the FMU's binary runs in a helper process,
	 * hilsim-fmu-host, so that a crash or a hang in it ends the call, not
	 * the caller (each call a round trip: docs/fmi.md has its cost); true:
	 * in the caller's process, for an FMU the caller trusts: a crash in it
	 * is the caller's (the library installs no signal handlers) */
	bool in_process;
	double call_timeout_s; /* a call to the helper over this: it is stopped (default 10) */
} hs_fmu_opts;

/* The defaults above. */
HS_API void hs_fmu_opts_defaults(hs_fmu_opts *l);
/* Every limit at least mib MiB (the command line's --fmu-max-mb). */
HS_API void hs_fmu_opts_raise(hs_fmu_opts *l, uint64_t mib);

/* Unzips path, reads its modelDescription.xml and dlopens the binary for
 * this platform; instantiates it (Co-Simulation). Every failure names the
 * FMU and what failed (a bad zip, a missing XML, no binary for this
 * platform, a missing symbol, the instantiate call): HS_ERR_INVALID /
 * HS_ERR_IO. A crash inside the FMU's instantiate is reported the same
 * way (its helper process ended, with the signal). */
HS_API hs_status hs_fmu_open(const char *path, hs_fmu **out, hs_err *err);
/* As hs_fmu_open, within lim (NULL: the defaults); a limit passed is
 * refused naming it, its value and --fmu-max-mb. */
HS_API hs_status hs_fmu_open_opts(const char *path, const hs_fmu_opts *lim, hs_fmu **out,
				  hs_err *err);
HS_API void hs_fmu_close(hs_fmu *f);

HS_API int hs_fmu_version(const hs_fmu *f); /* 2 or 3 */
HS_API const char *hs_fmu_path(const hs_fmu *f);
HS_API const char *hs_fmu_model_name(const hs_fmu *f);
/* The folder the FMU was unzipped into (removed by hs_fmu_close). */
HS_API const char *hs_fmu_dir(const hs_fmu *f);
HS_API size_t hs_fmu_variable_count(const hs_fmu *f);
HS_API const hs_fmu_variable *hs_fmu_variable_at(const hs_fmu *f, size_t i);
HS_API const hs_fmu_variable *hs_fmu_find(const hs_fmu *f, const char *name);
/* The FMU's fixedInternalStepSize (FMI 3) or 0. */
HS_API double hs_fmu_fixed_step_s(const hs_fmu *f);

/* The life cycle. enter_init sets start time 0. Values are set and read
 * as doubles whatever the variable's type (an Integer or Boolean goes
 * through its FMI type). Each failing call fills err with the FMU, the
 * function and the status, and the FMU's last logged message. */
HS_API hs_status hs_fmu_enter_init(hs_fmu *f, double t0, hs_err *err);
HS_API hs_status hs_fmu_exit_init(hs_fmu *f, hs_err *err);
HS_API hs_status hs_fmu_reset(hs_fmu *f, hs_err *err);
/* RT path (as RT-safe as the FMU is): no allocation in hilsim's part. */
HS_API hs_status hs_fmu_set(hs_fmu *f, const hs_fmu_variable *v, double x, hs_err *err);
HS_API hs_status hs_fmu_get(hs_fmu *f, const hs_fmu_variable *v, double *x, hs_err *err);
/* An integer variable exactly (a 64-bit counter does not fit a double). */
HS_API hs_status hs_fmu_get_i64(hs_fmu *f, const hs_fmu_variable *v, int64_t *x, hs_err *err);
/* The messages the FMU logged so far, and the last one ("" if none). */
HS_API uint64_t hs_fmu_log_count(const hs_fmu *f);
HS_API const char *hs_fmu_last_log(const hs_fmu *f);
HS_API hs_status hs_fmu_do_step(hs_fmu *f, double t, double h, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
