/* The shared control law (hilsim/ctl.h), in double and in float, closing
 * the loop on a first-order plant whose response is known in closed form.
 *
 * Plant: w' = (K u - w) / tau, stepped exactly (w <- a w + (1 - a) K u,
 * a = exp(-dt/tau)), an encoder of cpr counts read every period. With the
 * PI zero on the plant pole (ki/kp = 1/tau) the loop gain is kp K/(tau s):
 * the closed loop is first order, w(t) = sp (1 - exp(-t/tc)), tc = tau/(kp
 * K). What the closed form leaves out bounds the comparison:
 *   - lag: the command holds for a period after the reply it answers and
 *     the count difference is centred half a period back (together at most
 *     2 dt), and the speed filter adds its time constant tf = 1/(2 pi fc);
 *   - quantization: one count per period is dq = 2 pi/(cpr dt) of speed.
 */
#include "hs_test.h"

#include <string.h>

#include "hilsim/ctl.h"

#define DT     1e-3
#define TAU    0.020  /* s */
#define K_DC   1000.0 /* rad/s per unit duty */
#define TC     0.010  /* s: the closed loop's time constant */
#define CPR    2000u
#define SP     300.0 /* rad/s: duty 0.3 at rest, far from the limits */
#define FC     150.0 /* Hz */
#define N_STEP 300

typedef struct run {
	double w[N_STEP + 1]; /* true speed after step k */
	double duty[N_STEP];
} run;

static hs_ctl_cfg cfg_for(unsigned bits)
{
	hs_ctl_cfg c;
	hs_ctl_cfg_defaults(&c);
	c.kp = TAU / (K_DC * TC);
	c.ki = c.kp / TAU;
	c.lpf_hz = FC;
	c.period_s = DT;
	c.cpr = CPR;
	c.counter_bits = bits;
	return c;
}

/* The count as a counter register of `bits` shows it. */
static int64_t wrap(int64_t n, unsigned bits)
{
	return bits == 16 ? (int16_t)(uint16_t)n : bits == 32 ? (int32_t)(uint32_t)n : n;
}

/* One closed-loop run; single: the float law. count0 offsets the encoder
 * so that a narrow counter wraps during the run. */
static void close_loop(bool single, unsigned bits, int64_t count0, run *out)
{
	hs_ctl_cfg cfg = cfg_for(bits);
	hs_ctl d;
	hs_ctlf f;
	hs_err err;
	assert_int_equal(single ? hs_ctlf_init(&f, &cfg, &err) : hs_ctl_init(&d, &cfg, &err),
			 HS_OK);
	double a = exp(-DT / TAU), w = 0.0, theta = 0.0;
	out->w[0] = 0.0;
	for (int k = 0; k < N_STEP; k++) {
		hs_reply r = {.n_axes = 1, .sim_time_ns = (uint64_t)k * 1000000u};
		r.axis[0].count = wrap(count0 + (int64_t)floor(theta * CPR / HS_TWO_PI), bits);
		double u;
		if (single) {
			float uf;
			hs_ctlf_take_reply(&f, &r);
			hs_ctlf_compute(&f, (float)SP, false, &uf);
			u = uf;
		} else {
			hs_ctl_take_reply(&d, &r);
			hs_ctl_compute(&d, SP, false, &u);
		}
		/* exact step of w and of its integral theta under constant u */
		double w_inf = K_DC * u;
		theta += w_inf * DT + (w - w_inf) * TAU * (1.0 - a);
		w = a * w + (1.0 - a) * w_inf;
		out->duty[k] = u;
		out->w[k + 1] = w;
	}
}

/* The first time the speed reaches fraction frac of the setpoint. */
static double t_reach(const run *r, double frac)
{
	for (int k = 0; k <= N_STEP; k++)
		if (r->w[k] >= frac * SP)
			return k * DT;
	return INFINITY;
}

