/* Campaigns: a plan of scenarios times grids times random draws, expanded
 * into numbered runs. A run is one line, "ID<TAB>SCENARIO<TAB>SEED<TAB>
 * NAME=VALUE<TAB>...", whose overrides are `hilsim test --set`'s, so any run
 * is reproduced from its line alone: its seed and its draws come from
 * (campaign seed, run id), never from the order runs complete in.
 *
 * A plan (INI, docs/campaigns.md):
 *   [campaign]  seed = N, draws = N (per grid point; default 1),
 *               scenarios = A.ini, B.ini (relative to the plan),
 *               run_timeout_s = S (default 120)
 *   [grid]      NAME = LO:STEP:HI (inclusive) or NAME = V1, V2, ...
 *   [draw]      NAME = normal(MU, SIGMA) | uniform(LO, HI), optionally
 *               "* nominal": a factor on the scenario's own value (motor keys)
 * Runs are numbered scenario by scenario, grid point by grid point (the
 * first grid key slowest), draw by draw, from 1. Init time only.
 */
#ifndef HILSIM_CAMPAIGN_H
#define HILSIM_CAMPAIGN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS_PLAN_MAX_SCENARIOS 16
#define HS_PLAN_MAX_KEYS      8  /* grid keys, and draw keys */
#define HS_PLAN_MAX_VALUES    64 /* per grid key */
#define HS_RUN_MAX_SETS       (2 * HS_PLAN_MAX_KEYS)
#define HS_PLAN_MAX_RUNS      100000                 /* runs a campaign expands to */
#define HS_RUN_MAX_SEED       1000000000000000000ULL /* a scenario's seed: 1e18 */

typedef struct hs_plan_grid {
	char key[96];
	char value[HS_PLAN_MAX_VALUES][160];
	int n;
} hs_plan_grid;

typedef enum hs_draw_kind { HS_DRAW_NORMAL, HS_DRAW_UNIFORM } hs_draw_kind;

typedef struct hs_plan_draw {
	char key[96];
	hs_draw_kind kind;
	double a, b;  /* mu, sigma or lo, hi */
	bool nominal; /* a factor on the scenario's value ("*F") */
} hs_plan_draw;

typedef struct hs_plan {
	char path[512], dir[512];
	uint64_t seed;
	unsigned draws;
	double run_timeout_s;
	char scenario[HS_PLAN_MAX_SCENARIOS][512]; /* resolved against the plan's folder */
	int n_scenarios;
	hs_plan_grid grid[HS_PLAN_MAX_KEYS];
	int n_grid;
	hs_plan_draw draw[HS_PLAN_MAX_KEYS];
	int n_draw;
} hs_plan;

/* One run. */
typedef struct hs_run_line {
	uint64_t id;
	char scenario[512];
	uint64_t seed;
	int n_sets;
	char set[HS_RUN_MAX_SETS][256]; /* NAME=VALUE, as hilsim test --set */
	int line;                       /* its line in a runs.tsv read back; 0: made */
} hs_run_line;

/* Reads a plan; errors name the file, line, key and value. */
HS_API hs_status hs_plan_load(const char *path, hs_plan *out, hs_err *err);
/* How many runs the plan expands to. */
HS_API uint64_t hs_plan_count(const hs_plan *p);
/* Run id (1..hs_plan_count). */
HS_API void hs_plan_run(const hs_plan *p, uint64_t id, hs_run_line *out);

/* A run's seed: splitmix64 of the campaign seed and the id, 53 bits. */
HS_API uint64_t hs_campaign_seed(uint64_t campaign_seed, uint64_t id);

/* The line (no newline); false if it does not fit. */
HS_API bool hs_run_line_format(const hs_run_line *r, char *buf, size_t cap);
/* Reads a line written by hs_run_line_format; errors name what is wrong. */
HS_API hs_status hs_run_line_parse(const char *line, hs_run_line *out, hs_err *err);

/* The Wilson score interval for pass of n at normal quantile z (1.96 for
 * 95 %): [*lo, *hi]; [0, 1] when n is 0. */
HS_API void hs_wilson(uint64_t pass, uint64_t n, double z, double *lo, double *hi);

#ifdef __cplusplus
}
#endif
#endif
