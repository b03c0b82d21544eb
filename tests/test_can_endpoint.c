/* The CAN endpoint in the cycle without SocketCAN: its bus is one end of a
 * SOCK_SEQPACKET socketpair (a struct can_frame per packet, as a raw CAN
 * socket gives), the test is the rest of the bus. A small matrix without
 * E2E, so every byte is checked by hand against the DBC's layout: duties
 * 16-bit little-endian signed at 1e-4, counts 32-bit little-endian signed,
 * speed 16-bit big-endian (Motorola) signed at 0.25 rpm. The plant's values
 * are the first-order closed form (L = 0), as in test_endpoint.c; frame
 * periods are the DBC's GenMsgCycleTime (1 ms counts, 10 ms telemetry). */
#include <fcntl.h>
#include <linux/can.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "first_order.h"
#include "hilsim/canlink.h"
#include "hilsim/endpoint.h"
#include "hilsim/hil.h"
#include "hilsim/socketcan.h"
#include "hs_test.h"

#define DT_S 1e-3
#define DUTY 0.75
#define N    40

static const char dbc_text[] = "VERSION \"\"\n"
			       "NS_ :\n"
			       "BS_:\n"
			       "BU_: ECU HIL\n"
			       "BO_ 256 Cmd: 8 ECU\n"
			       " SG_ Duty0 : 0|16@1- (0.0001,0) [-1|1] \"\" HIL\n"
			       "BO_ 272 Counts: 8 HIL\n"
			       " SG_ Counts0 : 0|32@1- (1,0) [0|0] \"counts\" ECU\n"
			       "BO_ 288 Telem: 8 HIL\n"
			       " SG_ Speed0 : 7|16@0- (0.25,0) [-8192|8191.75] \"rpm\" ECU\n"
			       "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 10000;\n"
			       "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
			       "BA_ \"GenMsgCycleTime\" BO_ 256 1;\n"
			       "BA_ \"GenMsgCycleTime\" BO_ 272 1;\n"
			       "BA_ \"GenMsgCycleTime\" BO_ 288 10;\n";

static const char map_text[] = "[command]\n"
			       "frame = Cmd\n"
			       "duty_0 = Duty0\n"
			       "[frame Counts]\n"
			       "Counts0 = counts:0\n"
			       "[frame Telem]\n"
			       "Speed0 = speed_rpm:0\n";

static void write_file(char *path, const char *text)
{
	int fd = mkstemp(path);
	if (fd < 0 || write(fd, text, strlen(text)) != (ssize_t)strlen(text) || close(fd) != 0)
		fail_msg("cannot write %s", path);
}

/* A CAN endpoint on one end of a socketpair (*peer: the other end, the
 * test's), the matrix above in two files (removed by close_test). */
typedef struct can_test {
	char dbc[32], map[32];
	int peer;
	hs_endpoint *ep;
} can_test;

