/* Campaign plans, runs and the Wilson interval, against hand-computed
 * values. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hs_test.h"

#include "hilsim/campaign.h"

static const char *write_plan(const char *text)
{
	static char path[] = "/tmp/hs-plan-XXXXXX.ini";
	strcpy(path, "/tmp/hs-plan-XXXXXX.ini");
	int fd = mkstemps(path, 4);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
	close(fd);
	return path;
}

/* Wilson (1927): centre (p + z^2/2n) / (1 + z^2/n), half-width
 * z / (1 + z^2/n) sqrt(p(1-p)/n + z^2/4n^2); worked by hand for z = 1.96. */
static void test_wilson_hand_computed(void **state)
{
	(void)state;
	double lo, hi;
	hs_wilson(8, 10, 1.96, &lo, &hi); /* centre 0.716738, half 0.226581 */
	assert_close(lo, 0.49016, 1e-5);
	assert_close(hi, 0.943319, 1e-5);
	hs_wilson(0, 10, 1.96, &lo, &hi); /* 0 and z^2 / (n + z^2) */
	assert_close(lo, 0.0, 1e-12);
	assert_close(hi, 3.8416 / 13.8416, 1e-9);
	hs_wilson(10, 10, 1.96, &lo, &hi);
	assert_close(lo, 10.0 / 13.8416, 1e-9);
	assert_close(hi, 1.0, 1e-12);
	hs_wilson(0, 0, 1.96, &lo, &hi);
	assert_true(lo == 0.0 && hi == 1.0);
}

static void test_plan_grid_draws_and_numbering(void **state)
{
	(void)state;
	const char *p = write_plan("[campaign]\nseed = 7\ndraws = 3\nscenarios = a.ini, /x/b.ini\n"
				   "[grid]\nfault.f.at_s = 0.2:0.1:0.5\necu.kind = builtin\n"
				   "[draw]\nmotor.R_ohm = normal(1.0, 0.05) * nominal\n"
				   "motor.J_kg_m2 = uniform(1e-5, 2e-5)\n");
	hs_plan plan;
	hs_err err;
	assert_int_equal(hs_plan_load(p, &plan, &err), HS_OK);
	assert_int_equal(plan.grid[0].n, 4); /* 0.2 0.3 0.4 0.5, the end included */
	assert_string_equal(plan.grid[0].value[3], "0.5");
	assert_int_equal(hs_plan_count(&plan), 2 * 4 * 1 * 3);
	hs_run_line r, again;
	hs_plan_run(&plan, 1, &r);
	assert_string_equal(r.set[0], "fault.f.at_s=0.2");
	assert_string_equal(r.set[1], "ecu.kind=builtin");
	assert_true(r.set[2][strlen("motor.R_ohm=")] == '*'); /* a factor on the nominal */
	assert_non_null(strstr(r.scenario, "/a.ini"));
	hs_plan_run(&plan, 4, &r); /* the 2nd grid point's first draw */
	assert_string_equal(r.set[0], "fault.f.at_s=0.3");
	hs_plan_run(&plan, 13, &r); /* the second scenario */
	assert_string_equal(r.scenario, "/x/b.ini");
	/* the same id: the same line, seed and draws, whatever ran before */
	hs_plan_run(&plan, 17, &r);
	hs_plan_run(&plan, 2, &again);
	hs_plan_run(&plan, 17, &again);
	assert_memory_equal(&r, &again, sizeof r);
	assert_int_equal(r.seed, hs_campaign_seed(7, 17));
	/* draws within their law: uniform in range; normal factors near 1 */
	for (uint64_t id = 1; id <= hs_plan_count(&plan); id++) {
		hs_plan_run(&plan, id, &r);
		double f = atof(strchr(r.set[2], '*') + 1), j = atof(strchr(r.set[3], '=') + 1);
		assert_true(f > 1.0 - 6 * 0.05 && f < 1.0 + 6 * 0.05);
		assert_true(j >= 1e-5 && j <= 2e-5);
	}
	/* a line round trip */
	char line[4096];
	assert_true(hs_run_line_format(&r, line, sizeof line));
	assert_int_equal(hs_run_line_parse(line, &again, &err), HS_OK);
	assert_memory_equal(&r, &again, sizeof r);
	unlink(p);
}

static void test_seeds_distinct_and_bounded(void **state)
{
	(void)state;
	uint64_t *s = calloc(10000, sizeof *s);
	for (uint64_t id = 1; id <= 10000; id++) {
		s[id - 1] = hs_campaign_seed(42, id);
		assert_true(s[id - 1] <= (uint64_t)1e18); /* a scenario's seed range */
	}
	for (int a = 0; a < 10000; a += 97)
		for (int b = a + 1; b < 10000; b++)
			assert_true(s[a] != s[b]);
	assert_true(hs_campaign_seed(42, 5) != hs_campaign_seed(43, 5));
	free(s);
}