static double mean_tail(const run *r)
{
	double s = 0.0;
	for (int k = N_STEP - 100; k <= N_STEP; k++)
		s += r->w[k];
	return s / 101.0;
}

static void check_against_closed_form(bool single)
{
	static run r;
	close_loop(single, 32, 0, &r);
	const char *law = single ? "float" : "double";
	double tf = 1.0 / (HS_TWO_PI * FC), lag = 2 * DT + tf;
	double dq = HS_TWO_PI / (CPR * DT);
	/* the lag only makes the controller push harder while the speed rises
	 * (it sees less speed than there is): never behind the closed form */
	for (int k = 0; k <= N_STEP && k * DT < 3 * TC; k++)
		if (r.w[k] < SP * (1.0 - exp(-k * DT / TC)) - 2 * dq)
			fail_msg("%s: w(%g s) = %g, behind the closed form %g", law, k * DT, r.w[k],
				 SP * (1.0 - exp(-k * DT / TC)));
	/* ... and ahead of it by at most the lag at 63 % */
	double t63 = t_reach(&r, 1.0 - exp(-1.0));
	if (t63 < TC - lag || t63 > TC + DT)
		fail_msg("%s: t63 = %g s, expected in [%g, %g]", law, t63, TC - lag, TC + DT);
	/* the lag costs phase at the crossover 1/tc: margin 90 deg - lag/tc rad,
	 * 72 deg here, which keeps a loop like this under 5 % overshoot */
	double peak = 0.0;
	for (int k = 0; k <= N_STEP; k++)
		peak = fmax(peak, r.w[k]);
	if (peak > 1.05 * SP + 2 * dq)
		fail_msg("%s: peak %g rad/s, more than 5 %% over %g", law, peak, SP);
	/* settled into 2 % by 4 tc (1.8 % left of the closed form) plus the lag */
	for (int k = (int)ceil((4 * TC + lag) / DT); k <= N_STEP; k++)
		if (fabs(r.w[k] - SP) > 0.02 * SP)
			fail_msg("%s: w(%g s) = %g, not within 2 %% of %g", law, k * DT, r.w[k],
				 SP);
	/* integral action: no mean error once settled; the count differences
	 * telescope, so the estimate's mean is the true mean within a count
	 * over the 100-period window */
	assert_close(mean_tail(&r), SP, dq + 1e-3 * SP);
}

static void test_double_closed_form(void **state)
{
	(void)state;
	check_against_closed_form(false);
}

static void test_float_closed_form(void **state)
{
	(void)state;
	check_against_closed_form(true);
}

/* float and double see the same plant: their loops agree within the
 * quantization (a count flipping one period earlier is the difference) */
static void test_float_tracks_double(void **state)
{
	(void)state;
	static run d, f;
	close_loop(false, 32, 0, &d);
	close_loop(true, 32, 0, &f);
	double dq = HS_TWO_PI / (CPR * DT), worst = 0.0;
	for (int k = 0; k <= N_STEP; k++)
		worst = fmax(worst, fabs(d.w[k] - f.w[k]));
	if (worst > 2 * dq)
		fail_msg("float and double differ by %g rad/s, more than 2 counts (%g)", worst,
			 2 * dq);
}

/* A 16-bit counter that wraps during the run drives the loop exactly as
 * the unwrapped counter does: count differences are taken modulo 2^16. */
static void test_counter_wrap(void **state)
{
	(void)state;
	static run plain, wrapped, plain16;
	close_loop(true, 64, 32000, &plain);
	close_loop(true, 16, 32000, &wrapped);
	close_loop(true, 16, 0, &plain16);
	assert_memory_equal(plain.duty, wrapped.duty, sizeof plain.duty);
	assert_memory_equal(plain16.duty, wrapped.duty, sizeof plain.duty);
}

