/* The in-process bench (hilsim/session.h) and live faults: the session's
 * plant against a bare plant stepped by hand, live windows in plant time,
 * the lock-free switch queue across threads, and every refusal. */
#include <string.h>
#include <time.h>

#include "hilsim/abi.h"
#include "hilsim/session.h"
#include "hs_test.h"

static hs_session *manual_session(bool realtime)
{
	hs_session_cfg c;
	hs_session_cfg_defaults(&c);
	c.motor = test_preset("re30-48v");
	c.ecu = HS_SESSION_ECU_MANUAL;
	c.realtime = realtime;
	hs_session *s;
	hs_err e;
	if (hs_session_new(&c, &s, &e))
		fail_msg("session: %s", e.msg);
	return s;
}

static void test_manual_duties_step_the_plant_as_a_bare_plant(void **state)
{
	(void)state;
	hs_session *s = manual_session(false);
	hs_session_set_duty(s, 0, 0.5);
	hs_err e;
	assert_int_equal(hs_session_run(s, 100, &e), HS_OK);
	size_t n;
	const hs_trace_row *r = hs_session_rows(s, &n);
	assert_int_equal(n, 100);

	hs_motor_params p = test_preset("re30-48v");
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-3, false);
	for (size_t k = 0; k < n; k++) {
		double d = 0.5;
		hs_axis_sample smp;
		hs_plant_step(pl, &d, NULL, &smp);
		assert_true(r[k].s.omega_rad_s == smp.omega_rad_s);
		assert_true(r[k].s.count == smp.count);
		assert_true(r[k].t_s == (double)k * 1e-3);
	}
	hs_plant_free(pl);
	assert_true(hs_session_time_s(s) == 0.1);
	hs_session_free(s);
}

static void test_live_window_is_in_plant_time(void **state)
{
	(void)state;
	hs_session *s = manual_session(false);
	hs_err e;
	hs_session_set_duty(s, 0, 0.5);
	assert_int_equal(hs_session_run(s, 50, &e), HS_OK);
	assert_int_equal(hs_session_inject(s, "lock", "locked_rotor", NULL, 0, &e), HS_OK);
	assert_int_equal(hs_session_run(s, 50, &e), HS_OK);
	assert_int_equal(hs_session_clear(s, "lock", &e), HS_OK);
	assert_int_equal(hs_session_run(s, 50, &e), HS_OK);
	size_t n;
	const hs_trace_row *r = hs_session_rows(s, &n);
	assert_int_equal(n, 150);
	for (size_t k = 0; k < n; k++) {
		bool on = k >= 50 && k < 100;
		if ((r[k].faults & 1u) != (on ? 1u : 0u))
			fail_msg("row %zu (t = %g): fault bit %u", k, r[k].t_s, r[k].faults & 1u);
		if (k > 50 && k < 100 && r[k].s.omega_rad_s != 0.0)
			fail_msg("row %zu: the rotor moves while locked", k);
	}
	assert_true(r[149].s.omega_rad_s > 100.0);
	assert_int_equal(hs_session_fault_count(s), 1);
	const hs_fault *f = hs_session_fault(s, 0);
	assert_close(f->at_s, 0.05, 1e-12);
	assert_close(f->duration_s, 0.05, 1e-12);
	assert_string_equal(f->name, "lock");
	hs_session_free(s);
}

