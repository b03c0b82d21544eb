/* The two-node thermal model against closed forms written here, apart
 * from the plant's matrix exponential: the linear network's step response
 * from its eigenvalues, and the steady state of a held rotor whose R
 * follows the winding (a quadratic). */
#include <stdlib.h>
#include <string.h>

#include "hs_test.h"

/* The re30-48v preset with L = 0 (so a held rotor's current is V/R at
 * once) and thermal data; tempcos as given. */
static hs_motor_params thermal_motor(double aR, double aK)
{
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = 0.0;
	p.Rth_winding_housing_K_per_W = 1.7;
	p.Rth_housing_ambient_K_per_W = 6.0;
	p.tau_winding_s = 16.3;
	p.tau_motor_s = 714.0;
	p.T_ambient_C = 25.0;
	p.T_ref_C = 25.0;
	p.R_tempco_per_K = aR;
	p.Kt_tempco_per_K = aK;
	return p;
}

/* The winding's rise over the ambient at time t under constant losses P,
 * from rest at the ambient: x' = A x + (P/Cw, 0), solved by hand. */
static double winding_rise_closed_form(const hs_motor_params *p, double P, double t)
{
	const double Rwh = p->Rth_winding_housing_K_per_W, Rha = p->Rth_housing_ambient_K_per_W;
	const double Cw = p->tau_winding_s / Rwh, Ch = p->tau_motor_s / Rha;
	const double a = -1.0 / (Rwh * Cw), b = 1.0 / (Rwh * Cw);
	const double c = 1.0 / (Rwh * Ch), d = -(1.0 / Rwh + 1.0 / Rha) / Ch;
	const double tr = a + d, det = a * d - b * c;
	const double s = sqrt(tr * tr / 4.0 - det);
	const double l1 = tr / 2.0 + s, l2 = tr / 2.0 - s;
	/* eigenvectors (b, l - a); steady state ((Rwh + Rha) P, Rha P) */
	const double xw = (Rwh + Rha) * P, xh = Rha * P;
	const double v1w = b, v1h = l1 - a, v2w = b, v2h = l2 - a;
	/* c1 v1 + c2 v2 = -x_ss */
	const double D = v1w * v2h - v2w * v1h;
	const double c1 = (-xw * v2h + xh * v2w) / D, c2 = (-xh * v1w + xw * v1h) / D;
	return xw + c1 * v1w * exp(l1 * t) + c2 * v2w * exp(l2 * t);
}

static void test_constant_losses_follow_the_closed_form(void **state)
{
	(void)state;
	hs_motor_params p = thermal_motor(0.0, 0.0);
	const double dt = 1e-3, duty = 0.1;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, dt, false);
	hs_plant_set_locked(pl, 0, true);
	const double V = duty * p.Vbat_V, P = V * V / p.R_ohm;
	const double at_s[] = {1.0, 10.0, 60.0, 600.0, 3000.0};
	uint64_t n = 0;
	for (size_t k = 0; k < sizeof at_s / sizeof at_s[0]; k++) {
		for (; n < (uint64_t)llround(at_s[k] / dt); n++)
			hs_plant_step(pl, &duty, NULL, NULL);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		const double want = winding_rise_closed_form(&p, P, at_s[k]);
		/* the network is stepped exactly for losses held over each step */
		assert_close(
		    s.winding_C - p.T_ambient_C, want,
		    1e-9 * (p.Rth_winding_housing_K_per_W + p.Rth_housing_ambient_K_per_W) * P);
		assert_close(s.current_A, V / p.R_ohm, 1e-12);
	}
	hs_plant_free(pl);
}