static void open_faulted(can_test *t, const hs_frame_faults *ff)
{
	snprintf(t->dbc, sizeof t->dbc, "/tmp/hs_can_dbc_XXXXXX");
	snprintf(t->map, sizeof t->map, "/tmp/hs_can_map_XXXXXX");
	write_file(t->dbc, dbc_text);
	write_file(t->map, map_text);
	int sv[2];
	assert_int_equal(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
	hs_can_bus *bus;
	hs_err e;
	assert_int_equal(hs_can_bus_wrap_fd(sv[0], false, &bus, &e), HS_OK);
	hs_endpoint_opts o;
	hs_endpoint_opts_defaults(&o, 1, DT_S);
	o.dbc = t->dbc;
	o.map = t->map;
	o.frame_faults = ff;
	if (hs_can_endpoint_on(bus, "test-bus", &o, &t->ep, &e))
		fail_msg("%s", e.msg);
	t->peer = sv[1];
}

static void open_test(can_test *t)
{
	open_faulted(t, NULL);
}

static void close_test(can_test *t)
{
	close(t->peer);
	unlink(t->dbc);
	unlink(t->map);
}

static void test_the_can_endpoint_answers_each_command_with_the_frames_due(void **state)
{
	(void)state;
	can_test t;
	open_test(&t);
	hs_endpoint *ep = t.ep;
	hs_err e;
	assert_string_equal(hs_endpoint_kind(ep), "can");
	/* the ECU's commands, all queued first: duty 0.75 = raw 7500 = 0x1d4c */
	for (int k = 0; k < N; k++) {
		struct can_frame f = {.can_id = 256, .len = 8, .data = {0x4c, 0x1d}};
		assert_int_equal(write(t.peer, &f, sizeof f), (ssize_t)sizeof f);
	}
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	assert_int_equal(hs_hil_lockstep(h, 100, 1000), HS_OK);
	assert_int_equal(hs_hil_steps(h), N);
	/* what hilsim sent: a counts frame after every step, a telemetry frame
	 * after the first and every 10th */
	int counts = 0, telem = 0;
	struct can_frame f;
	while (read(t.peer, &f, sizeof f) == (ssize_t)sizeof f) {
		if (f.can_id == 272) {
			counts++;
			double w, th;
			first_order(&c.motor, DUTY * c.motor.Vbat_V, counts * DT_S, &w, &th);
			int32_t raw =
			    (int32_t)((uint32_t)f.data[0] | (uint32_t)f.data[1] << 8 |
				      (uint32_t)f.data[2] << 16 | (uint32_t)f.data[3] << 24);
			double want = floor(th * c.motor.cpr / (2 * M_PI));
			if (fabs(raw - want) > 1)
				fail_msg("counts frame %d: %d, the closed form %.0f", counts, raw,
					 want);
		} else if (f.can_id == 288) {
			telem++;
			int step = telem == 1 ? 1 : (telem - 1) * 10;
			double w, th;
			first_order(&c.motor, DUTY * c.motor.Vbat_V, step * DT_S, &w, &th);
			int16_t raw = (int16_t)((uint16_t)f.data[0] << 8 | f.data[1]);
			double rpm = raw * 0.25, want = w * 60 / (2 * M_PI);
			if (fabs(rpm - want) > 0.25 + 1e-4 * want)
				fail_msg(
				    "telemetry frame %d (step %d): %.2f rpm, the closed form %.2f",
				    telem, step, rpm, want);
		} else {
			fail_msg("a frame of id %u from hilsim", f.can_id);
		}
	}
	assert_int_equal(counts, N);
	assert_int_equal(telem, 1 + N / 10);
	hs_endpoint_counts ec;
	hs_endpoint_counts_get(ep, &ec);
	assert_int_equal(ec.commands, N);
	assert_int_equal(ec.replies, counts + telem);
	assert_int_equal(ec.rejected, 0);
	hs_hil_free(h);
	close_test(&t);
}

/* Frames that are not the command, or not its length, are counted as
 * rejected and never applied: the plant stays at rest. */
static void test_frames_that_are_not_the_command_are_rejected(void **state)
{
	(void)state;
	can_test t;
	open_test(&t);
	hs_endpoint *ep = t.ep;
	hs_err e;
	struct can_frame other = {.can_id = 300, .len = 8, .data = {0x4c, 0x1d}};
	struct can_frame shorter = {.can_id = 256, .len = 2, .data = {0x4c, 0x1d}};
	assert_int_equal(write(t.peer, &other, sizeof other), (ssize_t)sizeof other);
	assert_int_equal(write(t.peer, &shorter, sizeof shorter), (ssize_t)sizeof shorter);
	hs_hil_cfg c = first_order_cfg(DT_S, 0);
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, ep, &h, &e), HS_OK);
	/* no valid command within the start timeout */
	assert_int_equal(hs_hil_lockstep(h, 0, 200), HS_ERR_TIMEOUT);
	hs_endpoint_counts ec;
	hs_endpoint_counts_get(ep, &ec);
	assert_int_equal(ec.commands, 0);
	assert_int_equal(ec.rejected, 2);
	assert_int_equal(hs_hil_steps(h), 0);
	hs_hil_free(h);
	close_test(&t);
}

/* A scripted fault: one kind on for the whole run, with its p and value;
 * every draw 0.5. */
typedef struct fake_fault {
	hs_frame_fault kind;
	double p, value;
	int draws;
} fake_fault;

static bool fake_active(void *ctx, hs_frame_fault kind, double *p, double *value)
{
	fake_fault *f = ctx;
	*p = f->p;
	*value = f->value;
	return kind == f->kind;
}

