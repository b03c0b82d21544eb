/* Endpoints: the table of kinds, the null kind, a loopback, and a fake
 * endpoint of the test's own with a session (RESET asked and answered), all
 * driving the one HIL cycle without a socket. The plant's answers are
 * checked against the first-order closed form (L = 0), as in test_solver.c. */
#include <stdlib.h>
#include <string.h>

#include "first_order.h"
#include "hilsim/canlink.h"
#include "hilsim/ecu_process.h"
#include "hilsim/endpoint.h"
#include "hilsim/hil.h"
#include "hilsim/pil.h"
#include "hilsim/target.h"
#include "hs_test.h"

#define DT_S 1e-4
#define DUTY 0.75

/* The reply after k steps from rest at DUTY: counts within one of the
 * closed form's angle, speed to float precision, stamped k steps. */
static void check_reply(const hs_motor_params *p, const hs_hil_reply *r, unsigned k)
{
	double w, th;
	first_order(p, DUTY * p->Vbat_V, k * DT_S, &w, &th);
	double counts = th * p->cpr / (2 * M_PI);
	double shown = hs_hil_reply_get(r, HS_ROLE_COUNTS, 0, NAN);
	assert_true(shown >= floor(counts) - 1 && shown <= floor(counts) + 1);
	assert_close(hs_hil_reply_get(r, HS_ROLE_SPEED_RAD_S, 0, NAN), w, 1e-5 * fabs(w) + 1e-6);
	assert_int_equal(r->sim_time_ns, (uint64_t)llround(k * DT_S * 1e9));
}

/* Each spec in bad is refused, naming itself and each of kinds. */
static void refused_naming(const char *const *bad, size_t n_bad, const char *const *kinds,
			   size_t n_kinds)
{
	hs_endpoint_opts o;
	hs_endpoint_opts_defaults(&o, 1, DT_S);
	for (size_t k = 0; k < n_bad; k++) {
		hs_endpoint *ep = (hs_endpoint *)1;
		hs_err e;
		assert_int_equal(hs_endpoint_open(bad[k], &o, &ep, &e), HS_ERR_INVALID);
		assert_null(ep);
		char quoted[64];
		snprintf(quoted, sizeof quoted, "'%s'", bad[k]);
		assert_non_null(strstr(e.msg, quoted));
		for (size_t j = 0; j < n_kinds; j++)
			if (!strstr(e.msg, kinds[j]))
				fail_msg("'%s' does not name %s: %s", bad[k], kinds[j], e.msg);
	}
}

/* The core's kinds; then the CAN part's, once it registers (twice is
 * once), and it alone carries a matrix. */
static void test_an_unknown_spec_names_itself_and_every_kind(void **state)
{
	(void)state;
	const char *bad[] = {"tcp:1", "loopback", "nul", "", "can", "nulls", "can:vcan0"};
	const char *core[] = {"udp:PORT", "serial:", "null"};
	refused_naming(bad, 7, core, 3);
	assert_false(hs_endpoint_spec_matrix("can:vcan0"));
	assert_int_equal(hs_can_register(), HS_OK);
	assert_int_equal(hs_can_register(), HS_OK);
	const char *all[] = {"udp:PORT", "serial:", "null", "can:IFACE"};
	refused_naming(bad, 6, all, 4);
	assert_true(hs_endpoint_spec_matrix("can:vcan0"));
	assert_false(hs_endpoint_spec_matrix("udp:1"));
	assert_false(hs_endpoint_spec_matrix("tcp:1"));
	const hs_endpoint_spec_kind *k = hs_endpoint_kind_of("can:vcan0");
	assert_non_null(k);
	assert_string_equal(k->usage, "can:IFACE");
	/* the message lists "can:IFACE" once, not twice */
	hs_endpoint_opts o;
	hs_endpoint_opts_defaults(&o, 1, DT_S);
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_open("tcp:1", &o, &ep, &e), HS_ERR_INVALID);
	const char *first = strstr(e.msg, "can:IFACE");
	assert_non_null(first);
	assert_null(strstr(first + 1, "can:IFACE"));
}

