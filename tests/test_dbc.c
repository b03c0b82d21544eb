/* The DBC reader and the CAN map: every construct of the subset, every
 * refusal with its file and line, E2E against the CRC's published check
 * value, bus-load arithmetic against the frame-length formula by hand.
 * (The bit packing is checked against python3-canmatrix in
 * python/tests/test_dbc.py.) */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/canlink.h"
#include "hilsim/canmap.h"
#include "hilsim/dbc.h"
#include "hs_test.h"

#define HEAD "VERSION \"1\"\n\nNS_ :\n\tNS_DESC_\n\tCM_\n\tSG_MUL_VAL_\n\nBS_:\n\nBU_: ECU HIL\n"

static void test_every_construct_of_the_subset(void **state)
{
	(void)state;
	const char *text = HEAD "BO_ 256 Cmd: 8 ECU\n"
				" SG_ Duty : 0|16@1- (0.0001,0) [-1|1] \"\" HIL\n"
				" SG_ Mode : 16|2@1+ (1,0) [0|3] \"\" HIL,ECU\n"
				"BO_ 2147483905 Ext: 64 HIL\n"
				" SG_ Big : 7|16@0- (0.5,-10) [-100|100] \"rpm\" ECU\n"
				"BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\n"
				"BA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n"
				"BA_ \"GenMsgCycleTime\" BO_ 256 5;\n"
				"VAL_ 256 Mode 0 \"off\" 1 \"run\" ;\n"
				"CM_ \"the network\";\n"
				"CM_ BU_ ECU \"a node\";\n"
				"CM_ BO_ 256 \"two\nlines\";\n"
				"CM_ SG_ 256 Duty \"duty\";\n"
				"// a comment line\n";
	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_string(text, "t.dbc", &d, &e))
		fail_msg("%s", e.msg);
	assert_int_equal(d.n_msgs, 2);
	const hs_dbc_message *c = hs_dbc_message_by_name(&d, "Cmd");
	assert_non_null(c);
	assert_true(c->id == 256 && !c->extended && c->dlc == 8 && c->cycle_ms == 5.0);
	assert_string_equal(c->sender, "ECU");
	assert_string_equal(c->comment, "two\nlines");
	const hs_dbc_signal *duty = hs_dbc_signal_by_name(c, "Duty");
	assert_true(duty->intel && duty->is_signed && duty->length == 16 && duty->factor == 1e-4);
	assert_string_equal(duty->comment, "duty");
	const hs_dbc_signal *mode = hs_dbc_signal_by_name(c, "Mode");
	assert_int_equal(mode->n_values, 2);
	assert_string_equal(mode->values[1].text, "run");
	const hs_dbc_message *x = hs_dbc_message_by_id(&d, 257, true);
	assert_non_null(x);
	assert_true(x->dlc == 64 && x->cycle_ms == 0);
	const hs_dbc_signal *big = hs_dbc_signal_by_name(x, "Big");
	assert_true(!big->intel && big->offset == -10 && big->min == -100);
	assert_string_equal(big->unit, "rpm");

	/* physical values: scaled, rounded, saturated and counted */
	uint8_t buf[64] = {0};
	assert_true(hs_dbc_encode(buf, duty, -0.25));
	assert_int_equal(hs_dbc_raw_to_int(duty, hs_dbc_get_raw(buf, duty)), -2500);
	assert_close(hs_dbc_decode(buf, duty), -0.25, 1e-12);
	assert_false(hs_dbc_encode(buf, duty, 1.5)); /* over max: saturates at 1 */
	assert_close(hs_dbc_decode(buf, duty), 1.0, 1e-12);
	assert_false(hs_dbc_encode(buf, big, 1e9));
	assert_close(hs_dbc_decode(buf, big), 100.0, 1e-12);
	hs_dbc_encode_wrapped(buf, mode, 6); /* 6 mod 4 */
	assert_int_equal(hs_dbc_get_raw(buf, mode), 2);
	hs_dbc_free(&d);
}

static void refused(const char *body, const char *want)
{
	char text[2048];
	snprintf(text, sizeof text, HEAD "%s", body);
	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_string(text, "bad.dbc", &d, &e) == HS_OK)
		fail_msg("accepted: %s", body);
	if (!strstr(e.msg, want))
		fail_msg("for %s: message '%s' lacks '%s'", body, e.msg, want);
}

