/* Solvers against closed forms: the first-order (L = 0) step response, the
 * second-order (L > 0) response by Sylvester's formula for exp(At), forward
 * Euler's first-order convergence and its stability limit, and backward
 * Euler's stability at large dt and its matrices against LAPACK's dgesv. */
#include <lapacke.h>
#undef I /* complex.h's, which lapacke.h includes */
#include <stdlib.h>
#include <string.h>

#include "hs_test.h"

/* A motor with b and friction non-zero, so that every term is exercised. */
static hs_motor_params motor(double L_H, double tau_c)
{
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = L_H;
	p.b_Nm_s_per_rad = 2e-6;
	p.tau_coulomb_Nm = tau_c;
	return p;
}

/* L = 0: J w' = Kt (V - Ke w)/R - b w - tc  =>  w(t) = w_ss (1 - exp(-t/tau)),
 * theta(t) = w_ss (t - tau (1 - exp(-t/tau))). */
static void first_order(const hs_motor_params *p, double V, double t, double *w, double *th)
{
	double den = p->Kt_Nm_per_A * p->Ke_V_s_per_rad / p->R_ohm + p->b_Nm_s_per_rad;
	double tau = p->J_kg_m2 / den;
	double w_ss = (p->Kt_Nm_per_A * V / p->R_ohm - p->tau_coulomb_Nm) / den;
	*w = w_ss * -expm1(-t / tau);
	*th = w_ss * (t + tau * expm1(-t / tau));
}

static void test_zoh_first_order_matches_closed_form_at_any_dt(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.0, 4e-3);
	double tau = p.J_kg_m2 / (p.Kt_Nm_per_A * p.Ke_V_s_per_rad / p.R_ohm + p.b_Nm_s_per_rad);
	/* Includes dt > 2*tau, where forward Euler diverges. */
	const double dts[] = {1e-6, 1e-5, 1e-4, 1e-3, 2.5 * tau, 10 * tau};
	for (size_t k = 0; k < sizeof dts / sizeof dts[0]; k++) {
		hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, dts[k], false);
		double duty = 0.75;
		int n_steps = (int)(0.03 / dts[k]) + 2;
		for (int n = 1; n <= n_steps; n++) {
			hs_plant_step(pl, &duty, NULL, NULL);
			double w, th;
			first_order(&p, 0.75 * p.Vbat_V, n * dts[k], &w, &th);
			hs_axis_sensor s;
			hs_plant_sensor(pl, 0, &s);
			assert_close(s.omega_rad_s, w, 1e-9 * fabs(w));
			assert_close(hs_plant_theta_rad(pl, 0), th, 1e-9 * fabs(th));
		}
		hs_plant_free(pl);
	}
}

/* L > 0: x' = A x + B u with x = (i, w). Reference by Sylvester's formula
 * for a 2x2 matrix with distinct real eigenvalues p1, p2:
 *   exp(At) = ((A - p2 I) e^{p1 t} - (A - p1 I) e^{p2 t}) / (p1 - p2)
 * and the step response from rest x(t) = A^-1 (exp(At) - I) B u. */
static void second_order(const hs_motor_params *p, double V, double t, double *i, double *w)
{
	double R = p->R_ohm, L = p->L_H, J = p->J_kg_m2;
	double A[2][2] = {{-R / L, -p->Ke_V_s_per_rad / L},
			  {p->Kt_Nm_per_A / J, -p->b_Nm_s_per_rad / J}};
	double Bu[2] = {V / L, -p->tau_coulomb_Nm / J};
	double tr = A[0][0] + A[1][1], det = A[0][0] * A[1][1] - A[0][1] * A[1][0];
	double r = sqrt(tr * tr / 4 - det), p1 = tr / 2 + r, p2 = tr / 2 - r;
	double E[2][2];
	for (int a = 0; a < 2; a++)
		for (int b = 0; b < 2; b++) {
			double I = a == b ? 1.0 : 0.0;
			E[a][b] =
			    ((A[a][b] - p2 * I) * exp(p1 * t) - (A[a][b] - p1 * I) * exp(p2 * t)) /
			    (p1 - p2);
		}
	double y[2] = {(E[0][0] - 1) * Bu[0] + E[0][1] * Bu[1],
		       E[1][0] * Bu[0] + (E[1][1] - 1) * Bu[1]};
	/* A^-1 y */
	*i = (A[1][1] * y[0] - A[0][1] * y[1]) / det;
	*w = (-A[1][0] * y[0] + A[0][0] * y[1]) / det;
}

