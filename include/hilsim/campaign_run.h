/* Running a campaign (libhilsim-campaign): its runs (a plan expanded, or a
 * runs.tsv read back), each run in its own process under a wall-time
 * limit, on an engine (a local fork pool, GNU parallel or Slurm), resumed
 * where a folder left off. Every engine runs the same unit: a supervisor
 * that gives a run to a worker process and turns a crash or a timeout into
 * the run's result; parallel and Slurm start that unit as `RUNNER campaign
 * run1` (RUNNER: the hilsim program) on their own tasks.
 *
 * Each run writes OUT/ID/result.json (hilsim/run_result.h) and junit.xml;
 * a run is done once its result is whole and its own. Init time, one
 * campaign at a time per process (the stop flag is the process's). */
#ifndef HILSIM_CAMPAIGN_RUN_H
#define HILSIM_CAMPAIGN_RUN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/campaign.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* A campaign's runs. */
typedef struct hs_manifest {
	hs_run_line *run; /* malloc'd (hs_manifest_free) */
	size_t n;
	double timeout_s; /* the plan's run_timeout_s; 0 from a runs.tsv */
} hs_manifest;

/* From PLAN.ini or RUNS.tsv; errors name the file, the line and what is
 * wrong (two runs with one id included). On error nothing is held. */
HS_API hs_status hs_manifest_load(const char *path, hs_manifest *m, hs_err *err);
HS_API void hs_manifest_free(hs_manifest *m);
/* The run with id, or NULL. */
HS_API const hs_run_line *hs_manifest_find(const hs_manifest *m, uint64_t id);

typedef enum hs_campaign_engine {
	HS_ENGINE_LOCAL,    /* a fork pool in this process */
	HS_ENGINE_PARALLEL, /* GNU parallel: --joblog, --resume-failed */
	HS_ENGINE_SLURM,    /* a job array, sbatch --wait */
} hs_campaign_engine;

/* "local", "parallel" or "slurm". */
HS_API hs_status hs_campaign_engine_from_name(const char *name, hs_campaign_engine *out);
HS_API const char *hs_campaign_engine_name(hs_campaign_engine e);

typedef struct hs_campaign_progress {
	size_t done, failed, total; /* this call's runs */
	double elapsed_s;
	bool end; /* the last call */
} hs_campaign_progress;

typedef struct hs_campaign_opts {
	const char *out;           /* the campaign's folder (made when missing) */
	hs_campaign_engine engine; /* default local */
	unsigned jobs;             /* runs at a time (default: the CPUs) */
	unsigned chunk;            /* slurm: runs per array task (default 25) */
	double timeout_s;          /* a run's wall-time limit; 0: the manifest's, else 120 */
	bool trace;                /* keep each run's trace.csv */
	int rt_priority;           /* each run's SCHED_FIFO priority (0: none) */
	bool lock_memory;          /* each run locks its memory */
	const char *runner;        /* parallel, slurm: the hilsim program their tasks run */
	/* The supervisor's progress, at least every 20 ms and once with end
	 * set (NULL: none); on the calling thread. */
	void (*progress)(void *ctx, const hs_campaign_progress *p);
	/* Lines worth telling the user (the plan of the call, a damaged result
	 * run again, a result that could not be written); NULL: none. */
	void (*note)(void *ctx, const char *msg);
	void *ctx;
	/* Runs whose verdict was inconclusive (host) count as not done: their
	 * result is kept aside (result.json.inconclusive) and they run again. */
	bool rerun_inconclusive;
} hs_campaign_opts;

HS_API void hs_campaign_opts_defaults(hs_campaign_opts *o);

typedef struct hs_campaign_outcome {
	size_t runs;        /* in the manifest */
	size_t done_before; /* done when the call began */
	size_t missing;     /* not done when it ended */
	bool stopped;       /* hs_campaign_stop() ended it early */
} hs_campaign_outcome;

/* Runs every run of m not yet done into o->out, on o->engine: OUT/runs.tsv
 * is written once (another campaign's folder is refused), a damaged result
 * is set aside as result.json.damaged and its run done again. HS_OK when
 * the engine ran to its end (out says whether every run is done);
 * HS_ERR_INVALID for a folder or an engine that cannot be used,
 * HS_ERR_IO when the engine could not be started. */
HS_API hs_status hs_campaign_run(const hs_manifest *m, const hs_campaign_opts *o,
				 hs_campaign_outcome *out, hs_err *err);
/* Runs these runs of m here, one at a time, each under the limit (the
 * unit parallel and Slurm tasks run: `hilsim campaign run1`); those done
 * already are skipped. False when stopped. */
HS_API bool hs_campaign_run_these(const hs_manifest *m, const hs_run_line *const *runs, size_t n,
				  const hs_campaign_opts *o);
/* Asks the running campaign to stop: the runs under way are killed (not
 * counted), what is done stays done. Async-signal-safe. */
HS_API void hs_campaign_stop(void);

#ifdef __cplusplus
}
#endif
#endif