static void test_every_refusal_names_file_line_and_construct(void **state)
{
	(void)state;
	/* all of a file's errors, not the first: the reader goes on at the
	 * next statement */
	refused("FOO_ 1 2;\nBO_ 1 A: 9 E\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" H\n"
		"BO_ 2 B: 8 E\n SG_ T : 0|8@2+ (1,0) [0|0] \"\" H\nSIG_VALTYPE_ 2 T : 1;\n",
		"bad.dbc:11: FOO_: not supported (hilsim reads");
	refused("FOO_ 1 2;\nBO_ 1 A: 9 E\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" H\n"
		"BO_ 2 B: 8 E\n SG_ T : 0|8@2+ (1,0) [0|0] \"\" H\nSIG_VALTYPE_ 2 T : 1;\n",
		"; and 2 more: bad.dbc:12: BO_ A: 9 bytes");
	refused("BO_ 1 A: 9 E\nBO_ 2 B: 8 E\n SG_ T : 0|8@2+ (1,0) [0|0] \"\" H\n",
		"; and 1 more: bad.dbc:13: SG_ T: byte order must be @0 or @1");
	/* HEAD is 10 lines: the body starts on line 11 */
	refused("BO_ 1 A: 8 E\n SG_ S m3x : 0|8@1+ (1,0) [0|0] \"\" H\n",
		"bad.dbc:12: SG_ S m3x: expected M, mN or mNM");
	refused("BO_ 1 A: 8 E\n SG_ S : 0|16@1+ (1,0) [0|0] \"\" H\nSIG_VALTYPE_ 1 S : 1;\n",
		"bad.dbc:13: SIG_VALTYPE_ S: float32 (1) needs 32 bits, the signal has 16");
	refused("BO_ 1 A: 8 E\nBO_ 1 B: 8 E\n",
		"bad.dbc:12: BO_ B: id or name already used on line 11");
	refused("BO_ 4096 A: 8 E\n", "id 0x1000 does not fit 11 bits");
	refused("BO_ 1 A: 9 E\n", "bad.dbc:11: BO_ A: 9 bytes");
	refused("BO_ 1 A: 8 E\n SG_ S : 0|8@2+ (1,0) [0|0] \"\" H\n",
		"byte order must be @0 or @1");
	refused("CM_ \"never ends;\n", "bad.dbc:11: a string that never ends");
	refused(" SG_ S : 0|8@1+ (1,0) [0|0] \"\" H\n", "bad.dbc:11: SG_ outside a BO_");
	refused("BO_ 1 A: 8 E\n SG_ S : 0|8@1+ (1,0 [0|0] \"\" H\n", "bad.dbc:12: SG_ offset");
}

/* What production files hold and Vector's tools read: names that start
 * with a digit, a BU_ over several lines, an escaped quote in a comment,
 * VAL_TABLE_ and BO_TX_BU_, VECTOR__INDEPENDENT_SIG_MSG; comments and
 * value descriptions on frames or signals the file does not have, and a
 * broken one, are warnings with their line, not refusals. */