static void test_zoh_second_order_matches_matrix_exponential(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.513e-3, 0.0); /* linear: no friction switching */
	const double dts[] = {1e-6, 1e-5, 1e-4, 1e-3, 5e-3};
	for (size_t k = 0; k < sizeof dts / sizeof dts[0]; k++) {
		hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, dts[k], false);
		double duty = 0.5, V = 0.5 * p.Vbat_V;
		int n_steps = (int)(0.03 / dts[k]) + 2;
		for (int n = 1; n <= n_steps; n++) {
			hs_plant_step(pl, &duty, NULL, NULL);
			double i, w;
			second_order(&p, V, n * dts[k], &i, &w);
			hs_axis_sensor s;
			hs_plant_sensor(pl, 0, &s);
			/* relative to the signal, floored at 1e-9 of its scale */
			assert_close(s.omega_rad_s, w, 1e-9 * fmax(fabs(w), 1.0));
			assert_close(s.current_A, i, 1e-9 * fmax(fabs(i), 1e-2));
		}
		hs_plant_free(pl);
	}
}

static double euler_max_error(const hs_motor_params *p, double dt)
{
	hs_plant *pl = test_plant(p, HS_SOLVER_EULER, dt, false);
	double duty = 1.0, err = 0.0;
	int n_steps = (int)llround(0.02 / dt);
	for (int n = 1; n <= n_steps; n++) {
		hs_plant_step(pl, &duty, NULL, NULL);
		double w, th;
		first_order(p, p->Vbat_V, n * dt, &w, &th);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		err = fmax(err, fabs(s.omega_rad_s - w));
	}
	hs_plant_free(pl);
	return err;
}

static void test_forward_euler_error_shrinks_linearly_with_dt(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.0, 4e-3);
	double e1 = euler_max_error(&p, 2e-4), e2 = euler_max_error(&p, 1e-4),
	       e3 = euler_max_error(&p, 5e-5);
	assert_true(e1 > 0.0);
	/* first order: halving dt halves the error (to within 10%) */
	assert_close(e1 / e2, 2.0, 0.2);
	assert_close(e2 / e3, 2.0, 0.2);
}

static void test_backward_euler_stays_stable_at_large_dt(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.513e-3, 4e-3);
	/* 0.05 s is ~17 mechanical and ~230 electrical time constants. */
	hs_plant *pl = test_plant(&p, HS_SOLVER_BACKWARD_EULER, 0.05, false);
	double duty = 1.0, prev = 0.0;
	/* steady state of the full model: w = (Kt V/R - tc) / (Kt Ke/R + b) */
	double w_ss = (p.Kt_Nm_per_A * p.Vbat_V / p.R_ohm - p.tau_coulomb_Nm) /
		      (p.Kt_Nm_per_A * p.Ke_V_s_per_rad / p.R_ohm + p.b_Nm_s_per_rad);
	for (int n = 0; n < 40; n++) {
		hs_plant_step(pl, &duty, NULL, NULL);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		assert_true(isfinite(s.omega_rad_s));
		assert_true(s.omega_rad_s <= w_ss * (1 + 1e-12)); /* no overshoot */
		assert_true(s.omega_rad_s >= prev - 1e-9);        /* monotone */
		prev = s.omega_rad_s;
	}
	assert_close(prev, w_ss, 1e-6 * w_ss);
	hs_plant_free(pl);
}

/* Backward Euler's [Ad | Bd] = (I - A dt)^-1 [I | B dt], solved by LAPACK
 * (the reference implementation) on the model of docs/plant.md written out
 * here: it must be what the plant's own 3 x 3 solve gives, bit for bit,
 * over motors from the presets' range and dt from 1 us to 1 s. */
static void test_backward_euler_is_lapack_dgesv_bit_for_bit(void **state)
{
	(void)state;
	srand(7);
	for (int n = 0; n < 2000; n++) {
		hs_motor_params p = motor(0.0, 0.0);
		double u[6];
		for (int k = 0; k < 6; k++)
			u[k] = (double)rand() / RAND_MAX;
		p.R_ohm = 0.05 + 20 * u[0];
		p.L_H = n % 4 ? 1e-5 + 5e-3 * u[1] : 0.0;
		p.Kt_Nm_per_A = p.Ke_V_s_per_rad = 0.002 + 0.5 * u[2];
		p.J_kg_m2 = 1e-7 * pow(1e4, u[3]);
		p.b_Nm_s_per_rad = 1e-6 * u[4];
		double dt = 1e-6 * pow(1e6, u[5]);
		double A[3][3] = {{0}}, B[3][2] = {{0}}, J = p.J_kg_m2;
		if (p.L_H > 0.0) {
			A[0][0] = -p.R_ohm / p.L_H, A[0][1] = -p.Ke_V_s_per_rad / p.L_H;
			A[1][0] = p.Kt_Nm_per_A / J, A[1][1] = -p.b_Nm_s_per_rad / J;
			B[0][0] = 1.0 / p.L_H;
		} else {
			A[1][1] =
			    -(p.Kt_Nm_per_A * p.Ke_V_s_per_rad / p.R_ohm + p.b_Nm_s_per_rad) / J;
			B[1][0] = p.Kt_Nm_per_A / (p.R_ohm * J);
		}
		B[1][1] = -1.0 / J;
		A[2][1] = 1.0 / (2.0 * M_PI);
		double m[9], rhs[15] = {0};
		lapack_int ipiv[3];
		for (int r = 0; r < 3; r++) {
			for (int c = 0; c < 3; c++)
				m[r * 3 + c] = (r == c) - A[r][c] * dt;
			rhs[r * 5 + r] = 1.0;
			rhs[r * 5 + 3] = B[r][0] * dt, rhs[r * 5 + 4] = B[r][1] * dt;
		}
		assert_int_equal(LAPACKE_dgesv(LAPACK_ROW_MAJOR, 3, 5, m, 3, ipiv, rhs, 5), 0);
		hs_discrete d;
		hs_err e;
		assert_int_equal(hs_discretize(&p, HS_SOLVER_BACKWARD_EULER, dt, false, &d, &e),
				 HS_OK);
		for (int r = p.L_H > 0.0 ? 0 : 1; r < 3; r++)
			for (int c = 0; c < 2; c++) {
				assert_memory_equal(&d.a[r][c], &rhs[r * 5 + c], sizeof(double));
				assert_memory_equal(&d.b[r][c], &rhs[r * 5 + 3 + c],
						    sizeof(double));
			}
	}
}