static void test_loopback_lockstep_gives_one_closed_form_reply_per_command(void **state)
{
	(void)state;
	enum { N = 40 }; /* within the queues' 64 */
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	assert_string_equal(hs_endpoint_kind(ep), "loopback");
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_cmd cmd = one_duty(k, DUTY);
		assert_true(hs_endpoint_loopback_push(ep, &cmd));
	}
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	assert_ptr_equal(hs_hil_endpoint(h), ep);
	/* no session on a loopback: nothing to await */
	int64_t at;
	assert_int_equal(hs_hil_await_command(h, 10, &at), -1);
	assert_int_equal(hs_hil_lockstep(h, 100, 1000), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_reply r;
		assert_true(hs_endpoint_loopback_take(ep, &r));
		assert_int_equal(r.echo_seq, k);
		check_reply(&c.motor, &r, k);
	}
	hs_hil_reply none;
	assert_false(hs_endpoint_loopback_take(ep, &none));
	hs_endpoint_counts ec;
	hs_endpoint_counts_get(ep, &ec);
	assert_int_equal(ec.commands, N);
	assert_int_equal(ec.replies, N);
	assert_int_equal(hs_hil_steps(h), N);
	hs_hil_free(h); /* closes ep */
}

/* Replies are channel vectors: every axis gives its six roles, each axis
 * its own closed form, and the wire's message made of a reply carries
 * the same values (the analogue ones as floats) through encode and decode. */
static void test_a_reply_gives_each_axis_its_roles_and_the_wire_the_same(void **state)
{
	(void)state;
	enum { N = 30 };
	const double duty[2] = {0.4, 0.15};
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	c.n_axes = 2;
	c.telemetry = true;
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_cmd cmd = {.seq = k};
		hs_hil_cmd_set_duties(&cmd, duty, 2);
		assert_true(hs_endpoint_loopback_push(ep, &cmd));
	}
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	assert_int_equal(hs_hil_lockstep(h, 100, 1000), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_reply r;
		assert_true(hs_endpoint_loopback_take(ep, &r));
		assert_int_equal(r.n, 2 * HS_HIL_REPLY_ROLES);
		assert_int_equal(hs_hil_reply_axes(&r), 2);
		hs_reply w, back;
		hs_hil_reply_to_wire(&r, &w);
		uint8_t frame[HS_PROTO_MAX_FRAME];
		size_t len = hs_proto_encode_reply(&w, frame, sizeof frame);
		assert_true(len > 0);
		assert_int_equal(hs_proto_decode_reply(frame, len, &back), HS_REJ_NONE);
		assert_int_equal(back.n_axes, 2);
		assert_int_equal(back.echo_seq, k);
		assert_int_equal(back.sim_time_ns, (uint64_t)llround(k * DT_S * 1e9));
		for (unsigned a = 0; a < 2; a++) {
			double wa, th;
			first_order(&c.motor, duty[a] * c.motor.Vbat_V, k * DT_S, &wa, &th);
			double speed = hs_hil_reply_get(&r, HS_ROLE_SPEED_RAD_S, a, NAN);
			assert_close(speed, wa, 1e-5 * fabs(wa) + 1e-6);
			assert_true(back.axis[a].omega_rad_s == (float)speed);
			double i = hs_hil_reply_get(&r, HS_ROLE_CURRENT_A, a, NAN);
			assert_close(i,
				     (duty[a] * c.motor.Vbat_V - c.motor.Ke_V_s_per_rad * wa) /
					 c.motor.R_ohm,
				     1e-4 * fabs(i) + 1e-6);
			assert_true(back.axis[a].current_A == (float)i);
			assert_true(back.axis[a].voltage_V ==
				    (float)hs_hil_reply_get(&r, HS_ROLE_VOLTAGE_V, a, NAN));
			double counts = floor(th * c.motor.cpr / (2 * M_PI));
			assert_true(fabs(hs_hil_reply_get(&r, HS_ROLE_COUNTS, a, NAN) - counts) <=
				    1);
			assert_int_equal(back.axis[a].count,
					 (int64_t)hs_hil_reply_get(&r, HS_ROLE_COUNTS, a, NAN));
			assert_int_equal(back.axis[a].io, hs_hil_reply_get(&r, HS_ROLE_IO, a, NAN));
		}
	}
	hs_hil_free(h);
}