static void test_real_world_constructs_load_and_warn(void **state)
{
	(void)state;
	const char *text = "VERSION \"\"\nNS_ :\n\tCM_\nBS_:\nBU_: ECU\n  HIL 2ND_NODE\n\n"
			   "VAL_TABLE_ Gears 0 \"P\" 1 \"R\" ;\n"
			   "BO_ 100 4WD_Status: 8 ECU\n"
			   " SG_ 2WD_Active : 0|1@1+ (1,0) [0|1] \"\" HIL\n"
			   " SG_ Gear : 8|4@1+ (1,0) [0|15] \"\" HIL 2ND_NODE\n"
			   "BO_TX_BU_ 100 : ECU,HIL;\n"
			   "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
			   " SG_ Orphan : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"
			   "CM_ SG_ 100 Gear \"the \\\"selected\\\" gear\";\n"
			   "CM_ SG_ 3221225472 Orphan \"on no frame\";\n"
			   "CM_ BO_ 200 \"a frame deleted long ago\";\n"
			   "VAL_ 100 Nope 0 \"a\" ;\n"
			   "VAL_ 100 Gear 0 \"P\" 1 ;\n"
			   "CM_ SG_ 100 Gear 42;\n"
			   "BA_DEF_ BO_ \"GenMsgSendType\" ENUM \"Cyclic\",\"OnEvent\";\n"
			   "BA_DEF_DEF_ \"GenMsgSendType\" \"Cyclic\";\n"
			   "BA_DEF_DEF_ \"GenSigStartValue\" 0;\n"
			   "BA_ \"BusType\" \"CAN FD\";\n"
			   "BA_ \"NodeLayerModules\" BU_ ECU \"CANoeILNVector.dll\";\n"
			   "BA_ \"GenMsgSendType\" BO_ 100 1;\n"
			   "BA_ \"GenMsgCycleTime\" BO_ 100 20;\n"
			   "BA_ \"GenSigStartValue\" SG_ 100 Gear 3;\n"
			   "BA_ \"GenMsgSendType\" BO_ 300 1;\n"
			   "BO_ 101 Ranges: 8 ECU\n"
			   " SG_ Angle : 0|16@1- (0.1,0) [500|-500] \"deg\" HIL\n"
			   "CM_ SG_ 101 Angle \"no semicolon\"\n"
			   "VAL_ 101 Angle 0 \"zero\"\n"
			   "CM_ SG_ 101 \"a comment that lost its signal's name\";\n"
			   "BO_ 102 Muxed: 8 ECU\n"
			   " SG_ Page M : 0|8@1+ (1,0) [0|0] \"\" HIL\n"
			   " SG_ Temp m0 : 8|16@1+ (1,0) [0|0] \"\" HIL\n"
			   " SG_ Volt m1 : 8|16@1+ (1,0) [0|0] \"\" HIL\n"
			   " SG_ Sub m2M : 8|8@1+ (1,0) [0|0] \"\" HIL\n"
			   "SG_MUL_VAL_ 102 Sub Page 2-2;\n";
	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_string(text, "real.dbc", &d, &e) != HS_OK)
		fail_msg("%s", e.msg);
	assert_int_equal(d.n_msgs, 3); /* the independent signals are on no frame */
	/* multiplexing: the multiplexor, two pages over one field (no overlap
	 * warning: never in one frame together), and an extended one */
	const hs_dbc_message *mx = hs_dbc_message_by_name(&d, "Muxed");
	assert_non_null(mx);
	const hs_dbc_signal *pg = hs_dbc_signal_by_name(mx, "Page"),
			    *vo = hs_dbc_signal_by_name(mx, "Volt"),
			    *sub = hs_dbc_signal_by_name(mx, "Sub");
	assert_true(pg->multiplexor && !pg->multiplexed);
	assert_true(vo->multiplexed && vo->mux_value == 1 && !vo->multiplexor);
	assert_true(sub->multiplexed && sub->mux_value == 2 && sub->multiplexor);
	const hs_dbc_message *m = hs_dbc_message_by_name(&d, "4WD_Status");
	assert_non_null(m);
	assert_int_equal(m->n_signals, 2);
	const hs_dbc_signal *g = hs_dbc_signal_by_name(m, "Gear");
	assert_non_null(hs_dbc_signal_by_name(m, "2WD_Active"));
	assert_non_null(g);
	assert_string_equal(g->comment, "the \\\"selected\\\" gear"); /* kept as written */
	assert_int_equal(d.n_warnings, 10);
	assert_non_null(strstr(d.warnings, "real.dbc:31: SG_ Angle: range [500|-500]: min > max; "
					   "taken as no range"));
	assert_non_null(strstr(d.warnings, "real.dbc:32: CM_: no ';' before VAL_ (line 33)"));
	assert_non_null(strstr(d.warnings, "real.dbc:33: VAL_: no ';' before CM_ (line 34)"));
	assert_non_null(strstr(d.warnings, "real.dbc:34: CM_ SG_: expected a name"));
	assert_non_null(
	    strstr(d.warnings, "real.dbc:29: BA_ \"GenMsgSendType\": no BO_ 300 above"));
	/* every BA_ kept, and queryable with its default */
	assert_int_equal(d.n_attrs, 7); /* the one on BO_ 300 skipped */
	const hs_dbc_attr *a = hs_dbc_attribute(&d, "GenMsgSendType", m, NULL);
	assert_true(a && !a->is_string && a->number == 1 && a->line == 26);
	assert_true(m->cycle_ms == 20);
	a = hs_dbc_attribute(&d, "GenSigStartValue", m, g);
	assert_true(a && a->number == 3);
	a = hs_dbc_attribute(&d, "GenSigStartValue", m, hs_dbc_signal_by_name(m, "2WD_Active"));
	assert_true(a && a->on == HS_DBC_DEFAULT && a->number == 0); /* the default */
	a = hs_dbc_attribute(&d, "BusType", NULL, NULL);
	assert_true(a && a->is_string);
	assert_string_equal(a->text, "CAN FD");
	assert_null(hs_dbc_attribute(&d, "NoSuchAttribute", m, NULL));
	const char *want[] = {"real.dbc:16: CM_ SG_: no BO_ 3221225472 above (VECTOR__INDEPENDENT",
			      "real.dbc:17: CM_ BO_: no BO_ 200 above",
			      "real.dbc:18: VAL_: no signal Nope in BO_ 4WD_Status",
			      "real.dbc:19: VAL_ Gear: expected a description",
			      "real.dbc:20: CM_: expected the text"};
	for (size_t k = 0; k < sizeof want / sizeof want[0]; k++)
		if (!strstr(d.warnings, want[k]))
			fail_msg("warnings lack %s: [%s]", want[k], d.warnings);
	hs_dbc_free(&d);
	assert_null(d.warnings);
}

