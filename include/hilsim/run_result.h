/* A campaign run's OUT/ID/result.json: the one writer and the one reader,
 * both through libjansson. The writer is atomic (a temporary file, fsync,
 * rename), so a resumed campaign never sees half of one; the reader checks
 * every key's type and that the result is the run's own (its id, scenario,
 * seed and overrides), so a truncated, foreign or random file is told
 * apart from a result and the run is done again. Init time, any thread. */
#ifndef HILSIM_RUN_RESULT_H
#define HILSIM_RUN_RESULT_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/campaign.h"
#include "hilsim/scenario.h"

#ifdef __cplusplus
extern "C" {
#endif

/* What the supervisor and the report need of a result. */
typedef struct hs_run_result {
	char name[64], status[16]; /* status: pass, fail, error, timeout or crash */
	char faults[256], error[512], command[2048];
	char why[512]; /* the first failed assertion's detail, else the error */
	double seconds;
} hs_run_result;

/* Writes DIR/result.json for run r. s and res may be NULL (the run did not
 * load or did not run); false, with errno, when it cannot be written. */
HS_API bool hs_run_result_write(const char *dir, const hs_run_line *r, const char *name,
				const char *status, double seconds, const char *error,
				const char *faults, const char *command, const hs_scenario *s,
				const hs_scenario_result *res);

typedef enum hs_run_result_state {
	HS_RUN_RESULT_MISSING = 0, /* no result.json */
	HS_RUN_RESULT_OK = 1,      /* read into *out */
	HS_RUN_RESULT_DAMAGED = -1 /* there, but not a result of run r: why says what */
} hs_run_result_state;

/* Reads OUT/ID/result.json of run r into *out (may be NULL). */
HS_API hs_run_result_state hs_run_result_read(const char *out_dir, const hs_run_line *r,
					      hs_run_result *out, char *why, size_t why_cap);

#ifdef __cplusplus
}
#endif
#endif
