/* Recorded sessions: what `hilsim run --record` writes and `hilsim replay`
 * reads. A text file:
 *
 *   #! key=value            the session: axes, solver, dt, watchdog, load,
 *                           and every motor parameter, floats in C99 hex (%a)
 *   CYCLE,T_NS,SEQ,DUTY...  each valid command, in arrival order, with the
 *                           cycle that received it (the newest per cycle was
 *                           applied), duties in hex
 *   skip,FROM,TO            the engine skipped cycles FROM..TO
 *   end,STEPS,LOST          the session's plant steps; records lost (must be 0)
 *
 * Replaying the commands through the same plant, cycle by cycle, gives the
 * recorded session's plant trace exactly. Init-time code; not RT.
 */
#ifndef HILSIM_RECORD_H
#define HILSIM_RECORD_H

#include <stdio.h>

#include "hilsim/hil.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_record_cmd {
	uint64_t cycle;
	hs_command cmd;
} hs_record_cmd;

typedef struct hs_record_skip {
	uint64_t from, to;
} hs_record_skip;

typedef struct hs_record {
	hs_hil_cfg cfg;
	hs_record_cmd *cmds;
	size_t n_cmds;
	hs_record_skip *skips;
	size_t n_skips;
	uint64_t steps; /* from the end line */
	uint64_t lost;
} hs_record;

hs_status hs_record_write_header(FILE *f, const hs_hil_cfg *cfg);
/* Errors name the file and line. */
hs_status hs_record_read(const char *path, hs_record *out, hs_err *err);
void hs_record_free(hs_record *r);

/* Replays r through a new session into trace (CSV rows, header first). */
hs_status hs_record_replay(const hs_record *r, FILE *trace, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