/* Float signals (SIG_VALTYPE_ 1 and 2): IEEE 754 bits, checked against
 * the standard's encodings by hand (1.5f = 0x3FC00000, -2.0 =
 * 0xC000000000000000), Intel and Motorola. */
static void test_float_signals(void **state)
{
	(void)state;
	const char *text = HEAD "BO_ 1 F: 16 E\n"
				" SG_ F32 : 0|32@1- (1,0) [0|0] \"\" H\n"
				" SG_ F64 : 64|64@1- (1,0) [0|0] \"\" H\n"
				"BO_ 2 M: 8 E\n"
				" SG_ G32 : 7|32@0- (2,1) [0|0] \"\" H\n"
				"SIG_VALTYPE_ 1 F32 : 1;\nSIG_VALTYPE_ 1 F64 : 2;\n"
				"SIG_VALTYPE_ 2 G32 : 1;\n";
	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_string(text, "f.dbc", &d, &e) != HS_OK)
		fail_msg("%s", e.msg);
	const hs_dbc_message *f = hs_dbc_message_by_name(&d, "F"),
			     *m = hs_dbc_message_by_name(&d, "M");
	const hs_dbc_signal *f32 = hs_dbc_signal_by_name(f, "F32"),
			    *f64 = hs_dbc_signal_by_name(f, "F64"),
			    *g32 = hs_dbc_signal_by_name(m, "G32");
	assert_int_equal(f32->float_bits, 32);
	assert_int_equal(f64->float_bits, 64);
	uint8_t buf[16] = {0};
	assert_true(hs_dbc_encode(buf, f32, 1.5));
	assert_true(hs_dbc_encode(buf, f64, -2.0));
	const uint8_t want[16] = {0x00, 0x00, 0xC0, 0x3F, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x00, 0xC0};
	assert_memory_equal(buf, want, 16);
	assert_true(hs_dbc_decode(buf, f32) == 1.5 && hs_dbc_decode(buf, f64) == -2.0);
	/* Motorola, factor 2, offset 1: 4.0 is raw 1.5f, its MSB first */
	uint8_t mb[8] = {0};
	assert_true(hs_dbc_encode(mb, g32, 4.0));
	const uint8_t mwant[8] = {0x3F, 0xC0, 0x00, 0x00, 0, 0, 0, 0};
	assert_memory_equal(mb, mwant, 8);
	assert_true(hs_dbc_decode(mb, g32) == 4.0);
	assert_false(hs_dbc_encode(mb, g32, NAN)); /* NaN: 0 sent, and said */
	hs_dbc_free(&d);
}

/* Saturation past 53 bits, where 2^n - 1 is no double: a value out of a
 * signal's raw range gives its largest or smallest raw value, exactly
 * (integers by hand), and says it saturated. */
