/* The power stage ([driver]) against closed forms written here: a held
 * rotor's periodic PWM current (a scalar RL circuit stepped interval by
 * interval), the averaged voltages of dead time and diodes, the steady
 * speed of a locked anti-phase bridge, a coasting rotor's spin-down on
 * its viscous friction alone, and a current held at the limit. */
#include <stdlib.h>
#include <string.h>

#include "hs_test.h"

/* The small 12 V motor of tests/ident (L/R = 75 us), without Coulomb
 * friction unless asked, with a power stage. */
static hs_motor_params small_motor(hs_drive_mode drive)
{
	hs_motor_params p;
	hs_err e;
	const char *text = "[motor]\nR_ohm = 8\nL_H = 0.6e-3\nKt_Nm_per_A = 0.0125\n"
			   "Ke_V_s_per_rad = 0.0125\nVbat_V = 12\nJ_kg_m2 = 1.2e-6\n"
			   "b_Nm_s_per_rad = 1e-7\n[encoder]\ncpr = 512\n";
	if (hs_motor_load_string(text, "small", &p, &e))
		fail_msg("%s", e.msg);
	p.drive = drive;
	return p;
}

static hs_plant *plant_or_fail(const hs_motor_params *p, double dt)
{
	return test_plant(p, HS_SOLVER_ZOH, dt, false);
}

/* A scalar RL circuit through a list of intervals (V held over each):
 * i(t) = V/R + (i0 - V/R) exp(-t R/L). */
static double rl(double i, double V, double t, double R, double L)
{
	return V / R + (i - V / R) * exp(-t * R / L);
}

/* The held rotor's periodic current at the period's start: the fixed point
 * of the period's map, which is affine (i -> g i + c). */
static double periodic_start(const double *len, const double *V, int n, double R, double L)
{
	double c = 0.0, g = 1.0;
	for (int k = 0; k < n; k++) {
		c = rl(c, V[k], len[k], R, L);
		g *= exp(-len[k] * R / L);
	}
	return c / (1.0 - g);
}

/* A sign-magnitude period's intervals, centre-aligned: off (1-d)T/2, on
 * dT, off (1-d)T/2, and their voltages. */
static void sm_period(double d, double T, double vbat, double len[3], double V[3])
{
	len[0] = len[2] = (1 - d) * T / 2, len[1] = d * T;
	V[0] = V[2] = 0.0, V[1] = vbat;
}

/* The plant of p switching at f, its rotor held. */
static hs_plant *held_switching(hs_motor_params *p, double f, double dt)
{
	p->pwm_hz = f;
	p->resolve = HS_RESOLVE_SWITCHING;
	hs_plant *pl = plant_or_fail(p, dt);
	hs_plant_set_locked(pl, 0, true);
	return pl;
}

static void test_held_rotor_ripple_is_the_rl_circuits(void **state)
{
	(void)state;
	const double dt = 1e-3, f = 20e3, T = 1.0 / f, d = 0.3;
	const double points[] = {0.0, 0.5, 0.25};
	for (size_t q = 0; q < 3; q++) {
		hs_motor_params p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
		p.sample_point = points[q];
		hs_plant *pl = held_switching(&p, f, dt);
		for (int n = 0; n < 20; n++)
			hs_plant_step(pl, &d, NULL, NULL);
		double len[3], V[3];
		sm_period(d, T, p.Vbat_V, len, V);
		const double i0 = periodic_start(len, V, 3, p.R_ohm, p.L_H);
		/* the sample: the RL circuit from the period's start to the point */
		double i = i0, t = points[q] * T;
		for (int k = 0; k < 3 && t > 0.0; k++) {
			double h = fmin(t, len[k]);
			i = rl(i, V[k], h, p.R_ohm, p.L_H);
			t -= h;
		}
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		assert_close(s.current_A, i, 1e-12);
		/* the period's peak, at the end of the on interval, is above the mean */
		const double peak =
		    rl(rl(i0, 0.0, len[0], p.R_ohm, p.L_H), p.Vbat_V, len[1], p.R_ohm, p.L_H);
		assert_true(peak > d * p.Vbat_V / p.R_ohm);
		/* the state at the step's end is the period's start; the
		 * trace's row carries what the ECU read as well */
		hs_axis_sample pre;
		hs_plant_step(pl, &d, NULL, &pre);
		assert_close(pre.current_A, i0, 1e-12);
		assert_close(pre.current_sampled_A, i, 1e-12);
		hs_plant_free(pl);
	}
	/* averaged, or without a stage, there is no ripple: no such column */
	for (int k = 0; k < 2; k++) {
		hs_motor_params p = small_motor(k ? HS_DRIVE_SIGN_MAGNITUDE : HS_DRIVE_IDEAL);
		p.pwm_hz = k ? f : 0.0;
		hs_plant *pl = plant_or_fail(&p, dt);
		hs_axis_sample pre;
		hs_plant_step(pl, &d, NULL, &pre);
		hs_plant_step(pl, &d, NULL, &pre);
		assert_true(isnan(pre.current_sampled_A) && pre.current_A > 0.0);
		hs_plant_free(pl);
	}
}

