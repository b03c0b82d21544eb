/* An imported FMU's binary in a helper process, hilsim-fmu-host, stepped
 * over shared memory (internal to src/fmi). The parent keeps the FMU's
 * folder and its modelDescription; the helper dlopens the binary and
 * instantiates it, then serves one call at a time: the parent writes the
 * call, bumps a futex word and waits on the other; the helper answers.
 * A crash or a hang in the FMU's code ends the helper, never the parent:
 * the call then fails naming the FMU and the call, within its timeout. */
#ifndef HS_FMU_HOST_H
#define HS_FMU_HOST_H

#include <stdbool.h>
#include <stdint.h>

#include "hilsim/fmu.h"
#include "hilsim/status.h"

typedef struct hs_fmu_host hs_fmu_host; /* the parent's handle */

typedef enum {
	HS_HOST_OPEN,
	HS_HOST_SYNC, /* the queued sets, then every watched variable read */
	HS_HOST_ENTER_INIT,
	HS_HOST_EXIT_INIT,
	HS_HOST_RESET,
	HS_HOST_DO_STEP, /* the queued sets, the step, every watched variable read */
	HS_HOST_CLOSE,
} hs_host_op;

/* One call and its answer, in the shared page. */
typedef struct hs_host_call {
	int32_t op;
	double t, h;    /* ENTER_INIT: t; DO_STEP: t and h */
	int32_t status; /* the answer: hs_status */
	uint64_t n_log;
	char last_log[512];
	char msg[1024]; /* the error's text */
} hs_host_call;

/* A step is two round trips, not one a variable: sets wait in the page
 * until the next call, which applies them first, and each call that can
 * change outputs (SYNC, DO_STEP) answers with the values of every variable
 * read so far (the watch list), so that the reads after it cost none. */
#define HS_HOST_MAX_IO 64

/* Queues a set for the next call (RT thread). */
hs_status hs_fmu_host_set(hs_fmu_host *h, uint32_t vr, int vtype, double x, hs_err *err);
/* A variable's value as of the last call, read (with a SYNC) when a set
 * is queued or it is not watched yet. as_i64: read with the Int64 getter. */
hs_status hs_fmu_host_get(hs_fmu_host *h, uint32_t vr, int vtype, bool as_i64, double *x,
			  int64_t *i, hs_err *err);

/* The FMU's log as of the last call answered (every call carries it):
 * its count, and the last message into *text (may be NULL). Borrowed:
 * valid until the next call. */
uint64_t hs_fmu_host_log(const hs_fmu_host *h, const char **text);

/* Spawns the helper for the FMU unpacked in dir (path names it in
 * messages), which loads and instantiates it within timeout_s. */
hs_status hs_fmu_host_start(const char *path, const char *dir, const char *first_call,
			    double timeout_s, hs_fmu_host **out, hs_err *err);
/* One call; c->status and the answer's fields on return. what names the
 * FMI function in messages. RT thread for DO_STEP, SET and GET. */
hs_status hs_fmu_host_call(hs_fmu_host *h, hs_host_call *c, const char *what, hs_err *err);
/* CLOSE (Terminate and free in the helper), then reaps it; kills it if it
 * does not end within its timeout. */
void hs_fmu_host_stop(hs_fmu_host *h);

/* In the helper: the FMU unpacked in dir by the parent, read, loaded and
 * instantiated in this process (the folder stays the parent's). */
hs_status hs_fmu_open_unpacked(const char *path, const char *dir, hs_fmu **out, hs_err *err);

/* The helper's main: serves the shared page on fd 3 (hilsim-fmu-host). */
int hs_fmu_host_main(int argc, char **argv);

#endif
