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

static void open_test(can_test *t)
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
	if (hs_can_endpoint_on(bus, "test-bus", &o, &t->ep, &e))
		fail_msg("%s", e.msg);
	t->peer = sv[1];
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

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_the_can_endpoint_answers_each_command_with_the_frames_due),
	    cmocka_unit_test(test_frames_that_are_not_the_command_are_rejected),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
