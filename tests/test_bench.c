/* The bench (hilsim/bench.h) on fake counterparts: a duty profile and a
 * loopback endpoint. Its trace outputs against the first-order closed form
 * (L = 0), the offline bound, lockstep over the loopback, a record and its
 * replay byte for byte, and the host-timing judge: virtual time always kept,
 * a plant that sleeps past its period never. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "first_order.h"
#include "hilsim/bench.h"
#include "hilsim/ecu.h"
#include "hilsim/endpoint.h"
#include "hs_test.h"

#define DT_S 1e-4
#define DUTY 0.5

static void count_row(void *ctx, const hs_trace_row *r)
{
	(void)r;
	(*(size_t *)ctx)++;
}

/* A bench of bc on a constant duty (the source lives as long as the test). */
static hs_bench *on_duty(const hs_bench_cfg *bc)
{
	static hs_profile_source ps;
	hs_profile_source_init(&ps, NULL, DUTY, 1);
	hs_cmd_source src = hs_profile_source_ops(&ps);
	hs_bench *b;
	hs_err e;
	if (hs_bench_new_io(bc, &src, NULL, &b, &e))
		fail_msg("bench: %s", e.msg);
	return b;
}

static size_t file_lines(FILE *f)
{
	rewind(f);
	size_t n = 0;
	for (int c; (c = fgetc(f)) != EOF;)
		n += c == '\n';
	return n;
}

static void test_offline_outputs_follow_the_closed_form(void **state)
{
	(void)state;
	enum { N = 2000 };
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(DT_S, N);
	bc.hil.trace_every = 1;
	FILE *csv = tmpfile();
	assert_non_null(csv);
	size_t tapped = 0;
	bc.trace_csv = csv;
	bc.cols = HS_TRACE_COLS_HIL;
	bc.keep_rows = true;
	bc.tap = (hs_trace_sink){.fn = count_row, .ctx = &tapped};
	hs_bench *b = on_duty(&bc);
	hs_err e;
	assert_null(hs_bench_last_row(b));
	assert_int_equal(hs_bench_run(b, 0, &e), HS_OK);

	size_t n;
	const hs_trace_row *rows = hs_bench_rows(b, &n);
	assert_int_equal(n, N);
	assert_true(hs_bench_rows_ok(b));
	assert_int_equal(tapped, N);
	assert_int_equal(hs_bench_csv(b)->rows, N);
	fflush(csv);
	assert_int_equal(file_lines(csv), N + 1); /* and the header */
	assert_memory_equal(hs_bench_last_row(b), &rows[N - 1], sizeof rows[0]);
	for (size_t k = 0; k < n; k += 199) { /* row k: the state at k dt */
		double w, th;
		first_order(&bc.hil.motor, DUTY * bc.hil.motor.Vbat_V, (double)k * DT_S, &w, &th);
		assert_close(rows[k].t_s, (double)k * DT_S, 1e-12);
		assert_close(rows[k].s.omega_rad_s, w, 1e-5 * fabs(w) + 1e-6);
	}
	hs_host_timing ht;
	hs_bench_host_timing(b, &ht);
	assert_true(ht.virtual_time);
	assert_true(ht.kept);
	assert_string_equal(ht.why, "");

	size_t taken;
	hs_trace_row *mine = hs_bench_take_rows(b, &taken);
	assert_int_equal(taken, N);
	hs_bench_rows(b, &n);
	assert_int_equal(n, 0);
	free(mine);
	hs_bench_free(b);
	fclose(csv);
}

/* Offline with a bound runs exactly that many cycles, and then goes on. */
static void test_offline_bound_and_ticks(void **state)
{
	(void)state;
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(DT_S, 1000);
	bc.offline_chunk = 64;
	hs_bench *b = on_duty(&bc);
	hs_err e;
	assert_int_equal(hs_bench_run(b, 100, &e), HS_OK);
	assert_int_equal(hs_hil_steps(hs_bench_hil(b)), 100);
	assert_int_equal(hs_bench_run(b, 0, &e), HS_OK);
	assert_int_equal(hs_hil_steps(hs_bench_hil(b)), 1000);
	hs_bench_free(b);
}

typedef struct ticker {
	size_t n;
	size_t stop_after; /* 0: never */
} ticker;

static void on_tick(void *ctx, hs_bench *b)
{
	ticker *t = ctx;
	if (++t->n == t->stop_after)
		hs_bench_stop(b);
}

/* The tick comes between chunks, and may stop the run. */
static void test_offline_tick_stops(void **state)
{
	(void)state;
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(DT_S, 100000);
	bc.offline_chunk = 10;
	ticker t = {.stop_after = 3};
	bc.tick = on_tick;
	bc.ctx = &t;
	hs_bench *b = on_duty(&bc);
	hs_err e;
	assert_int_equal(hs_bench_run(b, 0, &e), HS_OK);
	assert_int_equal(t.n, 3);
	assert_int_equal(hs_hil_steps(hs_bench_hil(b)), 30); /* the third tick, after 30 */
	hs_bench_free(b);
}