static void test_wide_signals_saturate_to_their_integer_bounds(void **state)
{
	(void)state;
	const char *text = HEAD "BO_ 1 W: 8 E\n"
				" SG_ U60 : 0|60@1+ (1,0) [0|0] \"\" H\n"
				"BO_ 2 S: 8 E\n"
				" SG_ S56 : 0|56@1- (1,0) [0|0] \"\" H\n"
				"BO_ 3 T: 8 E\n"
				" SG_ S64 : 0|64@1- (1,0) [0|0] \"\" H\n"
				"BO_ 4 V: 8 E\n"
				" SG_ U64 : 0|64@1+ (1,0) [0|0] \"\" H\n";
	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_string(text, "w.dbc", &d, &e))
		fail_msg("%s", e.msg);
	const hs_dbc_signal *u60 = &hs_dbc_message_by_name(&d, "W")->signal[0],
			    *s56 = &hs_dbc_message_by_name(&d, "S")->signal[0],
			    *s64 = &hs_dbc_message_by_name(&d, "T")->signal[0],
			    *u64 = &hs_dbc_message_by_name(&d, "V")->signal[0];
	uint8_t f[8] = {0};
	assert_false(hs_dbc_encode(f, u60, 1e30));
	assert_true(hs_dbc_get_raw(f, u60) == 0x0fffffffffffffffull); /* 2^60 - 1 */
	assert_false(hs_dbc_encode(f, u60, -1.0));
	assert_true(hs_dbc_get_raw(f, u60) == 0);
	assert_false(hs_dbc_encode(f, s56, 1e30));
	assert_true(hs_dbc_raw_to_int(s56, hs_dbc_get_raw(f, s56)) == (1ll << 55) - 1);
	assert_false(hs_dbc_encode(f, s56, -1e30));
	assert_true(hs_dbc_raw_to_int(s56, hs_dbc_get_raw(f, s56)) == -(1ll << 55));
	assert_true(hs_dbc_encode(f, s56, -36028797018963968.0)); /* -2^55: in range */
	assert_true(hs_dbc_raw_to_int(s56, hs_dbc_get_raw(f, s56)) == -(1ll << 55));
	assert_false(hs_dbc_encode(f, s64, 9223372036854775808.0)); /* 2^63 */
	assert_true(hs_dbc_raw_to_int(s64, hs_dbc_get_raw(f, s64)) == INT64_MAX);
	assert_true(hs_dbc_encode(f, s64, -9223372036854775808.0)); /* -2^63: in range */
	assert_true(hs_dbc_raw_to_int(s64, hs_dbc_get_raw(f, s64)) == INT64_MIN);
	assert_false(hs_dbc_encode(f, u64, 1.8446744073709552e19)); /* 2^64 */
	assert_true(hs_dbc_get_raw(f, u64) == UINT64_MAX);
	assert_true(hs_dbc_encode(f, u64, 1.8446744073709550e19)); /* the largest double below */
	assert_true(hs_dbc_get_raw(f, u64) == 18446744073709549568ull);
	hs_dbc_free(&d);
}

static void test_crc8_check_value_and_e2e(void **state)
{
	(void)state;
	/* CRC-8/SAE-J1850: check value 0x4B over "123456789" (the CRC catalogue) */
	const uint8_t check[] = "123456789";
	assert_int_equal(hs_crc8_j1850(0xFF, check, 9) ^ 0xFF, 0x4B);

	hs_dbc d;
	hs_err e;
	if (hs_dbc_load_file(HS_SOURCE_DIR "/examples/can/motor.dbc", &d, &e))
		fail_msg("%s", e.msg);
	const hs_dbc_message *m = hs_dbc_message_by_name(&d, "MotorCmd");
	hs_can_e2e e2e = {hs_dbc_signal_by_name(m, "CmdAlive"), hs_dbc_signal_by_name(m, "CmdCrc"),
			  0x100};
	hs_can_tx_state tx = {0};
	hs_can_rx_state rx = {0};
	uint8_t f[8] = {1, 2, 3, 4, 5, 6, 7, 8};
	for (int k = 0; k < 20; k++) { /* the counter wraps at 16 */
		hs_can_e2e_seal(&e2e, f, 8, &tx);
		assert_int_equal(hs_dbc_get_raw(f, e2e.alive), (uint64_t)(k % 16));
		assert_true(hs_can_e2e_check(&e2e, f, 8, &rx));
	}
	assert_false(hs_can_e2e_check(&e2e, f, 8, &rx)); /* the same frame again */
	assert_int_equal(rx.repeated, 1);
	f[0] ^= 0x40;
	assert_false(hs_can_e2e_check(&e2e, f, 8, &rx));
	assert_int_equal(rx.crc_errors, 1);
	f[0] ^= 0x40;
	hs_can_e2e_seal(&e2e, f, 8, &tx); /* one skipped: a gap of 2 */
	hs_can_e2e_seal(&e2e, f, 8, &tx);
	assert_true(hs_can_e2e_check(&e2e, f, 8, &rx));
	assert_int_equal(rx.lost, 1);
	hs_dbc_free(&d);
}

