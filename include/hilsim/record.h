/* Recorded sessions: what `hilsim run --record` writes and `hilsim replay`
 * reads. A text file:
 *
 *   #! key=value            the session: version (2), axes, solver, dt,
 *                           watchdog, load, and every motor parameter (one
 *                           motor for every axis), floats in C99 hex (%a)
 *   CYCLE,T_NS,SEQ,DUTY...  each valid command, in arrival order, with the
 *                           cycle that received it (the newest per cycle was
 *                           applied), duties in hex
 *   skip,FROM,TO            the engine skipped cycles FROM..TO
 *   flags,CYCLE,PUB         the engine's outcome for that cycle (HS_PUB_*:
 *                           1 overrun, 2 stale, 4 safe state), so the replayed
 *                           trace shows the same status bits (version 2)
 *   ctl,STEP,TEXT           a live control (hilsim/live.h) the cycle applied
 *                           before plant step STEP (version 3: the header
 *                           then has live_seed, the faults' seed)
 *   end,STEPS,LOST,CRC      the session's plant steps; records lost (must be
 *                           0); the CRC-32 (8 hex digits, hilsim/crc32.h) of
 *                           every byte before this line
 *
 * The reader parses every field to its end and range-checks it, refuses
 * any line after the end line, and checks the CRC before a replay can
 * start, so a changed byte is a clear error. Version 1 records (no CRC)
 * are still read, as strictly otherwise.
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

#define HS_RECORD_VERSION      2 /* a record without live controls */
#define HS_RECORD_VERSION_LIVE 3 /* with them: live_seed and ctl lines */
/* More steps than this (115 days at 1 kHz) are refused, not replayed. */
#define HS_RECORD_MAX_STEPS 10000000000ull

typedef struct hs_record_cmd {
	uint64_t cycle; /* the cycle that took it */
	hs_hil_cmd cmd;
} hs_record_cmd;

typedef struct hs_record_skip {
	uint64_t from, to;
} hs_record_skip;

typedef struct hs_record_flags {
	uint64_t cycle;
	unsigned flags; /* HS_PUB_*: the cycle overran, was published stale, or stopped */
} hs_record_flags;

typedef struct hs_record_ctl {
	uint64_t step; /* applied before this plant step */
	int line;      /* in the file, for errors */
	char text[HS_HIL_CTL_TEXT];
} hs_record_ctl;

typedef struct hs_record {
	hs_hil_cfg cfg;
	bool live;          /* live controls drove the session (version 3) */
	uint64_t live_seed; /* their faults' seed */
	hs_record_cmd *cmds;
	size_t n_cmds;
	hs_record_skip *skips;
	size_t n_skips;
	hs_record_flags *flags;
	size_t n_flags;
	hs_record_ctl *ctls; /* live controls, in step order (live) */
	size_t n_ctls;
	uint64_t steps; /* from the end line */
	uint64_t lost;
	int version;    /* 1 (no CRC), 2, or 3 (live controls) */
	char path[512]; /* the file read, for errors */
	/* an FMU plant (#! plant, plant_map, plant_set): replayed through it */
	char plant[4096], plant_map[4096];
	char plant_set[64][256];
	size_t n_plant_sets;
} hs_record;

/* What a record's header says beyond the cycle's settings (all borrowed,
 * init time). */
typedef struct hs_record_meta {
	/* An FMU plant as the record names it, so a replay can open the same
	 * one (NULL: the motor bank): the FMU's and the map's absolute paths
	 * and the --set words. */
	const char *plant_fmu, *plant_map;
	const char *const *plant_sets;
	size_t n_plant_sets;
	/* Live controls (hilsim/live.h) drive the session: the record says so
	 * with their faults' seed (version 3), and carries each control as the
	 * cycle applied it, so a replay redoes it. */
	bool live;
	uint64_t live_seed;
} hs_record_meta;

/* The writer of a record: it takes the cycle's entries through a ring
 * (hs_recorder_sink: the cycle's thread, RT-safe) and writes them, with
 * the running CRC, on the thread that drains it. */
typedef struct hs_recorder hs_recorder; /* opaque */

/* Writes the header of a session with cfg and meta (meta may be NULL) to
 * f (borrowed; the caller closes it after hs_recorder_free). Init time. */
HS_API hs_status hs_recorder_new(FILE *f, const hs_hil_cfg *cfg, const hs_record_meta *meta,
				 hs_recorder **out, hs_err *err);
HS_API void hs_recorder_free(hs_recorder *r);
/* For hs_hil_cfg.record (r borrowed: it outlives the session). */
HS_API hs_hil_record_sink hs_recorder_sink(hs_recorder *r);
/* Writes the entries waiting; returns the commands written. The one
 * drainer's thread. */
HS_API size_t hs_recorder_drain(hs_recorder *r);
/* The rest drained and the end line written: the session's plant steps,
 * the entries lost, the CRC. Once, after the cycle has stopped. */
HS_API void hs_recorder_finish(hs_recorder *r, uint64_t steps);
/* Entries lost to a full ring. Any thread. */
HS_API uint64_t hs_recorder_dropped(const hs_recorder *r);
/* Reads a whole record into out (which then owns its arrays: free with
 * hs_record_free()). Errors name the file and line. */
HS_API hs_status hs_record_read(const char *path, hs_record *out, hs_err *err);
HS_API void hs_record_free(hs_record *r);

/* A record as a command source: cycle n yields the commands recorded for
 * cycle n, in arrival order, and the recorded skips are skipped. The
 * frame budget does not apply (the live cycle already bounded what it
 * took). Caller-allocated; r is borrowed and must outlive the session. */
typedef struct hs_record_source {
	const hs_record *r;
	size_t next_cmd, next_skip, next_flags;
} hs_record_source;
HS_API void hs_record_source_init(hs_record_source *rs, const hs_record *r);
HS_API hs_cmd_source hs_record_source_ops(hs_record_source *rs);
/* Replaying a record: hilsim/bench.h. */

#ifdef __cplusplus
}
#endif
#endif
