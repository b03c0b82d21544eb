/* Stick/slip Coulomb friction: no chatter at standstill. */
#include "hs_test.h"

static hs_motor_params motor(double L_H)
{
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = L_H;
	p.duty_mode = HS_DUTY_BIPOLAR;
	return p;
}

static void test_rotor_stays_still_under_a_load_below_friction(void **state)
{
	(void)state;
	const double Ls[] = {0.0, 0.513e-3};
	for (int k = 0; k < 2; k++) {
		hs_motor_params p = motor(Ls[k]);
		const hs_solver solvers[] = {HS_SOLVER_ZOH, HS_SOLVER_BACKWARD_EULER,
					     HS_SOLVER_EULER};
		for (int s = 0; s < 3; s++) {
			hs_plant *pl = test_plant(&p, solvers[s], 1e-4, false);
			double duty = 0.0, load = 0.9 * p.tau_coulomb_Nm;
			for (int n = 0; n < 10000; n++) {
				hs_plant_step(pl, &duty, &load, NULL);
				hs_axis_sensor sen;
				hs_plant_sensor(pl, 0, &sen);
				assert_true(sen.omega_rad_s == 0.0);
			}
			assert_int_equal(hs_plant_count_raw(pl, 0), 0);
			/* a load above friction does turn it (backwards: load opposes +) */
			load = 1.5 * p.tau_coulomb_Nm;
			for (int n = 0; n < 100; n++)
				hs_plant_step(pl, &duty, &load, NULL);
			hs_axis_sensor sen;
			hs_plant_sensor(pl, 0, &sen);
			assert_true(sen.omega_rad_s < 0.0);
			hs_plant_free(pl);
		}
	}
}

static void test_coasting_rotor_stops_and_never_changes_sign(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.513e-3);
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-4, false);
	double duty = 0.5;
	for (int n = 0; n < 2000; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	/* Duty 0 puts 0 V on the terminals: back-EMF brakes, then friction stops it. */
	duty = 0.0;
	int sign_changes = 0, zero_steps = 0;
	double prev = 1.0;
	for (int n = 0; n < 20000; n++) {
		hs_plant_step(pl, &duty, NULL, NULL);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		sign_changes += (s.omega_rad_s < 0.0) != (prev < 0.0) && s.omega_rad_s != 0.0;
		zero_steps += s.omega_rad_s == 0.0;
		assert_true(s.omega_rad_s >= 0.0);
		prev = s.omega_rad_s;
	}
	assert_int_equal(sign_changes, 0);
	assert_true(zero_steps > 10000); /* stopped, and stays exactly stopped */
	hs_plant_free(pl);
}

static void test_braking_current_is_negative_when_back_emf_exceeds_voltage(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.0);
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-4, false);
	double duty = 1.0;
	for (int n = 0; n < 3000; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	duty = 0.5;
	hs_axis_sample s;
	hs_plant_step(pl, &duty, NULL, &s);
	/* i = (V - Ke w)/R with w near no-load speed at 48 V and V = 24 V */
	double want = (24.0 - p.Ke_V_s_per_rad * s.omega_rad_s) / p.R_ohm;
	assert_true(s.current_A < 0.0);
	assert_close(s.current_A, want, 1e-12 * fabs(want));
	hs_plant_free(pl);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_rotor_stays_still_under_a_load_below_friction),
	    cmocka_unit_test(test_coasting_rotor_stops_and_never_changes_sign),
	    cmocka_unit_test(test_braking_current_is_negative_when_back_emf_exceeds_voltage),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