/* Commands are channel vectors: the duty channel drives its axis whatever
 * its place in the vector; a role the cycle does not know and an axis the
 * session does not have are counted, and change nothing. */
static void test_channels_the_cycle_cannot_apply_are_counted(void **state)
{
	(void)state;
	enum { N = 20 };
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_cmd cmd = {.seq = k};
		assert_true(hs_hil_cmd_add(&cmd, HS_ROLE_COUNT, 0, 123.0)); /* no such role */
		assert_true(hs_hil_cmd_add(&cmd, HS_ROLE_DUTY, 5, 1.0));    /* no axis 5 */
		assert_true(hs_hil_cmd_add(&cmd, HS_ROLE_DUTY, 0, DUTY));
		assert_true(hs_endpoint_loopback_push(ep, &cmd));
	}
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	assert_int_equal(hs_hil_lockstep(h, 100, 1000), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_reply r;
		assert_true(hs_endpoint_loopback_take(ep, &r));
		check_reply(&c.motor, &r, k);
	}
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	assert_int_equal(hc.channels_unused, 2 * N);
	hs_hil_free(h);

	hs_hil_cmd full = {0};
	for (unsigned k = 0; k < HS_HIL_MAX_CHANNELS; k++)
		assert_true(hs_hil_cmd_add(&full, HS_ROLE_DUTY, k % 4, 0.1 * k));
	assert_false(hs_hil_cmd_add(&full, HS_ROLE_DUTY, 0, 0.0));
	double duty[HS_PROTO_MAX_AXES] = {0};
	assert_int_equal(hs_hil_cmd_duties(&full, duty), 4);
	assert_true(duty[3] == 0.1 * (HS_HIL_MAX_CHANNELS - 1)); /* the last one given wins */
}

/* The emulated targets: none in the core until the PIL part registers
 * "pil"; the refusal names the part. */
static void test_pil_is_a_target_its_part_registers(void **state)
{
	(void)state;
	hs_err e;
	assert_null(hs_target_find("pil", &e));
	assert_non_null(strstr(e.msg, "libhilsim-pil"));
	assert_non_null(strstr(e.msg, "known: none"));
	assert_int_equal(hs_pil_register(), HS_OK);
	assert_int_equal(hs_pil_register(), HS_OK);
	const hs_target_kind *k = hs_target_find("pil", &e);
	assert_non_null(k);
	assert_string_equal(k->name, "pil");
	assert_null(hs_target_find("qemu", &e));
	assert_non_null(strstr(e.msg, "known: pil"));
	/* its check names what is wrong before QEMU starts */
	hs_target_run run = {.firmware = "/nonexistent.elf",
			     .dir = "/tmp",
			     .setpoint = "0=1000",
			     .args = "--no-such-flag",
			     .duration_s = 1.0,
			     .time_scale = HS_TARGET_DEFAULT_TIME_SCALE};
	assert_int_not_equal(k->check(&run, &e), HS_OK);
	assert_non_null(strstr(e.msg, "--no-such-flag"));
	run.args = "";
	assert_int_equal(k->check(&run, &e), HS_OK);
	hs_endpoint_opts eo;
	hs_endpoint_opts_defaults(&eo, 1, 1e-3);
	hs_endpoint *ep = NULL;
	assert_int_not_equal(k->open(&run, &eo, &ep, &e), HS_OK);
	assert_null(ep);
	assert_non_null(strstr(e.msg, "/nonexistent.elf"));
}

static void test_loopback_queue_refuses_the_65th_command(void **state)
{
	(void)state;
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	hs_hil_cmd cmd = one_duty(0, 0.0);
	for (int k = 0; k < 64; k++)
		assert_true(hs_endpoint_loopback_push(ep, &cmd));
	assert_false(hs_endpoint_loopback_push(ep, &cmd));
	hs_endpoint_close(ep);
}