static void test_switches_cross_threads_to_the_engine(void **state)
{
	(void)state;
	hs_session *s = manual_session(true);
	hs_err e;
	hs_session_set_duty(s, 0, 0.5);
	if (hs_session_start(s, &e))
		fail_msg("start: %s", e.msg);
	struct timespec ms50 = {0, 50000000};
	nanosleep(&ms50, NULL);
	hs_session_poll(s);
	assert_int_equal(hs_session_inject(s, "lock", "locked_rotor", NULL, 0, &e), HS_OK);
	nanosleep(&ms50, NULL);
	hs_session_poll(s);
	assert_int_equal(hs_session_clear(s, "lock", &e), HS_OK);
	nanosleep(&ms50, NULL);
	hs_session_stop(s);
	const hs_fault *f = hs_session_fault(s, 0);
	assert_non_null(f);
	assert_true(f->at_s > 0 && f->duration_s > 0 && f->duration_s < 1.0);
	size_t n;
	const hs_trace_row *r = hs_session_rows(s, &n);
	assert_true(n > 50);
	size_t locked = 0;
	for (size_t k = 0; k < n; k++) {
		bool on = r[k].t_s >= f->at_s - 1e-9 && r[k].t_s < f->at_s + f->duration_s - 1e-9;
		assert_int_equal(r[k].faults & 1u, on ? 1u : 0u);
		if (on && r[k].t_s > f->at_s + 1e-9) {
			assert_true(r[k].s.omega_rad_s == 0.0);
			locked++;
		}
	}
	assert_true(locked > 0);
	hs_session_free(s);
}

static void test_refusals_name_what_is_wrong(void **state)
{
	(void)state;
	hs_session *s = manual_session(false);
	hs_err e;
	const char *zero[] = {"factor=0"};
	assert_int_equal(hs_session_inject(s, "hot", "resistance_scale", zero, 1, &e),
			 HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "factor = 0: must be within"));
	const char *at[] = {"at_s=0.1"};
	assert_int_not_equal(hs_session_inject(s, "l", "locked_rotor", at, 1, &e), HS_OK);
	assert_non_null(strstr(e.msg, "from inject to clear"));
	const char *extra[] = {"p=0.5"};
	assert_int_not_equal(hs_session_inject(s, "l", "locked_rotor", extra, 1, &e), HS_OK);
	assert_non_null(strstr(e.msg, "p = 0.5: not a key of locked_rotor"));
	const char *noeq[] = {"factor"};
	assert_int_not_equal(hs_session_inject(s, "h", "resistance_scale", noeq, 1, &e), HS_OK);
	assert_non_null(strstr(e.msg, "expected KEY=VALUE"));
	assert_int_not_equal(hs_session_inject(s, "x", "gremlins", NULL, 0, &e), HS_OK);
	assert_non_null(strstr(e.msg, "unknown fault"));
	assert_int_not_equal(hs_session_clear(s, "nothing", &e), HS_OK);
	assert_non_null(strstr(e.msg, "no live fault"));
	/* the queue to the cycle is bounded: a full one refuses, never blocks */
	int k = 0;
	while (hs_session_inject(s, "lock", "locked_rotor", NULL, 0, &e) == HS_OK)
		k++;
	assert_int_equal(k, 64);
	assert_non_null(strstr(e.msg, "already wait for the cycle"));
	assert_int_equal(hs_session_run(s, 1, &e), HS_OK); /* drained: room again */
	assert_int_equal(hs_session_inject(s, "lock", "locked_rotor", NULL, 0, &e), HS_OK);
	/* 32 slots, then a clear message */
	char name[16];
	hs_status st = HS_OK;
	for (k = 0; k < 40 && !st; k++) {
		snprintf(name, sizeof name, "n%d", k);
		st = hs_session_inject(s, name, "index_missing", NULL, 0, &e);
		hs_session_run(s, 1, NULL);
	}
	assert_int_equal(st, HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "fault slots are taken"));
	hs_session_free(s);
}

static void test_struct_sizes_for_bindings(void **state)
{
	(void)state;
	assert_int_equal(hs_struct_size("hs_trace_row"), sizeof(hs_trace_row));
	assert_int_equal(hs_struct_size("hs_session_cfg"), sizeof(hs_session_cfg));
	assert_int_equal(hs_struct_size("nope"), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_manual_duties_step_the_plant_as_a_bare_plant),
	    cmocka_unit_test(test_live_window_is_in_plant_time),
	    cmocka_unit_test(test_switches_cross_threads_to_the_engine),
	    cmocka_unit_test(test_refusals_name_what_is_wrong),
	    cmocka_unit_test(test_struct_sizes_for_bindings),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