/* Lockstep over the loopback: one reply per command, the closed form in
 * it; the record replayed gives the live trace byte for byte. */
static void test_lockstep_loopback_record_and_replay(void **state)
{
	(void)state;
	enum { N = 40 }; /* within the loopback's queues of 64 */
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_cmd cmd = one_duty(k, DUTY);
		assert_true(hs_endpoint_loopback_push(ep, &cmd));
	}
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(DT_S, N);
	bc.hil.trace_every = 1;
	bc.clock = HS_BENCH_LOCKSTEP;
	bc.idle_exit_ms = 100;
	bc.start_timeout_ms = 2000;
	FILE *live = tmpfile(), *rec = tmpfile(), *again = tmpfile();
	assert_non_null(live);
	assert_non_null(rec);
	assert_non_null(again);
	bc.trace_csv = live;
	bc.cols = hs_hil_trace_cols(&bc.hil, HS_TRACE_COLS_HIL);
	bc.record = rec;
	ticker t = {0};
	bc.tick = on_tick;
	bc.ctx = &t;
	hs_bench *b;
	assert_int_equal(hs_bench_new(&bc, ep, &b, &e), HS_OK);
	assert_ptr_equal(hs_bench_endpoint(b), ep);
	assert_int_equal(hs_bench_run(b, 0, &e), HS_OK);
	assert_int_equal(hs_hil_steps(hs_bench_hil(b)), N);
	for (unsigned k = 1; k <= N; k++) {
		hs_hil_reply r;
		assert_true(hs_endpoint_loopback_take(ep, &r));
		assert_int_equal(r.echo_seq, k);
		double w, th;
		first_order(&bc.hil.motor, DUTY * bc.hil.motor.Vbat_V, k * DT_S, &w, &th);
		assert_close(hs_hil_reply_get(&r, HS_ROLE_SPEED_RAD_S, 0, NAN), w,
			     1e-5 * fabs(w) + 1e-6);
	}
	hs_host_timing ht;
	hs_bench_host_timing(b, &ht);
	assert_true(ht.virtual_time && ht.kept);
	hs_bench_finish(b);
	hs_bench_free(b);
	fflush(live);
	fflush(rec);

	char path[] = "/tmp/hs-bench-rec-XXXXXX";
	int fd = mkstemp(path);
	assert_true(fd >= 0);
	FILE *copy = fdopen(fd, "w");
	rewind(rec);
	for (int c; (c = fgetc(rec)) != EOF;)
		fputc(c, copy);
	fclose(copy);
	hs_record r;
	assert_int_equal(hs_record_read(path, &r, &e), HS_OK);
	assert_int_equal(r.steps, N);
	assert_int_equal(hs_record_replay(&r, again, &e), HS_OK);
	hs_record_free(&r);
	unlink(path);
	fflush(again);
	rewind(live);
	rewind(again);
	size_t lines = 0;
	for (int a, c;;) {
		a = fgetc(live);
		c = fgetc(again);
		assert_int_equal(a, c);
		if (a == EOF)
			break;
		lines += a == '\n';
	}
	assert_int_equal(lines, N + 1);
	fclose(live);
	fclose(rec);
	fclose(again);
}

/* No first command: lockstep says so, by name, after its timeout. */
static void test_lockstep_no_command_times_out(void **state)
{
	(void)state;
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_loopback(&ep, &e), HS_OK);
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(DT_S, 10);
	bc.clock = HS_BENCH_LOCKSTEP;
	bc.start_timeout_ms = 50;
	hs_bench *b;
	assert_int_equal(hs_bench_new(&bc, ep, &b, &e), HS_OK);
	assert_int_equal(hs_bench_run(b, 0, &e), HS_ERR_TIMEOUT);
	assert_non_null(strstr(e.msg, "no command from the ECU"));
	assert_int_equal(hs_hil_steps(hs_bench_hil(b)), 0);
	hs_bench_free(b);
}

/* A plant that sleeps 3 ms in every 1 ms step: the host cannot keep the
 * period, whatever the machine, and the judge says so (and why). */
typedef struct slow_plant {
	hs_plant_model inner;
} slow_plant;