/* null: no command ever, so the watchdog never arms; every cycle replies
 * (the every-cycle policy) into the void, and the plant stays at rest. */
static void test_null_endpoint_counts_one_reply_per_cycle(void **state)
{
	(void)state;
	enum { N = 250 };
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	c.watchdog_periods = 5;
	hs_endpoint_opts o;
	hs_endpoint_opts_defaults(&o, 1, DT_S);
	hs_endpoint *ep;
	hs_err e;
	/* lockstep steps on commands, and null has none: refused */
	assert_int_equal(hs_endpoint_open("null", &o, &ep, &e), HS_ERR_INVALID);
	assert_non_null(strstr(e.msg, "never make a step"));
	o.lockstep = false;
	o.wall_s = DT_S;
	assert_int_equal(hs_endpoint_open("null", &o, &ep, &e), HS_OK);
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	while (!hs_hil_offline(h, 1000))
		;
	hs_endpoint_counts ec;
	hs_endpoint_counts_get(ep, &ec);
	assert_int_equal(ec.commands, 0);
	assert_int_equal(ec.replies, N);
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	assert_int_equal(hc.steps, N);
	assert_int_equal(hc.timeouts, 0);
	hs_axis_sensor s;
	hs_hil_sensor(h, 0, &s);
	assert_true(s.omega_rad_s == 0.0);
	hs_hil_free(h);
}

/* ---- a fake endpoint with a session: commands from an array, a RESET
 * asked with command RESET_AT, its answer kept ---- */

enum { FAKE_N = 30, RESET_AT = 11 };

typedef struct fake_ep {
	unsigned delivered, replies;
	bool reset_asked, answered, accepted, bound, lockstep;
	uint32_t session_id, info_session_id;
	hs_hil_reply last;
} fake_ep;

static bool fake_next(void *ctx, uint64_t cycle, unsigned *frames_left, hs_hil_cmd *out)
{
	(void)cycle;
	fake_ep *f = ctx;
	if (f->delivered == FAKE_N || *frames_left == 0)
		return false;
	(*frames_left)--;
	f->delivered++;
	*out = one_duty(f->delivered, DUTY);
	return true;
}

static bool fake_wait(void *ctx, int timeout_ms)
{
	(void)timeout_ms;
	return ((fake_ep *)ctx)->delivered < FAKE_N;
}

static bool fake_send(void *ctx, const hs_hil_reply *r)
{
	fake_ep *f = ctx;
	f->replies++;
	f->last = *r;
	return true;
}

static void fake_bind(void *ctx, const hs_info *info, hs_ep_stats_fn stats, void *stats_ctx)
{
	fake_ep *f = ctx;
	f->bound = stats != NULL && stats_ctx != NULL;
	f->info_session_id = info->session_id;
}

static void fake_set_lockstep(void *ctx)
{
	((fake_ep *)ctx)->lockstep = true;
}

static bool fake_take_reset(void *ctx)
{
	fake_ep *f = ctx;
	if (f->reset_asked || f->delivered != RESET_AT)
		return false;
	f->reset_asked = true;
	return true;
}

static void fake_answer_reset(void *ctx, bool accepted, uint32_t session_id)
{
	fake_ep *f = ctx;
	f->answered = true;
	f->accepted = accepted;
	f->session_id = session_id;
}

static void fake_counts(const void *ctx, hs_endpoint_counts *out)
{
	const fake_ep *f = ctx;
	out->commands = f->delivered;
	out->replies = f->replies;
}

static const hs_endpoint_ops fake_ops = {
    .kind = "fake",
    .next = fake_next,
    .wait = fake_wait,
    .send = fake_send,
    .bind = fake_bind,
    .set_lockstep = fake_set_lockstep,
    .take_reset = fake_take_reset,
    .answer_reset = fake_answer_reset,
    .counts = fake_counts,
};