static void test_map_and_bus_load(void **state)
{
	(void)state;
	hs_can_map m;
	hs_err e;
	if (hs_can_map_load(HS_SOURCE_DIR "/examples/can/motor-map.ini",
			    HS_SOURCE_DIR "/examples/can/motor.dbc", &m, &e))
		fail_msg("%s", e.msg);
	assert_int_equal(m.n_axes, 1);
	assert_int_equal(m.n_tx, 2);
	assert_close(m.tx[0].period_s, 1e-3, 1e-15); /* from GenMsgCycleTime */
	assert_close(m.tx[1].period_s, 10e-3, 1e-15);
	assert_non_null(m.tx[0].e2e.crc);
	assert_null(m.tx[1].e2e.crc);
	/* worst-case bits of a classic 11-bit frame of 8 bytes: 47 + 64 + (34 + 64 - 1) / 4 */
	assert_int_equal(hs_can_frame_bits(false, 8), 135);
	assert_int_equal(hs_can_frame_bits(true, 8), 67 + 64 + (54 + 64 - 1) / 4);
	double fps;
	double pct = hs_can_bus_load_pct(&m, 1e-3, 500e3, &fps);
	assert_close(fps, 1000 + 1000 + 100, 1e-9);
	assert_close(pct, 100.0 * (135.0 * 2100) / 500e3, 1e-9);

	/* a reply into the counts frame: the count wraps, E2E sealed */
	hs_hil_reply r = {.status = 0x10};
	hs_hil_reply_add(&r, HS_ROLE_COUNTS, 0, -5);
	hs_chan *speed = hs_hil_reply_find(&r, HS_ROLE_SPEED_RAD_S, 0);
	assert_null(speed);
	hs_hil_reply_add(&r, HS_ROLE_SPEED_RAD_S, 0, 100.0);
	speed = hs_hil_reply_find(&r, HS_ROLE_SPEED_RAD_S, 0);
	hs_can_tx_state tx = {0};
	uint8_t f[8];
	hs_can_tx_fill(&m, 0, &r, &tx, f);
	const hs_dbc_signal *c0 = hs_dbc_signal_by_name(m.tx[0].msg, "Counts0");
	assert_int_equal(hs_dbc_raw_to_int(c0, hs_dbc_get_raw(f, c0)), -5);
	hs_can_rx_state rx = {0};
	assert_true(hs_can_e2e_check(&m.tx[0].e2e, f, 8, &rx));
	hs_can_tx_fill(&m, 1, &r, &tx, f);
	const hs_dbc_signal *sp = hs_dbc_signal_by_name(m.tx[1].msg, "Speed0");
	assert_close(hs_dbc_decode(f, sp), 955.0,
		     1e-9); /* 100 rad/s = 954.93 rpm: 955 in steps of 0.25 */
	assert_int_equal(tx.saturated, 0);
	/* 2000 rad/s is 19099 rpm: over Speed0's 8191.75, so it saturates and counts */
	speed->value = 2000.0;
	hs_can_tx_fill(&m, 1, &r, &tx, f);
	assert_close(hs_dbc_decode(f, sp), 8191.75, 1e-9);
	assert_int_equal(tx.saturated, 1);
	hs_can_map_free(&m);
}