/* The setpoint profile: steps, a ramp, before the first point, after the last. */
static void test_setpoint_profile(void **state)
{
	(void)state;
	const double t[] = {0.1, 0.2, 0.4};
	const double v[] = {100.0, 200.0, 0.0};
	const bool ramp[] = {false, false, true};
	size_t c = 0;
	assert_close(hs_ctl_setpoint_at(t, v, ramp, 3, -1.0, &c, 0.0), -1.0, 0);
	assert_close(hs_ctl_setpoint_at(t, v, ramp, 3, -1.0, &c, 0.1), 100.0, 0);
	assert_close(hs_ctl_setpoint_at(t, v, ramp, 3, -1.0, &c, 0.3), 100.0, 1e-12);
	assert_close(hs_ctl_setpoint_at(t, v, ramp, 3, -1.0, &c, 0.35), 50.0, 1e-9);
	assert_close(hs_ctl_setpoint_at(t, v, ramp, 3, -1.0, &c, 9.0), 0.0, 0);
	const float tf[] = {0.1f, 0.2f, 0.4f}, vf[] = {100.0f, 200.0f, 0.0f};
	c = 0;
	/* within 1e-6 s of a point counts as reached in float */
	assert_close(hs_ctlf_setpoint_at(tf, vf, ramp, 3, 0.0f, &c, 0.1999999f), 200.0, 1e-3);
}

static void test_bad_cfg(void **state)
{
	(void)state;
	hs_ctl_cfg c = cfg_for(32);
	hs_ctl d;
	hs_err err;
	c.counter_bits = 24;
	assert_int_equal(hs_ctl_init(&d, &c, &err), HS_ERR_INVALID);
	assert_non_null(strstr(err.msg, "24-bit"));
	c = cfg_for(32);
	c.axes = 17;
	hs_ctlf f;
	assert_int_equal(hs_ctlf_init(&f, &c, &err), HS_ERR_INVALID);
	assert_non_null(strstr(err.msg, "axes"));
}

/* Stall detection: the clock runs only while a duty over 0.1 is demanded.
 * A motor at rest for 50 periods, then a step whose first count change
 * reaches the controller 3 periods late (a slow link), is no stall; an
 * encoder that never moves under the duty is one, latched after stall_ms
 * to the period. */
static void run_stall(double count_delay_periods, int *latched_at)
{
	hs_ctl_cfg cfg = cfg_for(32);
	cfg.stall_ms = 20.0;
	hs_ctl d;
	hs_err err;
	assert_int_equal(hs_ctl_init(&d, &cfg, &err), HS_OK);
	*latched_at = -1;
	int first_duty = -1;
	for (int k = 0; k < 200; k++) {
		hs_reply r = {.n_axes = 1, .sim_time_ns = (uint64_t)k * 1000000u};
		bool moving = first_duty >= 0 && k >= first_duty + count_delay_periods;
		r.axis[0].count = moving ? k - first_duty : 0;
		hs_ctl_take_reply(&d, &r);
		double u;
		uint32_t l = hs_ctl_compute(&d, k < 50 ? 0.0 : SP, false, &u);
		if (u > 0.1 && first_duty < 0)
			first_duty = k;
		if (l && *latched_at < 0)
			*latched_at = k;
	}
	(void)first_duty;
}

static void test_stall_clock_runs_only_under_duty(void **state)
{
	(void)state;
	int at;
	run_stall(3, &at);
	assert_int_equal(at, -1); /* moved 3 periods after the first duty: no stall */
	run_stall(1e9, &at);      /* never moves */
	/* duty from k = 50; the clock reaches 20 ms on the 20th period under it */
	assert_int_equal(at, 50 + 20);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_double_closed_form),
	    cmocka_unit_test(test_float_closed_form),
	    cmocka_unit_test(test_float_tracks_double),
	    cmocka_unit_test(test_counter_wrap),
	    cmocka_unit_test(test_setpoint_profile),
	    cmocka_unit_test(test_bad_cfg),
	    cmocka_unit_test(test_stall_clock_runs_only_under_duty),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