static void test_unstable_euler_is_refused_with_the_limit_in_seconds(void **state)
{
	(void)state;
	hs_motor_params p = motor(0.0, 0.0);
	/* L = 0: single pole a = -(Kt Ke/R + b)/J, limit 2/|a|. */
	double limit =
	    2.0 * p.J_kg_m2 / (p.Kt_Nm_per_A * p.Ke_V_s_per_rad / p.R_ohm + p.b_Nm_s_per_rad);
	hs_discrete d;
	hs_err e;
	assert_int_equal(hs_discretize(&p, HS_SOLVER_EULER, limit * 1.01, false, &d, &e),
			 HS_ERR_UNSTABLE);
	const char *at = strstr(e.msg, "below ");
	assert_non_null(at);
	double printed = strtod(at + 6, NULL);
	assert_close(printed, limit, 1e-5 * limit);
	assert_int_equal(hs_discretize(&p, HS_SOLVER_EULER, limit * 0.99, false, &d, &e), HS_OK);
	/* --force overrides */
	assert_int_equal(hs_discretize(&p, HS_SOLVER_EULER, limit * 1.01, true, &d, &e), HS_OK);

	/* L > 0: the fastest pole, from s^2 + (R/L + b/J) s + (R b + Kt Ke)/(L J). */
	p.L_H = 0.513e-3;
	double a1 = p.R_ohm / p.L_H + p.b_Nm_s_per_rad / p.J_kg_m2;
	double a0 =
	    (p.R_ohm * p.b_Nm_s_per_rad + p.Kt_Nm_per_A * p.Ke_V_s_per_rad) / (p.L_H * p.J_kg_m2);
	double fastest = (a1 + sqrt(a1 * a1 - 4 * a0)) / 2;
	limit = fmin(2.0 / fastest, 2.0 * p.L_H / p.R_ohm); /* also the held-rotor pole R/L */
	assert_int_equal(hs_discretize(&p, HS_SOLVER_EULER, limit, false, &d, &e), HS_ERR_UNSTABLE);
	at = strstr(e.msg, "below ");
	assert_non_null(at);
	assert_close(strtod(at + 6, NULL), limit, 1e-5 * limit);
	assert_int_equal(hs_discretize(&p, HS_SOLVER_EULER, limit * 0.999, false, &d, &e), HS_OK);
}

static void test_zoh_and_backward_euler_accept_any_dt_but_not_bad_dt(void **state)
{
	(void)state;
	/* zoh and backward Euler are always accepted, whatever dt */
	hs_motor_params p = motor(0.513e-3, 0.0);
	hs_discrete d;
	hs_err e;
	assert_int_equal(hs_discretize(&p, HS_SOLVER_ZOH, 1.0, false, &d, &e), HS_OK);
	assert_int_equal(hs_discretize(&p, HS_SOLVER_BACKWARD_EULER, 1.0, false, &d, &e), HS_OK);
	assert_int_equal(hs_discretize(&p, HS_SOLVER_ZOH, 0.0, false, &d, &e), HS_ERR_INVALID);
	assert_int_equal(hs_discretize(&p, HS_SOLVER_ZOH, NAN, false, &d, &e), HS_ERR_INVALID);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_zoh_first_order_matches_closed_form_at_any_dt),
	    cmocka_unit_test(test_zoh_second_order_matches_matrix_exponential),
	    cmocka_unit_test(test_forward_euler_error_shrinks_linearly_with_dt),
	    cmocka_unit_test(test_backward_euler_stays_stable_at_large_dt),
	    cmocka_unit_test(test_backward_euler_is_lapack_dgesv_bit_for_bit),
	    cmocka_unit_test(test_unstable_euler_is_refused_with_the_limit_in_seconds),
	    cmocka_unit_test(test_zoh_and_backward_euler_accept_any_dt_but_not_bad_dt),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