static double fake_draw(void *ctx)
{
	((fake_fault *)ctx)->draws++;
	return 0.5;
}

/* N steps under one frame fault; the frames the bus saw, by id. */
static void run_faulted(fake_fault *ff, int *counts, int *telem, int *first_counts_step)
{
	hs_frame_faults faults = {.active = fake_active, .draw = fake_draw, .ctx = ff};
	can_test t;
	open_faulted(&t, &faults);
	hs_err e;
	for (int k = 0; k < N; k++) {
		struct can_frame f = {.can_id = 256, .len = 8, .data = {0x4c, 0x1d}};
		assert_int_equal(write(t.peer, &f, sizeof f), (ssize_t)sizeof f);
	}
	hs_hil_cfg c = first_order_cfg(DT_S, N);
	hs_hil *h;
	assert_int_equal(hs_hil_new(&c, t.ep, &h, &e), HS_OK);
	assert_int_equal(hs_hil_lockstep(h, 100, 1000), HS_OK);
	*counts = *telem = 0;
	*first_counts_step = -1;
	struct can_frame f;
	while (read(t.peer, &f, sizeof f) == (ssize_t)sizeof f) {
		if (f.can_id == 288) {
			(*telem)++;
			continue;
		}
		assert_int_equal(f.can_id, 272);
		if ((*counts)++ == 0) { /* which step's counts it carries: the closed form's */
			int32_t raw =
			    (int32_t)((uint32_t)f.data[0] | (uint32_t)f.data[1] << 8 |
				      (uint32_t)f.data[2] << 16 | (uint32_t)f.data[3] << 24);
			for (int step = 1; step <= N && *first_counts_step < 0; step++) {
				double w, th;
				first_order(&c.motor, DUTY * c.motor.Vbat_V, step * DT_S, &w, &th);
				if (fabs(raw - floor(th * c.motor.cpr / (2 * M_PI))) <= 1)
					*first_counts_step = step;
			}
		}
	}
	hs_hil_free(h);
	close_test(&t);
}

/* The frame faults a scenario gives (hs_frame_faults), on the frames the
 * bus sees: a drop whose draw is under p loses every frame, one over p
 * none; bus-off sends nothing and draws nothing; a delay of 3 steps holds
 * each frame until the send 3 steps on, so the last 3 steps' frames never
 * leave; a counter stuck on a matrix without E2E changes nothing. */
static void test_frame_faults_act_on_the_frames_sent(void **state)
{
	(void)state;
	int counts, telem, first;
	fake_fault drop = {.kind = HS_FRAME_DROP, .p = 1.0};
	run_faulted(&drop, &counts, &telem, &first);
	assert_int_equal(counts + telem, 0);
	assert_int_equal(drop.draws, N + 1 + N / 10);

	fake_fault keep = {.kind = HS_FRAME_DROP, .p = 0.25};
	run_faulted(&keep, &counts, &telem, &first);
	assert_int_equal(counts, N);
	assert_int_equal(telem, 1 + N / 10);
	assert_int_equal(first, 1);

	fake_fault off = {.kind = HS_FRAME_BUS_OFF, .p = 1.0};
	run_faulted(&off, &counts, &telem, &first);
	assert_int_equal(counts + telem, 0);
	assert_int_equal(off.draws, 0);

	fake_fault delay = {.kind = HS_FRAME_DELAY, .value = 3};
	run_faulted(&delay, &counts, &telem, &first);
	assert_int_equal(counts, N - 3); /* steps 1..37 */
	assert_int_equal(telem, N / 10); /* steps 1, 10, 20 and 30; 40's is held */
	assert_int_equal(first, 1);      /* late, but step 1's */

	fake_fault stuck = {.kind = HS_FRAME_COUNTER_STUCK, .p = 1.0};
	run_faulted(&stuck, &counts, &telem, &first);
	assert_int_equal(counts, N);
	assert_int_equal(telem, 1 + N / 10);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_the_can_endpoint_answers_each_command_with_the_frames_due),
	    cmocka_unit_test(test_frames_that_are_not_the_command_are_rejected),
	    cmocka_unit_test(test_frame_faults_act_on_the_frames_sent),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