/* The integral of (A + B exp(-t/tau))^2 over [0, t]. */
static double sq_exp_integral(double A, double B, double tau, double t)
{
	return A * A * t + 2 * A * B * tau * (1 - exp(-t / tau)) +
	       B * B * tau / 2 * (1 - exp(-2 * t / tau));
}

/* With a thermal model, the held rotor's PWM current heats the winding by
 * its mean square over the period, ripple and all: the steady rise is
 * (Rwh + Rha) R <i^2>, <i^2> integrated here in closed form over the RL
 * circuit's periodic current. (From the step's ends alone, as without a
 * power stage, the rise came out 5.0 % low here; from the segments, as
 * for a current linear in each, 0.16 % high; their Hermite cubic gives
 * 2.6e-6 low.) */
static void test_ripple_losses_heat_the_winding(void **state)
{
	(void)state;
	const double dt = 1e-3, f = 20e3, T = 1.0 / f, d = 0.3;
	hs_motor_params p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
	p.Rth_winding_housing_K_per_W = 1.7;
	p.Rth_housing_ambient_K_per_W = 6.0;
	p.tau_winding_s = 0.005; /* fast, so that 2 s reach the steady state */
	p.tau_motor_s = 0.05;
	p.T_ambient_C = 25.0;
	p.T_ref_C = 25.0;
	p.R_tempco_per_K = 0.0; /* R stays R: the losses are constant */
	p.Kt_tempco_per_K = 0.0;
	hs_plant *pl = held_switching(&p, f, dt);
	for (int n = 0; n < 2000; n++)
		hs_plant_step(pl, &d, NULL, NULL);
	double len[3], V[3];
	sm_period(d, T, p.Vbat_V, len, V);
	const double tau = p.L_H / p.R_ohm;
	double i = periodic_start(len, V, 3, p.R_ohm, p.L_H), sq = 0.0;
	for (int k = 0; k < 3; k++) {
		const double A = V[k] / p.R_ohm;
		sq += sq_exp_integral(A, i - A, tau, len[k]);
		i = rl(i, V[k], len[k], p.R_ohm, p.L_H);
	}
	const double rise =
	    (p.Rth_winding_housing_K_per_W + p.Rth_housing_ambient_K_per_W) * p.R_ohm * sq / T;
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	print_message("winding rise %.9g K, closed form %.9g K (%.3g)\n", s.winding_C - 25.0, rise,
		      (s.winding_C - 25.0) / rise - 1);
	assert_close(s.winding_C - 25.0, rise, 2e-5 * rise);
	hs_plant_free(pl);
}