static void slow_step(void *ctx, const double *duty, const double *load, hs_axis_sample *pre)
{
	slow_plant *p = ctx;
	struct timespec ts = {0, 3 * 1000 * 1000};
	nanosleep(&ts, NULL);
	p->inner.step(p->inner.ctx, duty, load, pre);
}
static void slow_sensor(const void *ctx, size_t axis, hs_axis_sensor *out)
{
	const slow_plant *p = ctx;
	p->inner.sensor(p->inner.ctx, axis, out);
}
static uint64_t slow_steps(const void *ctx)
{
	const slow_plant *p = ctx;
	return p->inner.steps(p->inner.ctx);
}
static void slow_reset(void *ctx)
{
	slow_plant *p = ctx;
	p->inner.reset(p->inner.ctx);
}

static void test_host_that_lost_time_is_judged(void **state)
{
	(void)state;
	hs_motor_params m = first_order_motor();
	hs_plant *bank = test_plant(&m, HS_SOLVER_ZOH, 1e-3, false);
	slow_plant sp = {.inner = hs_plant_bank_model(bank)};
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(1e-3, 20);
	bc.hil.plant_model = (hs_plant_model){.step = slow_step,
					      .sensor = slow_sensor,
					      .steps = slow_steps,
					      .reset = slow_reset,
					      .ctx = &sp};
	bc.clock = HS_BENCH_REALTIME;
	bc.engine.period_ns = 1000000;
	bc.engine.grace_cycles = 0;
	bc.engine.cycles = 20;
	hs_bench *b = on_duty(&bc);
	hs_err e;
	assert_int_equal(hs_bench_run(b, 0, &e), HS_OK);
	assert_false(hs_bench_running(b));
	hs_host_timing ht;
	hs_bench_host_timing(b, &ht);
	assert_false(ht.virtual_time);
	assert_false(ht.kept);
	assert_false(ht.peer_late); /* the plant was slow, no peer */
	assert_true(ht.overruns > 0);
	assert_non_null(strstr(ht.why, "overrun"));
	hs_bench_free(b);
	hs_plant_free(bank);
}

/* An ECU emulated on this host (PIL's QEMU) sends a command every period;
 * a 300 ms gap between two is the emulator's slip, the host's: judged so,
 * with the gap, over a real UDP link from the ECU client. */
static void test_an_emulated_peers_gap_is_the_hosts(void **state)
{
	(void)state;
	hs_endpoint_opts eo;
	hs_endpoint_opts_defaults(&eo, 1, 2e-3);
	eo.wall_s = 2e-3;
	eo.lockstep = false;
	hs_endpoint *ep;
	hs_err e;
	assert_int_equal(hs_endpoint_open("udp:127.0.0.1:0", &eo, &ep, &e), HS_OK);
	char link[64];
	snprintf(link, sizeof link, "udp:127.0.0.1:%u", hs_endpoint_local_port(ep));
	hs_bench_cfg bc;
	hs_bench_cfg_defaults(&bc);
	bc.hil = first_order_cfg(2e-3, 0);
	bc.clock = HS_BENCH_REALTIME;
	bc.engine.period_ns = 2000000;
	bc.peer_slip_s = 0.05;
	hs_bench *b;
	assert_int_equal(hs_bench_new(&bc, ep, &b, &e), HS_OK);
	assert_int_equal(hs_bench_start(b, &e), HS_OK);
	hs_ecu *ecu;
	assert_int_equal(hs_ecu_open(link, &ecu, &e), HS_OK);
	double duty = DUTY;
	for (int k = 0; k < 40; k++) {
		if (k == 20) {
			struct timespec gap = {0, 300 * 1000 * 1000};
			nanosleep(&gap, NULL);
		}
		assert_int_equal(hs_ecu_send(ecu, &duty, 1, 0, NULL), HS_OK);
		struct timespec nap = {0, 2 * 1000 * 1000};
		nanosleep(&nap, NULL);
		hs_bench_poll(b);
	}
	hs_bench_halt(b);
	hs_ecu_close(ecu);
	hs_endpoint_counts c;
	hs_endpoint_counts_get(ep, &c);
	assert_true(c.commands >= 2);
	hs_host_timing ht;
	hs_bench_host_timing(b, &ht);
	assert_false(ht.kept);
	assert_true(ht.peer_gap_max_ms >= 290.0);
	assert_non_null(strstr(ht.why, "the emulated ECU slipped"));
	assert_false(ht.peer_late); /* its gaps, not its own account: a slow cycle reads late too */
	hs_bench_free(b);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_offline_outputs_follow_the_closed_form),
	    cmocka_unit_test(test_offline_bound_and_ticks),
	    cmocka_unit_test(test_offline_tick_stops),
	    cmocka_unit_test(test_lockstep_loopback_record_and_replay),
	    cmocka_unit_test(test_lockstep_no_command_times_out),
	    cmocka_unit_test(test_host_that_lost_time_is_judged),
	    cmocka_unit_test(test_an_emulated_peers_gap_is_the_hosts),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
