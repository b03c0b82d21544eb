/* Bad duty is clamped and counted; a state that goes non-finite is a
 * visible fault, never a crash and never NaN in the outputs. */
#include "hs_test.h"

static void test_nan_and_out_of_range_duty_are_clamped_and_counted(void **state)
{
	(void)state;
	hs_motor_params p = test_preset("re30-48v");
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-4, false);
	const double in[] = {NAN, INFINITY, -INFINITY, 1.5, -0.5, 0.25, 1.0, 0.0};
	const double want[] = {0.0, 0.0, 0.0, 1.0, 0.0, 0.25, 1.0, 0.0};
	for (size_t k = 0; k < 8; k++) {
		hs_axis_sample s;
		hs_plant_step(pl, &in[k], NULL, &s);
		assert_true(s.duty == want[k]);
		assert_true(s.voltage_V == want[k] * 48.0);
		assert_true(isfinite(s.current_A) && isfinite(s.omega_rad_s));
	}
	hs_axis_counters c;
	hs_plant_counters(pl, 0, &c);
	assert_int_equal(c.duty_nan, 3);
	assert_int_equal(c.duty_clamped, 2);
	hs_plant_free(pl);

	/* bipolar: -0.5 is in range, -1.5 clamps to -1 */
	p.duty_mode = HS_DUTY_BIPOLAR;
	pl = test_plant(&p, HS_SOLVER_ZOH, 1e-4, false);
	hs_axis_sample s;
	double d = -0.5;
	hs_plant_step(pl, &d, NULL, &s);
	assert_true(s.duty == -0.5);
	d = -1.5;
	hs_plant_step(pl, &d, NULL, &s);
	assert_true(s.duty == -1.0);
	hs_plant_counters(pl, 0, &c);
	assert_int_equal(c.duty_clamped, 1);
	hs_plant_free(pl);
}

static void test_forced_unstable_euler_latches_a_fault_not_nan(void **state)
{
	(void)state;
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = 0.0;
	p.tau_coulomb_Nm = 0.0; /* friction's no-reversal rule would tame it */
	/* dt = 1 s is 170x the limit: |1 + a dt| ~ 340 per step, inf in ~125 */
	hs_plant *pl = test_plant(&p, HS_SOLVER_EULER, 1.0, true);
	double duty = 1.0;
	for (int n = 0; n < 400; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	hs_axis_sensor s;
	hs_axis_counters c;
	hs_plant_sensor(pl, 0, &s);
	hs_plant_counters(pl, 0, &c);
	assert_true(s.flags & HS_AXIS_FAULT_NONFINITE);
	assert_true(c.nonfinite_steps > 0);
	assert_true(isfinite(s.omega_rad_s) && isfinite(s.current_A));
	assert_true(isfinite(hs_plant_theta_rad(pl, 0)));
	hs_plant_free(pl);
}

static void test_bank_axes_are_independent_with_their_own_parameters(void **state)
{
	(void)state;
	/* Axis k of a bank must equal a lone plant with axis k's parameters,
	 * bit for bit: 19 axes are two full SIMD blocks of 8 and 3 single
	 * lanes, and a lone axis always takes the single-lane path. */
	enum { N = 19 };
	hs_plant *bank;
	hs_err e;
	assert_int_equal(hs_plant_new(N, &bank, &e), HS_OK);
	hs_motor_params ps[N];
	hs_plant *solo[N];
	for (int k = 0; k < N; k++) {
		ps[k] = test_preset("re30-48v");
		ps[k].J_kg_m2 *= 1.0 + k;
		ps[k].L_H = k % 2 ? 0.0 : 0.513e-3;
		hs_solver s = (hs_solver)(k % 3);
		assert_int_equal(hs_plant_configure(bank, (size_t)k, &ps[k], s, 1e-5, false, &e),
				 HS_OK);
		solo[k] = test_plant(&ps[k], s, 1e-5, false);
	}
	double duty[N], load[N];
	for (int k = 0; k < N; k++) {
		duty[k] = k % 4 == 3 ? 0.0 : 1.0 - 0.05 * k; /* some at rest: stick */
		load[k] = k % 3 == 1 ? 1e-3 * k : 0.0;
	}
	duty[5] = NAN; /* bad duty in a SIMD lane */
	duty[6] = 1.7;
	for (int n = 0; n < 1000; n++) {
		hs_plant_step(bank, duty, load, NULL);
		for (int k = 0; k < N; k++)
			hs_plant_step(solo[k], &duty[k], &load[k], NULL);
	}
	for (int k = 0; k < N; k++) {
		hs_axis_sensor a, b;
		hs_plant_sensor(bank, (size_t)k, &a);
		hs_plant_sensor(solo[k], 0, &b);
		assert_true(a.omega_rad_s == b.omega_rad_s);
		assert_true(a.current_A == b.current_A);
		assert_int_equal(a.count, b.count);
		hs_axis_counters ca, cb;
		hs_plant_counters(bank, (size_t)k, &ca);
		hs_plant_counters(solo[k], 0, &cb);
		assert_int_equal(ca.duty_nan, cb.duty_nan);
		assert_int_equal(ca.duty_clamped, cb.duty_clamped);
		hs_plant_free(solo[k]);
	}
	assert_int_equal(hs_plant_steps(bank), 1000);
	hs_axis_counters c5;
	hs_plant_counters(bank, 5, &c5);
	assert_int_equal(c5.duty_nan, 1000);
	hs_plant_free(bank);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_nan_and_out_of_range_duty_are_clamped_and_counted),
	    cmocka_unit_test(test_forced_unstable_euler_latches_a_fault_not_nan),
	    cmocka_unit_test(test_bank_axes_are_independent_with_their_own_parameters),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