static void map_refused(const char *text, const char *want)
{
	char path[] = "/tmp/hs-map-XXXXXX";
	int fd = mkstemp(path);
	FILE *f = fdopen(fd, "w");
	fputs(text, f);
	fclose(f);
	hs_can_map m;
	hs_err e;
	hs_status st = hs_can_map_load(path, HS_SOURCE_DIR "/examples/can/motor.dbc", &m, &e);
	remove(path);
	if (st == HS_OK)
		fail_msg("accepted: %s", text);
	if (!strstr(e.msg, want))
		fail_msg("message '%s' lacks '%s'", e.msg, want);
}

static void write_file(char *path, const char *text)
{
	int fd = mkstemp(path);
	FILE *f = fd >= 0 ? fdopen(fd, "w") : NULL;
	if (!f)
		fail_msg("cannot write %s", path);
	fputs(text, f);
	fclose(f);
}

/* A map of [command] Cmd's Duty and `frames` refused against dbc, the
 * message holding want and also (may be ""). */
static void map_with_dbc_refused(const char *dbc, const char *frames, const char *want,
				 const char *also)
{
	char path[] = "/tmp/hs-map-XXXXXX", text[512];
	snprintf(text, sizeof text, "[command]\nframe = Cmd\nduty_0 = Duty\n%s", frames);
	write_file(path, text);
	hs_can_map m;
	hs_err e;
	hs_status st = hs_can_map_load(path, dbc, &m, &e);
	remove(path);
	if (st == HS_OK)
		fail_msg("accepted: %s", frames);
	if (!strstr(e.msg, want) || !strstr(e.msg, also))
		fail_msg("message '%s' lacks '%s' or '%s'", e.msg, want, also);
}

/* Overlapping signals: the file loads with a warning naming both; a map
 * may read them (the command frame) but not send a frame that holds them. */
static void test_overlapping_signals_read_not_sent(void **state)
{
	(void)state;
	char dbc[] = "/tmp/hs-dbc-XXXXXX", ok[] = "/tmp/hs-map-XXXXXX";
	write_file(dbc, HEAD "BO_ 16 Cmd: 8 ECU\n"
			     " SG_ Duty : 0|16@1- (0.0001,0) [-1|1] \"\" HIL\n"
			     " SG_ DutyLow : 0|8@1+ (1,0) [0|0] \"\" HIL\n"
			     "BO_ 17 Telem: 8 HIL\n"
			     " SG_ A : 0|8@1+ (1,0) [0|0] \"\" ECU\n"
			     " SG_ B : 4|8@1+ (1,0) [0|0] \"\" ECU\n"
			     "BO_ 18 Counts: 8 HIL\n"
			     " SG_ C : 0|32@1- (1,0) [0|0] \"\" ECU\n"
			     "BO_ 19 Short: 2 HIL\n"
			     " SG_ Lost : 60|8@1+ (1,0) [0|0] \"\" ECU\n"
			     "BO_ 20 Paged: 8 HIL\n"
			     " SG_ Page M : 0|8@1+ (1,0) [0|0] \"\" ECU\n"
			     " SG_ P0 m0 : 8|8@1+ (1,0) [0|0] \"\" ECU\n");
	write_file(ok, "[command]\nframe = Cmd\nduty_0 = Duty\n"
		       "[frame Counts]\nperiod_ms = 1\nC = counts\n");
	hs_dbc d;
	hs_err e;
	assert_int_equal(hs_dbc_load_file(dbc, &d, &e), HS_OK);
	assert_int_equal(d.n_warnings, 3);
	assert_non_null(
	    strstr(d.warnings, ":20: SG_ Lost: 60|8@1 does not fit the 2-byte frame Short"));
	assert_false(hs_dbc_signal_by_name(hs_dbc_message_by_name(&d, "Short"), "Lost")->fits);
	assert_non_null(
	    strstr(d.warnings, ":13: SG_ DutyLow overlaps SG_ Duty (line 12) at bit 0"));
	assert_non_null(strstr(d.warnings, ":16: SG_ B overlaps SG_ A (line 15) at bit 4"));
	hs_dbc_free(&d);
	hs_can_map m;
	if (hs_can_map_load(ok, dbc, &m, &e) != HS_OK)
		fail_msg("%s", e.msg);
	hs_can_map_free(&m);
	map_with_dbc_refused(dbc, "[frame Telem]\nperiod_ms = 10\nA = zero\nB = zero\n",
			     ":4: [frame Telem]: Telem's signals A and B overlap at bit 4", "");
	/* a signal that does not fit its frame, and a multiplexed one, where
	 * the map uses them */
	map_with_dbc_refused(dbc, "[frame Short]\nperiod_ms = 10\nLost = zero\n",
			     ":4: Short's signal Lost", "does not fit the 2-byte");
	map_with_dbc_refused(dbc, "[frame Paged]\nperiod_ms = 10\nPage = zero\nP0 = zero\n",
			     ":4: Paged's signal P0", "is multiplexed (m0)");
	remove(dbc);
	remove(ok);
}

