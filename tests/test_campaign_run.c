/* The campaign runner as a library call (hilsim/campaign_run.h), the way a
 * program other than hilsim runs one: the shipped stuck-timing plan (28
 * runs of encoder-stuck, the reference law in process) on the local engine.
 * Oracle: each run done again here, directly through hs_scenario_run with
 * the run's own overrides and seed; its verdict must be the result's. Then
 * a second call resumes (all done before), and another plan into the same
 * folder is refused. */
#include <ftw.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hilsim/campaign_run.h"
#include "hilsim/run_result.h"
#include "hilsim/scenario.h"
#include "hs_test.h"

#define PLAN HS_SOURCE_DIR "/examples/campaigns/stuck-timing.ini"

typedef struct seen {
	size_t calls, last_done, last_total;
	bool ended;
	int notes;
	char first_note[256];
} seen;

static void on_progress(void *ctx, const hs_campaign_progress *p)
{
	seen *s = ctx;
	s->calls++;
	assert_true(p->done >= s->last_done); /* never goes back */
	s->last_done = p->done;
	s->last_total = p->total;
	s->ended |= p->end;
}

static void on_note(void *ctx, const char *msg)
{
	seen *s = ctx;
	if (s->notes++ == 0)
		snprintf(s->first_note, sizeof s->first_note, "%s", msg);
}

/* The verdict of run r, done here without the runner. */
static const char *direct_verdict(const hs_run_line *r)
{
	const char *sets[HS_RUN_MAX_SETS + 1];
	char seed[64];
	for (int k = 0; k < r->n_sets; k++)
		sets[k] = r->set[k];
	snprintf(seed, sizeof seed, "scenario.seed=%llu", (unsigned long long)r->seed);
	sets[r->n_sets] = seed;
	hs_scenario s;
	hs_err e;
	if (hs_scenario_load_set(r->scenario, sets, r->n_sets + 1, &s, &e))
		fail_msg("run %llu: %s", (unsigned long long)r->id, e.msg);
	hs_scenario_opts o = {0};
	hs_scenario_result res;
	if (hs_scenario_run(&s, &o, &res, &e))
		fail_msg("run %llu: %s", (unsigned long long)r->id, e.msg);
	const char *v = !res.ran ? "error" : res.n_failed ? "fail" : "pass";
	hs_scenario_result_free(&res);
	hs_scenario_free(&s);
	return v;
}

/* A fresh folder (out: its name), the plan's runs and default options. */
static void set_up(char *out, hs_manifest *m, hs_campaign_opts *o)
{
	strcpy(out, "/tmp/hs-campaign-XXXXXX");
	assert_non_null(mkdtemp(out));
	hs_err e;
	assert_int_equal(hs_manifest_load(PLAN, m, &e), HS_OK);
	assert_int_equal(m->n, 28);
	hs_campaign_opts_defaults(o);
	o->out = out;
}

static int remove_one(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
	(void)st, (void)flag, (void)ftw;
	return remove(path);
}

/* The folder and all in it removed (depth first, no shell). */
static void tear_down(const char *out, hs_manifest *m)
{
	hs_manifest_free(m);
	assert_int_equal(nftw(out, remove_one, 16, FTW_DEPTH | FTW_PHYS), 0);
}

static void test_a_campaign_runs_resumes_and_refuses_another_in_its_folder(void **state)
{
	(void)state;
	char out[32];
	hs_manifest m;
	hs_campaign_opts o;
	hs_err e;
	set_up(out, &m, &o);
	seen s = {0};
	o.jobs = 2;
	o.progress = on_progress;
	o.note = on_note;
	o.ctx = &s;
	hs_campaign_outcome oc;
	assert_int_equal(hs_campaign_run(&m, &o, &oc, &e), HS_OK);
	assert_int_equal(oc.runs, 28);
	assert_int_equal(oc.done_before, 0);
	assert_int_equal(oc.missing, 0);
	assert_false(oc.stopped);
	assert_true(s.ended);
	assert_int_equal(s.last_done, 28);
	assert_int_equal(s.last_total, 28);
	assert_non_null(strstr(s.first_note, "28 runs, 0 done before, 28 to run, engine local"));
	for (size_t k = 0; k < m.n; k++) {
		hs_run_result r;
		char why[256];
		assert_int_equal(hs_run_result_read(out, &m.run[k], &r, why, sizeof why),
				 HS_RUN_RESULT_OK);
		const char *want = direct_verdict(&m.run[k]);
		if (strcmp(r.status, want))
			fail_msg("run %zu: the campaign says %s, the run done directly %s", k + 1,
				 r.status, want);
	}

	/* again: everything was done */
	seen s2 = {0};
	o.ctx = &s2;
	assert_int_equal(hs_campaign_run(&m, &o, &oc, &e), HS_OK);
	assert_int_equal(oc.done_before, 28);
	assert_int_equal(oc.missing, 0);
	assert_non_null(strstr(s2.first_note, "28 runs, 28 done before, 0 to run"));

	/* another campaign's runs into the same folder */
	m.run[0].seed++;
	assert_int_equal(hs_campaign_run(&m, &o, &oc, &e), HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "holds another campaign's runs.tsv"));
	tear_down(out, &m);
}

static void test_an_engine_without_its_program_is_refused(void **state)
{
	(void)state;
	char out[32];
	hs_manifest m;
	hs_campaign_opts o;
	hs_err e;
	set_up(out, &m, &o);
	o.engine = HS_ENGINE_PARALLEL; /* and no runner */
	hs_campaign_outcome oc;
	assert_int_equal(hs_campaign_run(&m, &o, &oc, &e), HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "--engine parallel: the program its tasks run"));
	assert_int_equal(oc.missing, 28);
	hs_campaign_engine x;
	assert_int_equal(hs_campaign_engine_from_name("slurm", &x), HS_OK);
	assert_int_equal(x, HS_ENGINE_SLURM);
	assert_int_equal(hs_campaign_engine_from_name("make", &x), HS_ERR_INVALID);
	tear_down(out, &m);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_a_campaign_runs_resumes_and_refuses_another_in_its_folder),
	    cmocka_unit_test(test_an_engine_without_its_program_is_refused),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
