/* The recorder (hilsim/record.h): what the cycle pushes through its sink,
 * written with the header, each line's format and the end line's CRC,
 * read back by hs_record_read. The CRC's oracle is zlib's crc32 over the
 * bytes before the end line; the line formats are record.h's. */
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "first_order.h"
#include "hilsim/record.h"
#include "hs_test.h"

static char *slurp(FILE *f, size_t *len)
{
	fflush(f);
	long n = ftell(f);
	char *buf = malloc((size_t)n + 1);
	rewind(f);
	if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n)
		fail_msg("cannot read the record back");
	buf[n] = '\0';
	*len = (size_t)n;
	return buf;
}

static hs_hil_cfg record_cfg(void)
{
	hs_hil_cfg c;
	hs_hil_cfg_defaults(&c);
	c.motor = test_preset("re30-48v");
	return c;
}

static void test_entries_are_written_in_order_with_a_crc_zlib_agrees_with(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_rec_XXXXXX";
	FILE *f = fdopen(mkstemp(path), "w+");
	assert_non_null(f);
	hs_hil_cfg c = record_cfg();
	hs_record_meta meta = {.live = true, .live_seed = 42};
	hs_recorder *rec;
	hs_err e;
	assert_int_equal(hs_recorder_new(f, &c, &meta, &rec, &e), HS_OK);
	hs_hil_record_sink sink = hs_recorder_sink(rec);
	hs_hil_cmd cmd = one_duty(7, 0.5);
	cmd.t_ns = 123;
	sink.cmd(sink.ctx, 2, &cmd);
	sink.skipped(sink.ctx, 3, 5);
	sink.flags(sink.ctx, 6, 1);
	assert_true(sink.ctl(sink.ctx, 7, "load 0 0.01"));
	assert_false(sink.ctl(sink.ctx, 8, "two\nlines")); /* not printable: not recorded */
	char long_text[HS_HIL_CTL_TEXT + 8];
	memset(long_text, 'x', sizeof long_text - 1);
	long_text[sizeof long_text - 1] = '\0';
	assert_false(sink.ctl(sink.ctx, 8, long_text));
	assert_int_equal(hs_recorder_drain(rec), 1); /* one command line */
	hs_recorder_finish(rec, 10);
	assert_int_equal(hs_recorder_dropped(rec), 0);
	hs_recorder_free(rec);

	size_t len;
	char *text = slurp(f, &len);
	assert_non_null(strstr(text, "#! version=3\n#! live_seed=42\n"));
	/* the entries in the order pushed, in record.h's formats (duty in C99 hex) */
	const char *body =
	    strstr(text, "\n2,123,7,0x1p-1\nskip,3,5\nflags,6,1\nctl,7,load 0 0.01\nend,");
	assert_non_null(body);
	const char *end = strstr(text, "end,");
	unsigned long want = crc32(0L, (const Bytef *)text, (uInt)(end - text));
	char end_line[64];
	snprintf(end_line, sizeof end_line, "end,10,0,%08lx\n", want);
	assert_string_equal(end, end_line);
	free(text);

	hs_record r;
	if (hs_record_read(path, &r, &e))
		fail_msg("%s", e.msg);
	assert_int_equal(r.n_cmds, 1);
	assert_int_equal(r.cmds[0].cycle, 2);
	assert_int_equal(r.cmds[0].cmd.seq, 7);
	assert_int_equal(r.cmds[0].cmd.n, 1);
	assert_int_equal(r.cmds[0].cmd.ch[0].role, HS_ROLE_DUTY);
	assert_int_equal(r.cmds[0].cmd.ch[0].index, 0);
	assert_true(r.cmds[0].cmd.ch[0].value == 0.5);
	assert_int_equal(r.n_skips, 1);
	assert_int_equal(r.skips[0].from, 3);
	assert_int_equal(r.skips[0].to, 5);
	assert_int_equal(r.n_flags, 1);
	assert_int_equal(r.n_ctls, 1);
	assert_string_equal(r.ctls[0].text, "load 0 0.01");
	assert_true(r.live);
	assert_int_equal(r.live_seed, 42);
	assert_int_equal(r.steps, 10);
	assert_true(r.cfg.motor.R_ohm == c.motor.R_ohm);
	hs_record_free(&r);
	fclose(f);
	unlink(path);
}

/* A ring that overflows (nobody drained it) says so in the end line, and
 * the reader refuses such a record. */
static void test_a_record_that_lost_entries_is_refused(void **state)
{
	(void)state;
	char path[] = "/tmp/hs_rec_XXXXXX";
	FILE *f = fdopen(mkstemp(path), "w+");
	hs_hil_cfg c = record_cfg();
	hs_recorder *rec;
	hs_err e;
	assert_int_equal(hs_recorder_new(f, &c, NULL, &rec, &e), HS_OK);
	hs_hil_record_sink sink = hs_recorder_sink(rec);
	hs_hil_cmd cmd = one_duty(1, 0.25);
	for (uint64_t k = 0; k < 40000; k++)
		sink.cmd(sink.ctx, k, &cmd);
	uint64_t lost = hs_recorder_dropped(rec);
	assert_true(lost > 0);
	assert_int_equal(sink.dropped(sink.ctx), lost);
	hs_recorder_finish(rec, 40000);
	hs_recorder_free(rec);
	size_t len;
	char *text = slurp(f, &len);
	char want[64];
	snprintf(want, sizeof want, "end,40000,%llu,", (unsigned long long)lost);
	assert_non_null(strstr(text, want));
	assert_non_null(strstr(text, "#! version=2\n")); /* no live controls */
	free(text);
	hs_record r;
	assert_int_not_equal(hs_record_read(path, &r, &e), HS_OK);
	assert_non_null(strstr(e.msg, "lost"));
	fclose(f);
	unlink(path);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_entries_are_written_in_order_with_a_crc_zlib_agrees_with),
	    cmocka_unit_test(test_a_record_that_lost_entries_is_refused),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