static void test_map_refusals(void **state)
{
	(void)state;
	map_refused("[command]\nframe = Nope\n", ":2: [command] frame = Nope: no such frame");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Nope\n",
		    ":3: [command] duty_0 = Nope: no signal Nope");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\nalive = CmdAlive\n",
		    "E2E needs both alive = and crc =");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\n[frame MotorCounts]\n"
		    "Counts0 = counts\n",
		    "signal Counts1 is not mapped");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\n[frame MotorTelemetry]\n"
		    "Speed0 = speed\nCurrent0 = zero\nVoltage0 = zero\nStatus = zero\n",
		    ":5: [frame MotorTelemetry] Speed0 = speed: unknown quantity");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\n[frame MotorTelemetry]\n"
		    "Speed0 = speed_rpm:3\nCurrent0 = zero\nVoltage0 = zero\nStatus = zero\n",
		    "axis must be 0..0");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\nfoo = 1\n"
		    "[frame MotorTelemetry]\nSpeed0 = zero\nCurrent0 = zero\nVoltage0 = zero\n"
		    "Status = zero\n",
		    ":4: [command] foo = 1: unknown key");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\n", "no [frame NAME]");
	map_refused("[command]\nframe = MotorCmd\nduty_0 = Duty0\n[bus]\nbrs = yes\n"
		    "[frame MotorTelemetry]\nSpeed0 = zero\nCurrent0 = zero\nVoltage0 = zero\n"
		    "Status = zero\n",
		    ":5: [bus] brs = yes: must be on or off");
}

/* CAN FD's bit-rate switch: on unless the map says off, and on every FD
 * frame hilsim and hilsim-ecu send (on the bus: tests/can/test_can.sh). */
static void test_map_bit_rate_switch(void **state)
{
	(void)state;
	const char *body = "[command]\nframe = MotorCmd\nduty_0 = Duty0\n%s"
			   "[frame MotorTelemetry]\nSpeed0 = zero\nCurrent0 = zero\n"
			   "Voltage0 = zero\nStatus = zero\n";
	for (int off = 0; off <= 1; off++) {
		char path[] = "/tmp/hs-map-XXXXXX";
		FILE *f = fdopen(mkstemp(path), "w");
		fprintf(f, body, off ? "[bus]\nbrs = off\n" : "");
		fclose(f);
		hs_can_map m;
		hs_err e;
		hs_status st =
		    hs_can_map_load(path, HS_SOURCE_DIR "/examples/can/motor.dbc", &m, &e);
		remove(path);
		if (st)
			fail_msg("%s", e.msg);
		assert_true(m.brs == !off);
		hs_can_frame fr;
		hs_can_tx_state tx = {0};
		double duty = 0.5;
		hs_can_ecu_command(&m, &duty, &tx, &fr);
		assert_true(fr.brs == !off);
		hs_can_map_free(&m);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_every_construct_of_the_subset),
	    cmocka_unit_test(test_every_refusal_names_file_line_and_construct),
	    cmocka_unit_test(test_real_world_constructs_load_and_warn),
	    cmocka_unit_test(test_float_signals),
	    cmocka_unit_test(test_wide_signals_saturate_to_their_integer_bounds),
	    cmocka_unit_test(test_crc8_check_value_and_e2e),
	    cmocka_unit_test(test_map_and_bus_load),
	    cmocka_unit_test(test_map_refusals),
	    cmocka_unit_test(test_overlapping_signals_read_not_sent),
	    cmocka_unit_test(test_map_bit_rate_switch),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