static void expect_error(const char *text, const char *needle)
{
	const char *p = write_plan(text);
	hs_plan plan;
	hs_err err;
	assert_int_not_equal(hs_plan_load(p, &plan, &err), HS_OK);
	if (!strstr(err.msg, needle))
		fail_msg("'%s' does not say '%s'", err.msg, needle);
	unlink(p);
}

static void test_plan_errors_name_line_key_value(void **state)
{
	(void)state;
	expect_error("[campaign]\nscenarios = a.ini\n[grid]\nfault.x.at_s = 0.5:0:1\n",
		     ":4: fault.x.at_s = 0.5:0:1");
	expect_error("[campaign]\nscenarios = a.ini\n[draw]\nmotor.R_ohm = gauss(1, 2)\n",
		     ":4: motor.R_ohm = gauss(1, 2): must be normal");
	expect_error("[campaign]\nscenarios = a.ini\ndraws = 0\n", ":3: draws = 0");
	expect_error("[campaign]\nseed = 1\n", "scenarios = ...: none given");
	expect_error("[campaign]\nscenarios = a.ini\n[grids]\n", "unknown section");
	expect_error("[campaign]\nscenarios = a.ini\n[grid]\nk = 1,2\n[draw]\nk = uniform(0, 1)\n",
		     "given twice");
	hs_run_line r;
	hs_err err;
	assert_int_not_equal(hs_run_line_parse("x\ta.ini\t3", &r, &err), HS_OK);
	assert_int_not_equal(hs_run_line_parse("1\ta.ini\t3\tnoequals", &r, &err), HS_OK);
}

/* Counts that would wrap, seeds that would clamp, values that would split
 * a run line: each refused, naming the key and value. */
static void test_plan_counts_seeds_and_tabs_refused(void **state)
{
	(void)state;
	/* 8 keys x 64 values x 65536 draws = 2^64 runs: wrapped to 0 before */
	char plan[8192] = "[campaign]\nscenarios = a.ini\ndraws = 65536\n[grid]\n";
	for (int k = 0; k < 8; k++)
		snprintf(plan + strlen(plan), sizeof plan - strlen(plan), "k%d = 1:1:64\n", k);
	expect_error(plan, "1.845e+19 runs, more than a campaign's 100000");
	expect_error("[campaign]\nscenarios = a.ini\ndraws = 100001\n", ":3: draws = 100001");
	expect_error("[campaign]\nscenarios = a.ini\nseed = 99999999999999999999999\n",
		     ":3: seed = 99999999999999999999999");
	expect_error("[campaign]\nscenarios = a.ini\nseed = +3\n", ":3: seed = +3");
	expect_error("[campaign]\nscenarios = a.ini\nseed = -1\n", ":3: seed = -1");
	expect_error("[campaign]\nscenarios = a.ini\n[grid]\nk = 1, a\tb\n",
		     "k = 1, a\tb: a value holds a tab");
	/* 100000 runs exactly are a campaign */
	const char *p = write_plan("[campaign]\nscenarios = a.ini\ndraws = 2000\n[grid]\nk = "
				   "1:1:50\n");
	hs_plan pl;
	hs_err err;
	assert_int_equal(hs_plan_load(p, &pl, &err), HS_OK);
	assert_int_equal(hs_plan_count(&pl), 100000);
	unlink(p);
}

/* A run line is read strictly: digits alone for id and seed, no empty
 * field (two tabs), no control character, no overflow. */
static void test_run_line_parsed_strictly(void **state)
{
	(void)state;
	hs_run_line r;
	hs_err err;
	assert_int_equal(hs_run_line_parse("3\ta.ini\t7\tk=v\r\n", &r, &err), HS_OK);
	assert_true(r.id == 3 && r.seed == 7 && r.n_sets == 1 && !strcmp(r.set[0], "k=v"));
	static const char *const bad[] = {
	    "+3\ta.ini\t7",        " 4\ta.ini\t7",
	    "4 \ta.ini\t7",        "0\ta.ini\t7",
	    "-1\ta.ini\t7",        "99999999999999999999999\ta.ini\t7",
	    "0x10\ta.ini\t7",      "3\ta.ini\t1000000000000000001",
	    "3\ta.ini\t7\t\tk=v",  "3\t\ta.ini\t7",
	    "3\ta.ini\t7\tk=a\rb", "3\ta.ini\t7\tk=v\n\n"};
	for (size_t k = 0; k < sizeof bad / sizeof *bad; k++)
		if (hs_run_line_parse(bad[k], &r, &err) == HS_OK)
			fail_msg("run line '%s' was taken (id %llu)", bad[k],
				 (unsigned long long)r.id);
	assert_int_equal(
	    hs_run_line_parse("18446744073709551615\ta.ini\t1000000000000000000", &r, &err), HS_OK);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_wilson_hand_computed),
	    cmocka_unit_test(test_plan_grid_draws_and_numbering),
	    cmocka_unit_test(test_seeds_distinct_and_bounded),
	    cmocka_unit_test(test_plan_errors_name_line_key_value),
	    cmocka_unit_test(test_plan_counts_seeds_and_tabs_refused),
	    cmocka_unit_test(test_run_line_parsed_strictly),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