static void test_a_fake_endpoints_reset_restarts_the_plant_at_t0(void **state)
{
	(void)state;
	hs_hil_cfg c = first_order_cfg(DT_S, 0);
	fake_ep f = {0};
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_new(&fake_ops, &f, &ep, &e), HS_OK);
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	assert_true(f.bound);
	assert_true(f.info_session_id != 0);
	assert_int_equal(hs_hil_lockstep(h, 50, 1000), HS_OK);
	assert_true(f.lockstep);
	/* lockstep always takes a RESET, under a new session id */
	assert_true(f.answered && f.accepted);
	assert_true(f.session_id != 0 && f.session_id != f.info_session_id);
	hs_hil_counts hc;
	hs_hil_counts_get(h, &hc);
	assert_int_equal(hc.resets, 1);
	/* the command read with the RESET is the new session's first: the
	 * plant made FAKE_N - RESET_AT + 1 steps from rest since */
	unsigned since = FAKE_N - RESET_AT + 1;
	assert_int_equal(hs_hil_steps(h), since);
	assert_int_equal(f.replies, FAKE_N);
	assert_int_equal(f.last.echo_seq, FAKE_N);
	check_reply(&c.motor, &f.last, since);
	hs_hil_free(h); /* no close op: f is the test's */
}

/* An endpoint needs counts and a source or a sink. */
static void test_an_endpoint_without_counts_is_refused(void **state)
{
	(void)state;
	hs_endpoint_ops ops = fake_ops;
	ops.counts = NULL;
	hs_endpoint *ep = (hs_endpoint *)1;
	hs_err e;
	assert_int_equal(hs_endpoint_new(&ops, NULL, &ep, &e), HS_ERR_INVALID);
	assert_null(ep);
	assert_non_null(strstr(e.msg, "counts"));
}

/* ---- the peer: a spawned process at the far end ---- */

static void test_a_spawned_ecus_exit_makes_its_peer_gone(void **state)
{
	(void)state;
	hs_endpoint_opts o;
	hs_endpoint_opts_defaults(&o, 1, DT_S);
	o.lockstep = false;
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_open("null", &o, &ep, &e), HS_OK);
	assert_null(hs_endpoint_peer_gone(ep)); /* no peer: never gone */
	hs_ecu_process *p;
	assert_int_equal(hs_ecu_process_start(NULL, "exit 3", "/", &p, &e), HS_OK);
	hs_ecu_process_attach(p, ep);
	int code = -2;
	assert_int_equal(hs_ecu_process_wait(p, 10.0), 3);
	assert_true(hs_ecu_process_exited(p, &code));
	assert_int_equal(code, 3);
	assert_string_equal(hs_endpoint_peer_gone(ep), "the ECU exited with 3");
	hs_endpoint_close(ep); /* frees p */
}

static void test_a_peer_that_outlives_the_wait_is_killed(void **state)
{
	(void)state;
	char *argv[] = {"/bin/sleep", "30", NULL};
	hs_ecu_process *p;
	hs_err e;
	assert_int_equal(hs_ecu_process_start(argv, NULL, NULL, &p, &e), HS_OK);
	int code;
	assert_false(hs_ecu_process_exited(p, &code));
	assert_int_equal(hs_ecu_process_wait(p, 0.05), -1); /* SIGKILL: no exit status */
	assert_true(hs_ecu_process_exited(p, &code));
	assert_int_equal(code, -1);
	hs_ecu_process_free(p);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_an_unknown_spec_names_itself_and_every_kind),
	    cmocka_unit_test(test_loopback_lockstep_gives_one_closed_form_reply_per_command),
	    cmocka_unit_test(test_channels_the_cycle_cannot_apply_are_counted),
	    cmocka_unit_test(test_a_reply_gives_each_axis_its_roles_and_the_wire_the_same),
	    cmocka_unit_test(test_pil_is_a_target_its_part_registers),
	    cmocka_unit_test(test_loopback_queue_refuses_the_65th_command),
	    cmocka_unit_test(test_null_endpoint_counts_one_reply_per_cycle),
	    cmocka_unit_test(test_a_fake_endpoints_reset_restarts_the_plant_at_t0),
	    cmocka_unit_test(test_an_endpoint_without_counts_is_refused),
	    cmocka_unit_test(test_a_spawned_ecus_exit_makes_its_peer_gone),
	    cmocka_unit_test(test_a_peer_that_outlives_the_wait_is_killed),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
