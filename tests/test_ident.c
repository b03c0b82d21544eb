/* Identification on synthetic logs from hilsim's own plant, whose
 * parameters are known: clean data within 1 %, 1024-cpr quantisation with
 * 1 % current noise within 5 %, L at 10 kHz, voltage and speed alone, and
 * bad logs refused with clear messages. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hilsim/ident.h"
#include "hs_test.h"

/* Writes a log of a PRBS-driven run: t_s,voltage_V,theta_rad,counts,current_A */
static void make_log(const char *path, const hs_motor_params *p, double dt, double T, unsigned cpr,
		     double current_noise, uint64_t seed)
{
	hs_excite_opts x = {.kind = HS_EXC_PRBS,
			    .duration_s = T,
			    .dt_s = dt,
			    .offset = 0.5,
			    .amplitude = 0.35,
			    .hold_s = 0.02,
			    .f0_hz = 1,
			    .f1_hz = 10,
			    .seed = 3};
	size_t n = (size_t)llround(T / dt) + 1;
	double *duty = malloc(n * sizeof *duty);
	hs_err e;
	assert_int_equal(hs_excite(&x, duty, n, &e), HS_OK);
	hs_motor_params q = *p;
	q.cpr = cpr;
	hs_plant *pl = test_plant(&q, HS_SOLVER_ZOH, dt, false);
	FILE *f = fopen(path, "w");
	fprintf(f, "t_s,voltage_V,theta_rad,counts,current_A\n");
	uint64_t s = seed;
	for (size_t k = 0; k < n; k++) {
		hs_axis_sample smp;
		hs_plant_step(pl, &duty[k], NULL, &smp);
		/* Gaussian noise of current_noise relative to the current's scale,
		 * 1 A (stall current 19.6 A, typical 0.1..3 A), seeded Box-Muller */
		s = s * 6364136223846793005ULL + 1442695040888963407ULL;
		double u1 = ((double)(s >> 11) + 1) * 0x1.0p-53;
		s = s * 6364136223846793005ULL + 1442695040888963407ULL;
		double u2 = (double)(s >> 11) * 0x1.0p-53;
		double noise =
		    sqrt(-2 * log(u1)) * cos(HS_TWO_PI * u2) * current_noise * fabs(smp.current_A);
		fprintf(f, "%.17g,%.17g,%.17g,%lld,%.17g\n", (double)k * dt, smp.voltage_V,
			smp.theta_rad, (long long)smp.count, smp.current_A + noise);
	}
	fclose(f);
	hs_plant_free(pl);
	free(duty);
}

static hs_ident_result identify(const char *path, unsigned cpr, bool ignore_current, double fix_R)
{
	hs_log_opts lo = {.cpr = cpr, .ignore_current = ignore_current};
	hs_log log;
	hs_err e;
	if (hs_log_read(path, &lo, &log, &e))
		fail_msg("%s", e.msg);
	hs_ident_opts io = {
	    .fix_R_ohm = fix_R, .vbat_V = 48, .count = (size_t)(0.7 * (double)log.n)};
	hs_ident_result r;
	if (hs_identify(&log, &io, &r, &e))
		fail_msg("%s", e.msg);
	hs_log_free(&log);
	return r;
}

#define within(est, truth, frac) assert_close((est).value, (truth), (frac)*fabs(truth))

/* The motor: the preset, with Kt = Ke (as in SI they are one constant; the
 * datasheet's two differ by 0.3 %) and some viscous friction. */
static hs_motor_params motor(double L)
{
	hs_motor_params p = test_preset("re30-48v");
	p.Kt_Nm_per_A = p.Ke_V_s_per_rad;
	p.b_Nm_s_per_rad = 2e-6;
	p.L_H = L;
	return p;
}