static void test_dead_time_and_diodes(void **state)
{
	(void)state;
	const double dt = 1e-3, f = 20e3, T = 1.0 / f, td = 1e-6, Vd = 0.7, d = 0.3;
	/* switching: the dead intervals carry the current in the low diode
	 * (i > 0): -Vd for td at each edge, split evenly about it */
	hs_motor_params p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
	p.pwm_hz = f;
	p.dead_time_s = td;
	p.V_diode_V = Vd;
	p.resolve = HS_RESOLVE_SWITCHING;
	hs_plant *pl = plant_or_fail(&p, dt);
	hs_plant_set_locked(pl, 0, true);
	for (int n = 0; n < 20; n++)
		hs_plant_step(pl, &d, NULL, NULL);
	const double H = d * T - td, Lo = (1 - d) * T - td;
	const double len[] = {Lo / 2, td, H, td, Lo / 2};
	const double V[] = {0.0, -Vd, p.Vbat_V, -Vd, 0.0};
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	assert_close(s.current_A, periodic_start(len, V, 5, p.R_ohm, p.L_H), 1e-12);
	hs_plant_free(pl);

	/* averaged: V = d Vbat - (td/T)(Vbat + 2 Vd) while i > 0; a held
	 * rotor's current settles at V/R */
	p.resolve = HS_RESOLVE_AVERAGE;
	pl = plant_or_fail(&p, dt);
	hs_plant_set_locked(pl, 0, true);
	for (int n = 0; n < 10; n++)
		hs_plant_step(pl, &d, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	const double Vp = d * p.Vbat_V - td / T * (p.Vbat_V + 2 * Vd);
	assert_close(s.current_A, Vp / p.R_ohm, 1e-12);
	assert_close(s.voltage_V, Vp, 1e-9);
	/* a pulse shorter than the dead time: the high side never turns on,
	 * the low diode's drop alone drives i < 0 but the high diode's window
	 * holds it at 0: no current at all */
	const double tiny = 0.5 * td / T;
	for (int n = 0; n < 10; n++)
		hs_plant_step(pl, &tiny, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	assert_true(s.current_A == 0.0);
	hs_plant_free(pl);
}

static void test_locked_antiphase_steady_speed(void **state)
{
	(void)state;
	const double dt = 1e-3, duty[] = {0.75, 0.5, 0.2};
	for (size_t q = 0; q < 3; q++) {
		hs_motor_params p = small_motor(HS_DRIVE_LOCKED_ANTIPHASE);
		hs_plant *pl = plant_or_fail(&p, dt);
		for (int n = 0; n < 3000; n++) /* 49 mechanical time constants */
			hs_plant_step(pl, &duty[q], NULL, NULL);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		const double V = (2 * duty[q] - 1) * p.Vbat_V;
		const double w = p.Kt_Nm_per_A * V /
				 (p.R_ohm * p.b_Nm_s_per_rad + p.Kt_Nm_per_A * p.Ke_V_s_per_rad);
		assert_close(s.omega_rad_s, w, 1e-9 * (fabs(w) + 1.0));
		assert_close(s.voltage_V, V, 1e-12);
		hs_plant_free(pl);
	}
}

/* p's plant at full duty for 0.5 s, then one step at duty 0; s its sensor. */
static hs_plant *full_then_zero(const hs_motor_params *p, double dt, hs_axis_sensor *s)
{
	const double one = 1.0, zero = 0.0;
	hs_plant *pl = plant_or_fail(p, dt);
	for (int n = 0; n < 500; n++)
		hs_plant_step(pl, &one, NULL, NULL);
	hs_plant_step(pl, &zero, NULL, NULL);
	hs_plant_sensor(pl, 0, s);
	return pl;
}

static void test_coast_freewheels_then_spins_down_on_friction(void **state)
{
	(void)state;
	const double dt = 1e-3, zero = 0.0;
	hs_motor_params p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
	p.zero_duty = HS_ZERO_DUTY_COAST;
	p.V_diode_V = 0.7;
	hs_axis_sensor s;
	hs_plant *pl = full_then_zero(&p, dt, &s);
	assert_true(s.current_A == 0.0); /* the current dies within the step */
	/* no current, no Coulomb friction: J dw/dt = -b w, w falls by exp(-b dt/J) */
	double w0 = s.omega_rad_s;
	for (int n = 1; n <= 100; n++) {
		hs_plant_step(pl, &zero, NULL, NULL);
		hs_plant_sensor(pl, 0, &s);
		assert_true(s.current_A == 0.0);
		const double want = w0 * exp(-p.b_Nm_s_per_rad / p.J_kg_m2 * n * dt);
		assert_close(s.omega_rad_s, want, 1e-12 * w0);
		/* the open terminals show the back-EMF, its mean over the step */
		assert_close(s.voltage_V, p.Ke_V_s_per_rad * s.omega_rad_s,
			     1e-3 * p.Ke_V_s_per_rad * s.omega_rad_s);
	}
	hs_plant_free(pl);
	/* brake instead: the back-EMF drives a braking current */
	p.zero_duty = HS_ZERO_DUTY_BRAKE;
	pl = full_then_zero(&p, dt, &s);
	assert_true(s.current_A < -0.5);
	hs_plant_free(pl);
}

static void test_current_limit_holds_and_counts(void **state)
{
	(void)state;
	const double dt = 1e-4, one = 1.0, ilim = 0.5;
	hs_motor_params p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
	p.current_limit_A = ilim;
	/* a held rotor: V/R = 1.5 A would flow; the limit holds 0.5 A */
	hs_plant *pl = plant_or_fail(&p, dt);
	hs_plant_set_locked(pl, 0, true);
	hs_axis_sensor s;
	hs_axis_counters c;
	for (int n = 1; n <= 5; n++) {
		hs_plant_step(pl, &one, NULL, NULL);
		hs_plant_sensor(pl, 0, &s);
		assert_close(s.current_A, ilim, 1e-15);
		assert_true(s.flags & HS_AXIS_CURRENT_LIMITED);
		/* the terminals hold R i once it is reached (within the first
		 * step: 12 V until then) */
		if (n > 1)
			assert_close(s.voltage_V, p.R_ohm * ilim, 1e-9);
		else
			assert_true(s.voltage_V > p.R_ohm * ilim && s.voltage_V < p.Vbat_V);
	}
	hs_plant_counters(pl, 0, &c);
	assert_int_equal(c.current_limited, 5);
	hs_plant_free(pl);

	/* turning: the torque Kt ilim held, J dw/dt = Kt ilim - b w */
	pl = plant_or_fail(&p, dt);
	for (int n = 0; n < 3; n++)
		hs_plant_step(pl, &one, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	const double w0 = s.omega_rad_s, wss = p.Kt_Nm_per_A * ilim / p.b_Nm_s_per_rad;
	for (int n = 1; n <= 20; n++) {
		hs_plant_step(pl, &one, NULL, NULL);
		hs_plant_sensor(pl, 0, &s);
		assert_close(s.current_A, ilim, 1e-15);
		const double want = wss + (w0 - wss) * exp(-p.b_Nm_s_per_rad / p.J_kg_m2 * n * dt);
		assert_close(s.omega_rad_s, want, 1e-9 * fabs(want));
	}
	hs_plant_free(pl);

	/* without a limit no flag, no count */
	p.current_limit_A = 0.0;
	pl = plant_or_fail(&p, dt);
	hs_plant_step(pl, &one, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	hs_plant_counters(pl, 0, &c);
	assert_false(s.flags & HS_AXIS_CURRENT_LIMITED);
	assert_int_equal(c.current_limited, 0);
	hs_plant_free(pl);

	/* switching, at full duty: the comparator ends each period's on time
	 * when the current reaches the limit; the current never passes it */
	p = small_motor(HS_DRIVE_SIGN_MAGNITUDE);
	p.current_limit_A = ilim;
	p.pwm_hz = 20e3;
	p.resolve = HS_RESOLVE_SWITCHING;
	p.sample_point = 0.999;
	pl = plant_or_fail(&p, 1e-3);
	hs_plant_set_locked(pl, 0, true);
	for (int n = 0; n < 20; n++) {
		hs_plant_step(pl, &one, NULL, NULL);
		hs_plant_sensor(pl, 0, &s);
		assert_true(s.current_A <= ilim * (1 + 1e-12));
		assert_true(s.flags & HS_AXIS_CURRENT_LIMITED);
	}
	/* the chop at ilim, then V = 0 to the period's end: the sample just
	 * before the end lies on that decay (the chop instant from the RL
	 * circuit: the periodic start i0 rises to ilim under Vbat) */
	const double T = 1.0 / 20e3, tau = p.L_H / p.R_ohm, Iss = p.Vbat_V / p.R_ohm;
	/* i0 = ilim exp(-(T - t_on)/tau), t_on = tau ln((Iss - i0)/(Iss - ilim)):
	 * solved by fixed-point iteration, which contracts here */
	double i0 = 0.0;
	for (int it = 0; it < 200; it++) {
		const double t_on = tau * log((Iss - i0) / (Iss - ilim));
		i0 = ilim * exp(-(T - t_on) / tau);
	}
	const double t_on = tau * log((Iss - i0) / (Iss - ilim));
	assert_close(s.current_A, ilim * exp(-(0.999 * T - t_on) / tau), 1e-9);
	hs_plant_free(pl);
}

static void test_config_refusals_and_round_trip(void **state)
{
	(void)state;
	const char *base = "[motor]\nR_ohm = 8\nL_H = 0.6e-3\nKt_Nm_per_A = 0.0125\n"
			   "Ke_V_s_per_rad = 0.0125\nVbat_V = 12\nJ_kg_m2 = 1.2e-6\n"
			   "[encoder]\ncpr = 512\n";
	const struct {
		const char *extra, *want;
	} bad[] = {
	    {"[driver]\npwm_hz = 20000\n", "pwm_hz = 20000: the power stage is off"},
	    {"[driver]\ndrive = half-bridge\n", "drive = 'half-bridge': must be ideal, sign-"},
	    {"[driver]\ndrive = locked-antiphase\nzero_duty = coast\n", "zero_duty = coast"},
	    {"[driver]\ndrive = sign-magnitude\ndead_time_s = 1e-6\n", "pwm_hz = 0"},
	    {"[driver]\ndrive = sign-magnitude\npwm_hz = 20000\nsample_point = 0.5\n",
	     "sample_point = 0.5"},
	    {"[driver]\ndrive = sign-magnitude\npwm_hz = 20000\ndead_time_s = 2e-5\n",
	     "dead_time_s = 2e-05"},
	};
	char text[1024];
	hs_motor_params p;
	hs_err e;
	for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
		snprintf(text, sizeof text, "%s%s", base, bad[k].extra);
		assert_int_not_equal(hs_motor_load_string(text, "d.ini", &p, &e), HS_OK);
		if (!strstr(e.msg, bad[k].want))
			fail_msg("case %zu: '%s' lacks '%s'", k, e.msg, bad[k].want);
		assert_non_null(strstr(e.msg, "d.ini:"));
	}
	/* a bipolar duty is sign-magnitude's */
	{
		char t2[1024];
		snprintf(t2, sizeof t2,
			 "[motor]\nR_ohm = 8\nL_H = 0\nKt_Nm_per_A = 0.0125\nKe_V_s_per_rad = "
			 "0.0125\nVbat_V = 12\nJ_kg_m2 = 1.2e-6\nduty_mode = bipolar\n"
			 "[encoder]\ncpr = 512\n[driver]\ndrive = locked-antiphase\n");
		assert_int_equal(hs_motor_load_string(t2, "d.ini", &p, &e), HS_ERR_INVALID);
		assert_non_null(strstr(e.msg, "duty_mode must be unipolar"));
	}
	/* switching needs whole PWM periods a step; every solver but zoh refused */
	snprintf(text, sizeof text,
		 "%s[driver]\ndrive = sign-magnitude\npwm_hz = 15000\n"
		 "resolve = switching\nsample_point = 0.5\ndead_time_s = 5e-7\n"
		 "V_diode_V = 0.8\ncurrent_limit_A = 1.2\n",
		 base);
	assert_int_equal(hs_motor_load_string(text, "d.ini", &p, &e), HS_OK);
	hs_plant *pl;
	assert_int_equal(hs_plant_new(1, &pl, &e), HS_OK);
	assert_int_equal(hs_plant_configure(pl, 0, &p, HS_SOLVER_ZOH, 1e-4, false, &e),
			 HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "whole number of PWM periods"));
	assert_int_equal(hs_plant_configure(pl, 0, &p, HS_SOLVER_BACKWARD_EULER, 2e-4, false, &e),
			 HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "needs the zoh solver"));
	assert_int_equal(hs_plant_configure(pl, 0, &p, HS_SOLVER_ZOH, 2e-4, false, &e), HS_OK);
	hs_plant_free(pl);
	/* written and read back: the same numbers */
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	assert_int_equal(hs_motor_write(f, &p, NULL), HS_OK);
	fclose(f);
	hs_motor_params q;
	assert_int_equal(hs_motor_load_string(buf, "written", &q, &e), HS_OK);
	assert_true(q.drive == p.drive && q.resolve == p.resolve && q.pwm_hz == p.pwm_hz &&
		    q.dead_time_s == p.dead_time_s && q.V_diode_V == p.V_diode_V &&
		    q.current_limit_A == p.current_limit_A && q.sample_point == p.sample_point);
	free(buf);
}

/* Any power stage, any duty: a seeded sweep of random motors, bridges and
 * duty sequences (bipolar, NaN and out of range among them) never leaves
 * the state non-finite, never lets the current pass what the supply and
 * the back-EMF can drive through the winding, never passes an averaged
 * limit, and always ends (the segment and root caps). Checked on an
 * independent bound, not on the plant's numbers. */
static double uniform01(uint64_t *s)
{
	*s = *s * 6364136223846793005ull + 1442695040888963407ull;
	return (double)(*s >> 11) / 9007199254740992.0;
}

static void test_random_stages_stay_bounded(void **state)
{
	(void)state;
	uint64_t seed = 12345;
	long limited_steps = 0, coast_zero = 0;
	for (int trial = 0; trial < 1000; trial++) {
		hs_motor_params p = small_motor(uniform01(&seed) < 0.5 ? HS_DRIVE_SIGN_MAGNITUDE
								       : HS_DRIVE_LOCKED_ANTIPHASE);
		const bool lap = p.drive == HS_DRIVE_LOCKED_ANTIPHASE;
		p.L_H = uniform01(&seed) < 0.2 ? 0.0 : 1e-5 + 2e-3 * uniform01(&seed);
		p.tau_coulomb_Nm = uniform01(&seed) < 0.5 ? 0.0 : 4e-4 * uniform01(&seed);
		p.duty_mode = !lap && uniform01(&seed) < 0.5 ? HS_DUTY_BIPOLAR : HS_DUTY_UNIPOLAR;
		p.zero_duty =
		    !lap && uniform01(&seed) < 0.5 ? HS_ZERO_DUTY_COAST : HS_ZERO_DUTY_BRAKE;
		const double dt = uniform01(&seed) < 0.5 ? 1e-3 : 1e-4;
		p.pwm_hz = uniform01(&seed) < 0.5 ? 20e3 : 50e3;
		p.dead_time_s = uniform01(&seed) < 0.3 ? 0.0 : 2e-6 * uniform01(&seed);
		p.V_diode_V = 1.2 * uniform01(&seed);
		p.current_limit_A = uniform01(&seed) < 0.4 ? 0.0 : 0.05 + 1.5 * uniform01(&seed);
		p.resolve = uniform01(&seed) < 0.4 ? HS_RESOLVE_SWITCHING : HS_RESOLVE_AVERAGE;
		p.sample_point = p.resolve == HS_RESOLVE_SWITCHING ? 0.99 * uniform01(&seed) : 0.0;
		hs_err e;
		if (hs_motor_params_check_ranges(&p, &e))
			fail_msg("trial %d: %s", trial, e.msg);
		hs_plant *pl = plant_or_fail(&p, dt);
		double w_max = 0.0;
		for (int n = 0; n < 60; n++) {
			double d = (p.duty_mode == HS_DUTY_BIPOLAR ? 2.2 : 1.1) * uniform01(&seed) -
				   (p.duty_mode == HS_DUTY_BIPOLAR ? 1.1 : 0.0);
			if (uniform01(&seed) < 0.15)
				d = 0.0;
			if (uniform01(&seed) < 0.02)
				d = NAN;
			hs_plant_step(pl, &d, NULL, NULL);
			hs_axis_sensor s;
			hs_plant_sensor(pl, 0, &s);
			assert_false(s.flags & HS_AXIS_FAULT_NONFINITE);
			assert_true(isfinite(s.current_A) && isfinite(s.omega_rad_s));
			/* no bridge drives more than (Vbat + 2 Vd + Ke |w|)/R */
			w_max = fmax(w_max, fabs(s.omega_rad_s));
			const double bound =
			    (p.Vbat_V + 2 * p.V_diode_V + p.Ke_V_s_per_rad * w_max) / p.R_ohm;
			if (!(fabs(s.current_A) <= bound * (1 + 1e-9)))
				fail_msg("trial %d step %d: |i| = %g over the bound %g", trial, n,
					 fabs(s.current_A), bound);
			if (p.current_limit_A > 0 && p.resolve == HS_RESOLVE_AVERAGE &&
			    p.drive == HS_DRIVE_LOCKED_ANTIPHASE)
				assert_true(fabs(s.current_A) <= p.current_limit_A * (1 + 1e-9));
			limited_steps += (s.flags & HS_AXIS_CURRENT_LIMITED) != 0;
			coast_zero += p.zero_duty == HS_ZERO_DUTY_COAST && s.current_A == 0.0;
		}
		hs_plant_free(pl);
	}
	assert_true(limited_steps > 100 && coast_zero > 50); /* the modes did act */
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_held_rotor_ripple_is_the_rl_circuits),
	    cmocka_unit_test(test_ripple_losses_heat_the_winding),
	    cmocka_unit_test(test_dead_time_and_diodes),
	    cmocka_unit_test(test_locked_antiphase_steady_speed),
	    cmocka_unit_test(test_coast_freewheels_then_spins_down_on_friction),
	    cmocka_unit_test(test_current_limit_holds_and_counts),
	    cmocka_unit_test(test_config_refusals_and_round_trip),
	    cmocka_unit_test(test_random_stages_stay_bounded),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
