/* Encoder: floor below zero, quadrature in both directions, one index pulse
 * per revolution, counter wrap at 16 and 32 bits, and the saturation flag. */
#include "hilsim/encoder.h"
#include "hs_test.h"

static void test_counts_go_negative_below_zero_by_floor(void **state)
{
	(void)state;
	/* one count below zero is -1, not 0 as truncation would give */
	assert_int_equal(hs_encoder_count(-1, 0.9999, 2000), -1);
	assert_int_equal(hs_encoder_count(-1, 0.5, 2000), -1000);
	assert_int_equal(hs_encoder_count(-1, 0.0, 2000), -2000);
	assert_int_equal(hs_encoder_count(0, 0.0, 2000), 0);
	assert_int_equal(hs_encoder_count(0, 0.0004, 2000), 0);
	assert_int_equal(hs_encoder_count(0, 0.0005, 2000), 1);

	/* in the plant: a bipolar drive turning backwards from 0 reads -1 as
	 * soon as it has moved less than one count */
	hs_motor_params p = test_preset("re30-48v");
	p.duty_mode = HS_DUTY_BIPOLAR;
	p.tau_coulomb_Nm = 0.0;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-5, false);
	double duty = -0.2;
	hs_plant_step(pl, &duty, NULL, NULL);
	double th = hs_plant_theta_rad(pl, 0);
	assert_true(th < 0.0 && th > -HS_TWO_PI / 2000);
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	assert_int_equal(s.count, -1);
	hs_plant_free(pl);
}

/* An x4 decoder built from the specification's sequence, counting up:
 * (A,B) = 00, 10, 11, 01. Returns the step +1, -1, 0, or 99 for a skip. */
static int decode(unsigned prev_ab, unsigned ab)
{
	static const unsigned seq[4] = {0u, 1u, 3u, 2u}; /* bit0 = A, bit1 = B */
	int a = -1, b = -1;
	for (int k = 0; k < 4; k++) {
		if (seq[k] == prev_ab)
			a = k;
		if (seq[k] == ab)
			b = k;
	}
	int d = ((b - a) % 4 + 4) % 4;
	return d == 0 ? 0 : d == 1 ? 1 : d == 3 ? -1 : 99;
}

static void turn_and_decode(double duty, int n_steps, int *index_edges)
{
	hs_motor_params p = test_preset("re30-48v");
	p.duty_mode = HS_DUTY_BIPOLAR;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 2e-5, false);
	hs_axis_sensor s;
	hs_plant_sensor(pl, 0, &s);
	long decoded = 0;
	unsigned prev_ab = s.ab;
	bool prev_index = s.index;
	*index_edges = 0;
	for (int n = 0; n < n_steps; n++) {
		hs_plant_step(pl, &duty, NULL, NULL);
		hs_plant_sensor(pl, 0, &s);
		int d = decode(prev_ab, s.ab);
		assert_int_not_equal(d, 99); /* under 1 count per step: no skipped state */
		decoded += d;
		assert_int_equal(decoded, s.count);
		*index_edges += s.index && !prev_index;
		prev_ab = s.ab;
		prev_index = s.index;
	}
	hs_plant_free(pl);
}

static void test_quadrature_decodes_to_the_count_in_both_directions(void **state)
{
	(void)state;
	int edges;
	turn_and_decode(0.05, 20000, &edges);
	turn_and_decode(-0.05, 20000, &edges);
	/* the A/B table itself, counting up from 0 */
	const unsigned want[8] = {0u, 1u, 3u, 2u, 0u, 1u, 3u, 2u};
	for (int c = 0; c < 8; c++)
		assert_int_equal(hs_encoder_ab(c), want[c]);
	for (int c = -8; c < 0; c++)
		assert_int_equal(hs_encoder_ab(c), want[(c + 8) % 8]);
}

static void test_index_pulses_once_per_revolution(void **state)
{
	(void)state;
	/* ~41 rad/s at duty 0.05: 42000 steps of 20 us is ~5.5 revolutions */
	int edges_fwd, edges_back;
	turn_and_decode(0.05, 42000, &edges_fwd);
	turn_and_decode(-0.05, 42000, &edges_back);
	assert_int_equal(edges_fwd, 5);
	assert_int_equal(edges_back, 5);
	assert_true(hs_encoder_index(0, 2000) && hs_encoder_index(-2000, 2000));
	assert_false(hs_encoder_index(1, 2000) || hs_encoder_index(-1, 2000));
}