static void check_all(const hs_ident_result *r, const hs_motor_params *p, double frac)
{
	double g = p->Kt_Nm_per_A / (p->R_ohm * p->J_kg_m2);
	double pp =
	    (p->Kt_Nm_per_A * p->Ke_V_s_per_rad / p->R_ohm + p->b_Nm_s_per_rad) / p->J_kg_m2;
	within(r->g, g, frac);
	within(r->p, pp, frac);
	within(r->f, p->tau_coulomb_Nm / p->J_kg_m2, frac);
	assert_true(r->individual);
	within(r->R, p->R_ohm, frac);
	within(r->Ke, p->Ke_V_s_per_rad, frac);
	within(r->Kt, p->Kt_Nm_per_A, frac);
	within(r->J, p->J_kg_m2, frac);
	within(r->b, p->b_Nm_s_per_rad, 5 * frac); /* b's effect is 0.2 % of the damping */
	within(r->tau_c, p->tau_coulomb_Nm, frac);
}

static void test_clean_data_gives_every_parameter_within_1_percent(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_id_XXXXXX";
	close(mkstemp(path));
	hs_motor_params p = motor(0.0);
	make_log(path, &p, 1e-3, 4.0, 2000, 0.0, 1);
	hs_ident_result r = identify(path, 0, false, 0);
	check_all(&r, &p, 0.01);
	assert_false(r.L.determined); /* L = 0, and 1 ms could not resolve 0.2 ms anyway */
	unlink(path);
}

static void test_1024_cpr_and_1_percent_current_noise_within_5_percent(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_id_XXXXXX";
	close(mkstemp(path));
	hs_motor_params p = motor(0.0);
	make_log(path, &p, 1e-3, 6.0, 1024, 0.01, 12345);
	hs_ident_result r = identify(path, 1024, false, 0); /* speed from the counts */
	double g = p.Kt_Nm_per_A / (p.R_ohm * p.J_kg_m2);
	within(r.g, g, 0.05);
	within(r.R, p.R_ohm, 0.05);
	within(r.Ke, p.Ke_V_s_per_rad, 0.05);
	within(r.J, p.J_kg_m2, 0.05);
	within(r.tau_c, p.tau_coulomb_Nm, 0.05);
	unlink(path);
}

static void test_inductance_at_10_kHz_is_resolved(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_id_XXXXXX";
	close(mkstemp(path));
	hs_motor_params p = motor(0.513e-3);
	make_log(path, &p, 1e-4, 3.0, 2000, 0.0, 1);
	hs_ident_result r = identify(path, 0, false, 0);
	assert_true(r.L.determined);
	within(r.L, 0.513e-3, 0.02);
	within(r.R, p.R_ohm, 0.01);
	within(r.J, p.J_kg_m2, 0.01);
	within(r.tau_c, p.tau_coulomb_Nm, 0.01);
	unlink(path);

	/* the same motor logged at 1 kHz: L/R = 0.2 ms is a fifth of a sample,
	 * but the output-error refinement sees L in the current's response to
	 * the rotor's acceleration and to each switch */
	char p2[] = "/tmp/hs_id_XXXXXX";
	close(mkstemp(p2));
	make_log(p2, &p, 1e-3, 4.0, 2000, 0.0, 1);
	r = identify(p2, 0, false, 0);
	assert_true(r.L.determined);
	within(r.L, 0.513e-3, 0.01);
	within(r.R, p.R_ohm, 0.001);
	unlink(p2);
}