static void test_copper_warms_to_the_quadratics_steady_state(void **state)
{
	(void)state;
	hs_motor_params p = thermal_motor(0.0039, 0.0);
	const double dt = 1e-2, duty = 0.1, V = duty * p.Vbat_V;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, dt, false);
	hs_plant_set_locked(pl, 0, true);
	for (uint64_t n = 0; n < (uint64_t)(20000.0 / dt); n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	/* x (1 + a x) R0 = (Rwh + Rha) V^2, with T_ref at the ambient */
	const double a = p.R_tempco_per_K;
	const double K =
	    (p.Rth_winding_housing_K_per_W + p.Rth_housing_ambient_K_per_W) * V * V / p.R_ohm;
	const double x = (-1.0 + sqrt(1.0 + 4.0 * a * K)) / (2.0 * a);
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	/* R is redone when it moves 1e-5: the rise within 3e-5 of itself */
	assert_close(s.winding_C - p.T_ambient_C, x, 3e-5 * x);
	assert_close(s.current_A, V / (p.R_ohm * (1.0 + a * x)), 3e-5 * V / p.R_ohm);
	/* and it is far from the rise with R held at 25 C: the tempco acts */
	assert_true(K - x > 0.1 * K);
	hs_plant_free(pl);
}

/* A fault on the network (cooling_loss: Rth2 times 3) mid-run: the new
 * steady rise is (Rth1 + 3 Rth2) P, from the temperatures it had. */
static void test_a_cooling_loss_settles_at_its_closed_form(void **state)
{
	(void)state;
	hs_motor_params p = thermal_motor(0.0, 0.0);
	const double dt = 1e-2, duty = 0.1, V = duty * p.Vbat_V, P = V * V / p.R_ohm;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, dt, false);
	hs_plant_set_locked(pl, 0, true);
	for (int n = 0; n < 100000; n++) /* 1000 s: part way up */
		hs_plant_step(pl, &duty, NULL, NULL);
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	const double before = s.winding_C;
	hs_motor_params hot = p; /* as the fault makes it: the capacity tau/Rth2 kept */
	hot.Rth_housing_ambient_K_per_W *= 3.0;
	hot.tau_motor_s *= 3.0;
	hs_discrete d;
	hs_err e;
	assert_int_equal(hs_discretize(&hot, HS_SOLVER_ZOH, dt, false, &d, &e), HS_OK);
	hs_plant_set_coeffs(pl, 0, &d, &hot);
	hs_plant_sensor(pl, 0, &s);
	assert_true(s.winding_C == before); /* the temperatures carry over */
	for (int n = 0; n < 6000000; n++)   /* 60000 s: over 20 of the slower time constant */
		hs_plant_step(pl, &duty, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	const double want =
	    (p.Rth_winding_housing_K_per_W + 3.0 * p.Rth_housing_ambient_K_per_W) * P;
	assert_close(s.winding_C - p.T_ambient_C, want, 1e-6 * want);
	hs_plant_free(pl);
}

static void test_reset_cools_and_a_saved_state_restores(void **state)
{
	(void)state;
	hs_motor_params p = thermal_motor(0.0039, -0.002);
	p.L_H = 0.513e-3;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-3, false);
	double duty = 0.6, load = 0.1;
	for (int n = 0; n < 5000; n++)
		hs_plant_step(pl, &duty, &load, NULL);
	size_t nb = hs_plant_state_bytes(pl);
	unsigned char *saved = malloc(nb);
	hs_plant_save(pl, saved);
	hs_axis_sensor a, b;
	for (int n = 0; n < 3000; n++)
		hs_plant_step(pl, &duty, &load, NULL);
	hs_plant_sensor(pl, 0, &a);
	assert_true(a.winding_C > p.T_ambient_C + 1.0);
	hs_plant_restore(pl, saved);
	for (int n = 0; n < 3000; n++)
		hs_plant_step(pl, &duty, &load, NULL);
	hs_plant_sensor(pl, 0, &b);
	assert_memory_equal(&a.winding_C, &b.winding_C, sizeof a.winding_C);
	assert_memory_equal(&a.omega_rad_s, &b.omega_rad_s, sizeof a.omega_rad_s);
	hs_plant_reset(pl);
	hs_plant_sensor(pl, 0, &a);
	assert_true(a.winding_C == p.T_ambient_C);
	free(saved);
	hs_plant_free(pl);
}