static void test_counter_wraps_at_16_and_32_bits(void **state)
{
	(void)state;
	assert_int_equal(hs_encoder_wrap(32767, 16), 32767);
	assert_int_equal(hs_encoder_wrap(32768, 16), -32768);
	assert_int_equal(hs_encoder_wrap(65536, 16), 0);
	assert_int_equal(hs_encoder_wrap(-1, 16), -1);
	assert_int_equal(hs_encoder_wrap(-32769, 16), 32767);
	assert_int_equal(hs_encoder_wrap(2147483648LL, 32), -2147483648LL);
	assert_int_equal(hs_encoder_wrap(4294967296LL + 5, 32), 5);
	assert_int_equal(hs_encoder_wrap(4294967296LL + 5, 64), 4294967296LL + 5);

	/* In the plant: full speed for 0.5 s is ~70 000 counts, past 2^15; the
	 * 16-bit register wraps but its int16 differences are the true ones. */
	hs_motor_params p = test_preset("re30-48v");
	p.counter_bits = 16;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1e-3, false);
	double duty = 1.0;
	int16_t prev = 0;
	int64_t sum = 0;
	bool wrapped = false;
	for (int n = 0; n < 500; n++) {
		hs_plant_step(pl, &duty, NULL, NULL);
		hs_axis_sensor s;
		hs_plant_sensor(pl, 0, &s);
		assert_true(s.count >= INT16_MIN && s.count <= INT16_MAX);
		wrapped |= s.count < prev;
		sum += (int16_t)((uint16_t)s.count - (uint16_t)prev);
		prev = (int16_t)s.count;
		assert_false(s.flags & HS_AXIS_ENC_SATURATED);
	}
	assert_true(wrapped);
	assert_int_equal(sum, hs_plant_count_raw(pl, 0));
	hs_plant_free(pl);
}

static void test_saturation_flag_when_a_step_moves_more_than_the_counter_shows(void **state)
{
	(void)state;
	/* 889 rad/s * 0.1 s = 14 rev = 28 000 counts per step at cpr 2000: fine
	 * for 16 bits; at cpr 20000 it is 280 000 > 32767: saturated. */
	hs_motor_params p = test_preset("re30-48v");
	p.counter_bits = 16;
	p.cpr = 20000;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 0.1, false);
	double duty = 1.0;
	for (int n = 0; n < 5; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	hs_axis_sensor s;
	hs_axis_counters c;
	hs_plant_sensor(pl, 0, &s);
	hs_plant_counters(pl, 0, &c);
	assert_true(s.flags & HS_AXIS_ENC_SATURATED);
	assert_true(c.enc_saturated >= 4);
	hs_plant_free(pl);

	p.counter_bits = 32; /* the same motion fits 32 bits */
	pl = test_plant(&p, HS_SOLVER_ZOH, 0.1, false);
	for (int n = 0; n < 5; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	hs_plant_sensor(pl, 0, &s);
	assert_false(s.flags & HS_AXIS_ENC_SATURATED);
	hs_plant_free(pl);
}

static void test_angle_keeps_count_resolution_after_hours_at_speed(void **state)
{
	(void)state;
	/* 10 h at full speed in 1 s steps: 5.1e6 rev, 1.0e10 counts. With
	 * L = 0 and zoh the first step follows the closed form and every later
	 * step is at steady state, so the true angle is
	 *   theta(1 s) + (N - 1) * w_ss * 1 s,
	 * computed here in long double. The count must match it to one count. */
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = 0.0;
	p.counter_bits = 64;
	hs_plant *pl = test_plant(&p, HS_SOLVER_ZOH, 1.0, false);
	double duty = 1.0;
	const int N = 36000;
	for (int n = 0; n < N; n++)
		hs_plant_step(pl, &duty, NULL, NULL);
	long double den = (long double)p.Kt_Nm_per_A * p.Ke_V_s_per_rad / p.R_ohm;
	long double tau = p.J_kg_m2 / den;
	long double w_ss =
	    ((long double)p.Kt_Nm_per_A * p.Vbat_V / p.R_ohm - p.tau_coulomb_Nm) / den;
	long double theta = w_ss * (1.0L - tau * (1.0L - expl(-1.0L / tau))) + (N - 1) * w_ss;
	long double want = floorl(theta * 2000.0L / (long double)HS_TWO_PI);
	int64_t got = hs_plant_count_raw(pl, 0);
	assert_true(want > 1e10L);
	assert_true(fabsl((long double)got - want) <= 1.0L);
	hs_plant_free(pl);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_counts_go_negative_below_zero_by_floor),
	    cmocka_unit_test(test_quadrature_decodes_to_the_count_in_both_directions),
	    cmocka_unit_test(test_index_pulses_once_per_revolution),
	    cmocka_unit_test(test_counter_wraps_at_16_and_32_bits),
	    cmocka_unit_test(test_saturation_flag_when_a_step_moves_more_than_the_counter_shows),
	    cmocka_unit_test(test_angle_keeps_count_resolution_after_hours_at_speed),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