static void test_voltage_and_speed_alone_give_only_three_combinations(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_id_XXXXXX";
	close(mkstemp(path));
	hs_motor_params p = motor(0.0);
	p.b_Nm_s_per_rad = 0.0; /* so that the assumed b = 0 is right */
	make_log(path, &p, 1e-3, 4.0, 2000, 0.0, 1);
	hs_ident_result r = identify(path, 0, true, 0);
	within(r.g, p.Kt_Nm_per_A / (p.R_ohm * p.J_kg_m2), 0.01);
	within(r.p, p.Kt_Nm_per_A * p.Ke_V_s_per_rad / (p.R_ohm * p.J_kg_m2), 0.01);
	within(r.f, p.tau_coulomb_Nm / p.J_kg_m2, 0.01);
	assert_false(r.individual);
	assert_false(r.J.determined);
	assert_non_null(strstr(r.notes, "cannot be told apart"));
	hs_motor_params mp;
	hs_err e;
	hs_ident_opts io = {0};
	assert_int_not_equal(hs_ident_params(&r, &io, &mp, &e), HS_OK);
	/* with R measured, the rest follows (b assumed 0) */
	r = identify(path, 0, true, 2.45);
	assert_true(r.individual);
	within(r.Kt, p.Kt_Nm_per_A, 0.01);
	within(r.J, p.J_kg_m2, 0.01);
	within(r.tau_c, p.tau_coulomb_Nm, 0.01);
	assert_non_null(strstr(r.notes, "R fixed"));
	unlink(path);
}

static hs_status read_text(const char *text, hs_err *e, hs_ident_result *r)
{
	char path[] = "/tmp/hs_id_XXXXXX";
	int fd = mkstemp(path);
	assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
	close(fd);
	hs_log_opts lo = {0};
	hs_log log;
	hs_status st = hs_log_read(path, &lo, &log, e);
	if (!st) {
		hs_ident_opts io = {0};
		st = hs_identify(&log, &io, r, e);
		hs_log_free(&log);
	}
	unlink(path);
	return st;
}

static void test_bad_logs_are_refused_with_clear_messages(void **state)
{
	(void)state;
	static char buf[1 << 16];
	hs_err e;
	hs_ident_result r;
	strcpy(buf, "t_s,voltage_V,theta_rad\n");
	for (int k = 0; k < 20; k++)
		sprintf(buf + strlen(buf), "%g,%g,%g\n", k * 1e-3, 24.0, k * 0.1);
	assert_int_not_equal(read_text(buf, &e, &r), HS_OK);
	assert_non_null(strstr(e.msg, "too short"));

	strcpy(buf, "t_s,voltage_V,theta_rad\n");
	for (int k = 0; k < 500; k++) /* constant voltage, steady speed */
		sprintf(buf + strlen(buf), "%g,%g,%g\n", k * 1e-3, 24.0, k * 0.4);
	assert_int_not_equal(read_text(buf, &e, &r), HS_OK);
	assert_non_null(strstr(e.msg, "no excitation"));

	strcpy(buf, "t_s,voltage_V,theta_rad\n");
	for (int k = 0; k < 500; k++)
		sprintf(buf + strlen(buf), "%g,%g,%g\n", k == 300 ? 0.1 : k * 1e-3,
			24.0 * (k % 40 < 20), k * 0.4);
	assert_int_not_equal(read_text(buf, &e, &r), HS_OK);
	assert_non_null(strstr(e.msg, ":302: t_s = 0.1: time must increase"));

	assert_int_not_equal(read_text("t_s,duty,counts\n0,1,2\n", &e, &r), HS_OK);
	assert_non_null(strstr(e.msg, "missing column voltage_V"));
	assert_int_not_equal(read_text("t_s,voltage_V\n0,1\n", &e, &r), HS_OK);
	assert_non_null(strstr(e.msg, "missing column theta_rad"));

	assert_int_not_equal(read_text("t_s,voltage_V,theta_rad\n0,1,2\n0.001,nan,3\n", &e, &r),
			     HS_OK);
	assert_non_null(strstr(e.msg, ":3: column voltage_V: 'nan' is not a finite number"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_clean_data_gives_every_parameter_within_1_percent),
	    cmocka_unit_test(test_1024_cpr_and_1_percent_current_noise_within_5_percent),
	    cmocka_unit_test(test_inductance_at_10_kHz_is_resolved),
	    cmocka_unit_test(test_voltage_and_speed_alone_give_only_three_combinations),
	    cmocka_unit_test(test_bad_logs_are_refused_with_clear_messages),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
