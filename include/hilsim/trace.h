/* Trace rows and the one trace writer.
 *
 * The cycle pushes one hs_trace_row per axis per traced step into a ring;
 * the drainer hands each row to an hs_trace_sink: the CSV writer below,
 * in-memory rows for assertions, or anything else. A column set says which
 * columns a CSV trace has, per mode:
 *
 *   HS_TRACE_COLS_HIL  t_s,axis,duty,voltage_V,current_A,torque_Nm,
 *                      omega_rad_s,theta_rad,counts,cmd_seq,status,faults
 *   HS_TRACE_COLS_SIM  t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,
 *                      theta_rad,counts                  (hilsim sim)
 *
 * and either with HS_TRACE_COL_THERMAL or-ed in: a column winding_C (a
 * motor with a thermal model), and HS_TRACE_COL_SAMPLED: a last column
 * current_sampled_A (a power stage resolving the PWM: the current the ECU
 * read, hs_axis_sample's). Traces of motors without them keep their
 * columns.
 *
 * Numbers are written in their shortest exact decimal form, so a trace
 * reads back to the same doubles. Not RT (stdio): the drainer's thread.
 */
#ifndef HILSIM_TRACE_H
#define HILSIM_TRACE_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "hilsim/plant.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One trace row: one axis over one step. */
typedef struct hs_trace_row {
	double t_s;       /* step start, step*dt */
	uint32_t cmd_seq; /* sequence number of the command in force */
	uint8_t axis;
	uint8_t status;   /* HS_ST_* of the reply for this step */
	uint32_t faults;  /* bitmask of the scenario faults active in this step */
	hs_axis_sample s; /* the state at t_s with this step's input */
} hs_trace_row;

/* Where drained rows go. fn is called on the drainer's thread; row is
 * borrowed for the call only. */
typedef struct hs_trace_sink {
	void (*fn)(void *ctx, const hs_trace_row *row);
	void *ctx;
} hs_trace_sink;

typedef enum hs_trace_cols {
	HS_TRACE_COLS_HIL = 0,
	HS_TRACE_COLS_SIM = 1,
	HS_TRACE_COL_THERMAL = 0x100, /* flag: the winding_C column */
	HS_TRACE_COL_SAMPLED = 0x200, /* flag: the current_sampled_A column, last */
} hs_trace_cols;

#define HS_TRACE_HEADER                                                                            \
	"t_s,axis,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts,cmd_seq,status," \
	"faults"
#define HS_TRACE_HEADER_SIM "t_s,duty,voltage_V,current_A,torque_Nm,omega_rad_s,theta_rad,counts"

/* The header line (without newline) of a column set. Static storage. */
HS_API const char *hs_trace_header(hs_trace_cols cols);

/* cols with HS_TRACE_COL_THERMAL when any of the n motors has a thermal
 * model, and HS_TRACE_COL_SAMPLED when any has a power stage resolving the
 * PWM. */
HS_API hs_trace_cols hs_trace_cols_for(hs_trace_cols cols, const hs_motor_params *motors, size_t n);

/* A CSV trace writer on f (borrowed; the caller opens and closes it). */
typedef struct hs_trace_csv {
	FILE *f;
	hs_trace_cols cols;
	uint64_t rows;      /* rows handed to stdio */
	bool failed;        /* a write failed (disk full, /dev/full, ...) */
	int error;          /* its errno */
	uint64_t failed_at; /* rows handed over when it failed: the file holds fewer, the
			       last one maybe cut */
} hs_trace_csv;

/* Writes the header line and makes w ready. */
HS_API void hs_trace_csv_init(hs_trace_csv *w, FILE *f, hs_trace_cols cols);
/* One row (the hs_trace_sink fn; ctx is an hs_trace_csv). After a failed
 * write the rows still count, and `failed` stays set: the caller reports
 * it once, when it happens, and in its summary. */
HS_API void hs_trace_csv_row(void *ctx, const hs_trace_row *row);
/* The sink that writes into w. */
HS_API hs_trace_sink hs_trace_csv_sink(hs_trace_csv *w);

#ifdef __cplusplus
}
#endif
#endif