static void test_without_thermal_data_no_temperature(void **state)
{
	(void)state;
	hs_motor_params p = test_preset("re30-48v");
	assert_false(hs_motor_has_thermal(&p));
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-3, false);
	double duty = 0.5;
	hs_axis_sample s;
	hs_plant_step(pl, &duty, NULL, &s);
	assert_true(isnan(s.winding_C));
	hs_plant_free(pl);
}

static void test_config_and_refusals(void **state)
{
	(void)state;
	hs_motor_params p = thermal_motor(0.0039, 0.0);
	hs_err e;
	/* the zoh solver only: the coefficients are redone exactly as R warms */
	hs_plant *pl;
	assert_int_equal(hs_plant_new(1, &pl, &e), HS_OK);
	assert_int_equal(hs_plant_configure(pl, 0, &p, HS_SOLVER_BACKWARD_EULER, 1e-3, false, &e),
			 HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "needs the zoh solver"));
	hs_plant_free(pl);
	/* one thermal key alone is refused, naming what is missing */
	const char *partial = "[motor]\nR_ohm = 2\nL_H = 0\nKt_Nm_per_A = 0.05\n"
			      "Ke_V_s_per_rad = 0.05\nVbat_V = 24\nJ_kg_m2 = 1e-5\n"
			      "[encoder]\ncpr = 2000\n[thermal]\nRth_winding_housing_K_per_W = 2\n";
	hs_motor_params q;
	assert_int_equal(hs_motor_load_string(partial, "partial.ini", &q, &e), HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "Rth_housing_ambient_K_per_W"));
	/* an unknown key in [thermal] names the section and key */
	const char *typo = "[motor]\nR_ohm = 2\nL_H = 0\nKt_Nm_per_A = 0.05\n"
			   "Ke_V_s_per_rad = 0.05\nVbat_V = 24\nJ_kg_m2 = 1e-5\n"
			   "[encoder]\ncpr = 2000\n[thermal]\nRth_winding = 2\n";
	assert_int_equal(hs_motor_load_string(typo, "typo.ini", &q, &e), HS_ERR_PARSE);
	assert_non_null(strstr(e.msg, "[thermal] Rth_winding = 2: unknown key"));
	/* a thermal key while the model is off would be ignored: refused, with its line */
	const char *off = "[motor]\nR_ohm = 2\nL_H = 0\nKt_Nm_per_A = 0.05\n"
			  "Ke_V_s_per_rad = 0.05\nVbat_V = 24\nJ_kg_m2 = 1e-5\n"
			  "[encoder]\ncpr = 2000\n[thermal]\nT_ambient_C = 40\n";
	assert_int_equal(hs_motor_load_string(off, "off.ini", &q, &e), HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "off.ini:11: T_ambient_C = 40: the thermal model is off"));
	/* written and read back: the same numbers */
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	assert_int_equal(hs_motor_write(f, &p, NULL), HS_OK);
	fclose(f);
	assert_int_equal(hs_motor_load_string(buf, "written", &q, &e), HS_OK);
	assert_true(q.Rth_winding_housing_K_per_W == p.Rth_winding_housing_K_per_W &&
		    q.tau_motor_s == p.tau_motor_s && q.R_tempco_per_K == p.R_tempco_per_K &&
		    q.T_ambient_C == p.T_ambient_C);
	free(buf);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_constant_losses_follow_the_closed_form),
	    cmocka_unit_test(test_copper_warms_to_the_quadratics_steady_state),
	    cmocka_unit_test(test_a_cooling_loss_settles_at_its_closed_form),
	    cmocka_unit_test(test_reset_cools_and_a_saved_state_restores),
	    cmocka_unit_test(test_without_thermal_data_no_temperature),
	    cmocka_unit_test(test_config_and_refusals),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
