/* Motor config files: every error names the file, the line, the key and
 * the value; a written config reads back exactly. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hs_test.h"

static const char *good = "[motor]\n"              /* 1 */
			  "R_ohm = 2.45\n"         /* 2 */
			  "L_H = 0.513e-3\n"       /* 3 */
			  "Kt_Nm_per_A = 0.0538\n" /* 4 */
			  "Ke_V_s_per_rad = 0.05365\n"
			  "Vbat_V = 48\n"
			  "J_kg_m2 = 3.47e-6\n" /* 7 */
			  "[encoder]\n"
			  "cpr = 2000\n";

/* Writes text to a temp file, loads it, returns the status; msg gets the
 * error and path the file name. */
static hs_status load_text(const char *text, char *msg, char *path)
{
	strcpy(path, "/tmp/hs_test_cfg_XXXXXX");
	int fd = mkstemp(path);
	assert_true(fd >= 0);
	assert_int_equal(write(fd, text, strlen(text)), (ssize_t)strlen(text));
	close(fd);
	hs_motor_params p;
	hs_err e = {{0}};
	hs_status st = hs_motor_load_file(path, &p, &e);
	strcpy(msg, e.msg);
	unlink(path);
	return st;
}

static char *replace_line(const char *text, int line, const char *with)
{
	static char out[2048];
	out[0] = '\0';
	int n = 1;
	for (const char *s = text; *s;) {
		const char *nl = strchr(s, '\n');
		size_t len = (size_t)(nl - s) + 1;
		if (n == line) {
			strcat(out, with);
			strcat(out, "\n");
		} else {
			strncat(out, s, len);
		}
		s += len;
		n++;
	}
	return out;
}

static void expect_error(int line, const char *with, const char *const parts[])
{
	char msg[512], path[64], where[96];
	hs_status st = load_text(replace_line(good, line, with), msg, path);
	assert_int_not_equal(st, HS_OK);
	snprintf(where, sizeof where, "%s:%d", path, line);
	if (!strstr(msg, where))
		fail_msg("'%s' does not name %s", msg, where);
	for (int k = 0; parts[k]; k++)
		if (!strstr(msg, parts[k]))
			fail_msg("'%s' does not say '%s'", msg, parts[k]);
}

static void test_good_file_loads_with_defaults_for_optional_keys(void **state)
{
	(void)state;
	char msg[512], path[64];
	assert_int_equal(load_text(good, msg, path), HS_OK);
}

static void test_bad_values_name_file_line_key_and_value(void **state)
{
	(void)state;
	expect_error(2, "R_ohm = abc",
		     (const char *[]){"R_ohm", "abc", "not a finite number", NULL});
	expect_error(2, "R_ohm = -1", (const char *[]){"R_ohm", "-1", "> 0", NULL});
	expect_error(2, "R_ohm = 0", (const char *[]){"R_ohm", "0", "> 0", NULL});
	expect_error(7, "J_kg_m2 = 0", (const char *[]){"J_kg_m2", "0", "> 0", NULL});
	expect_error(7, "J_kg_m2 = nan", (const char *[]){"J_kg_m2", "nan", NULL});
	expect_error(3, "L_H = -1e-3", (const char *[]){"L_H", "-1e-3", ">= 0", NULL});
	expect_error(3, "L_H = 1e999", (const char *[]){"L_H", "1e999", NULL});
	expect_error(9, "cpr = 1001", (const char *[]){"cpr", "1001", "multiple of 4", NULL});
	expect_error(9, "cpr = -4", (const char *[]){"cpr", "-4", NULL});
	expect_error(4, "Kt = 0.05", (const char *[]){"Kt", "unknown key", NULL});
	expect_error(4, "R_ohm = 3", (const char *[]){"R_ohm", "twice", "line 2", NULL});
	expect_error(4, "this is not ini", (const char *[]){"expected 'key = value'", NULL});
	expect_error(8, "[encodr]", (const char *[]){"encodr", "unknown section", NULL});
}

/* What libinih would read loosely is refused, naming the line. */
static void test_loose_syntax_is_refused_with_its_line(void **state)
{
	(void)state;
	/* a comment over libinih's 200-byte chunk: its tail would have set the friction */
	char longc[400];
	memset(longc, 'x', sizeof longc);
	longc[0] = ';';
	strcpy(longc + 200, "tau_coulomb_Nm = 0.02");
	expect_error(4, longc, (const char *[]){"221 characters long", "at most 199", NULL});
	char longv[300] = "R_ohm = 2.4";
	memset(longv + 11, '5', 220);
	longv[231] = '\0';
	expect_error(2, longv, (const char *[]){"231 characters long", NULL});
	expect_error(3, "L_H : 0.5e-3", (const char *[]){"'key : value' is not accepted", NULL});
	expect_error(8, "[encoder] cpr = 12",
		     (const char *[]){"text after the section header", NULL});
	expect_error(4, "  L_H = 0.513e-3", (const char *[]){"indented line", NULL});
	expect_error(8, "[extra]\n[encoder]", (const char *[]){"extra", "unknown section", NULL});
	expect_error(8, "[]", (const char *[]){"expected '[name]'", NULL});
}

/* Physical values outside a sane range pass the sign checks but break
 * the discretisation (or UBSan, for L = 4.9e-324): refused at load. */
static void test_extreme_values_are_refused_with_the_range(void **state)
{
	(void)state;
	expect_error(7, "J_kg_m2 = 1e-300",
		     (const char *[]){"J_kg_m2", "within [1e-10, 1000]", NULL});
	expect_error(6, "Vbat_V = 1e308", (const char *[]){"Vbat_V", "within [0.1, 1000]", NULL});
	expect_error(3, "L_H = 4.9e-324", (const char *[]){"L_H", "0 or within [1e-09, 10]", NULL});
	expect_error(2, "R_ohm = 1e9", (const char *[]){"R_ohm", "within [0.0001, 10000]", NULL});
	/* and 0 stays a valid inductance: the quasi-static model */
	char msg[512], path[64];
	assert_int_equal(load_text(replace_line(good, 3, "L_H = 0"), msg, path), HS_OK);
}

/* A NUL byte would hide everything after it; a folder is not a file. */
static void test_nul_bytes_and_folders_are_refused_by_name(void **state)
{
	(void)state;
	char path[64] = "/tmp/hs_test_nul_XXXXXX";
	int fd = mkstemp(path);
	const char text[] = "[motor]\nR_ohm = 2.45\n\0[encoder]\ncpr = 4\n";
	assert_int_equal(write(fd, text, sizeof text - 1), (ssize_t)(sizeof text - 1));
	close(fd);
	hs_motor_params p;
	hs_err e;
	assert_int_not_equal(hs_motor_load_file(path, &p, &e), HS_OK);
	char where[96];
	snprintf(where, sizeof where, "%s:3: a NUL byte", path);
	if (!strstr(e.msg, where))
		fail_msg("'%s' does not say '%s'", e.msg, where);
	unlink(path);
	assert_int_not_equal(hs_motor_load_file("/tmp", &p, &e), HS_OK);
	assert_non_null(strstr(e.msg, "/tmp: is a directory"));
}

static void test_missing_key_is_named_with_its_section_lines(void **state)
{
	(void)state;
	char msg[512], path[64], where[96];
	assert_int_not_equal(load_text(replace_line(good, 2, "; no R"), msg, path), HS_OK);
	snprintf(where, sizeof where, "%s:1: [motor]", path); /* the section header */
	assert_non_null(strstr(msg, where));
	assert_non_null(strstr(msg, "missing key R_ohm"));
	assert_int_not_equal(load_text("[motor]\nR_ohm = 1\n", msg, path), HS_OK);
	assert_non_null(strstr(msg, "missing key L_H"));
}

static void test_unknown_preset_lists_the_presets(void **state)
{
	(void)state;
	hs_motor_params p;
	hs_err e;
	assert_int_not_equal(hs_motor_load("re31-48v", &p, &e), HS_OK);
	assert_non_null(strstr(e.msg, "re30-48v"));
	assert_int_equal(hs_motor_load("re30-48v", &p, &e), HS_OK);
	assert_close(p.R_ohm, 2.45, 0.0);
}

static void test_written_config_reads_back_exactly(void **state)
{
	(void)state;
	hs_motor_params p = test_preset("re30-48v"), q;
	p.R_ohm = 2.4512345678901234; /* needs all 17 digits */
	p.b_Nm_s_per_rad = 1.0 / 3.0;
	p.duty_mode = HS_DUTY_BIPOLAR;
	p.counter_bits = 16;
	char path[] = "/tmp/hs_test_cfg_XXXXXX";
	int fd = mkstemp(path);
	FILE *f = fdopen(fd, "w");
	assert_int_equal(hs_motor_write(f, &p, "identified\nfrom a test"), HS_OK);
	fclose(f);
	hs_err e;
	assert_int_equal(hs_motor_load_file(path, &q, &e), HS_OK);
	unlink(path);
	assert_true(p.R_ohm == q.R_ohm && p.L_H == q.L_H && p.Kt_Nm_per_A == q.Kt_Nm_per_A);
	assert_true(p.Ke_V_s_per_rad == q.Ke_V_s_per_rad && p.Vbat_V == q.Vbat_V);
	assert_true(p.J_kg_m2 == q.J_kg_m2 && p.b_Nm_s_per_rad == q.b_Nm_s_per_rad);
	assert_true(p.tau_coulomb_Nm == q.tau_coulomb_Nm && p.gear_ratio == q.gear_ratio);
	assert_int_equal(p.cpr, q.cpr);
	assert_int_equal(p.counter_bits, q.counter_bits);
	assert_int_equal(p.duty_mode, q.duty_mode);
}

/* Numbers only in decimal, and -0 is 0: a hex float, white space or a
 * sign of zero would pass the range checks and not write back as given. */
static void test_hex_and_negative_zero_and_repeated_sections(void **state)
{
	(void)state;
	expect_error(2, "R_ohm = 0x1.4p+1",
		     (const char *[]){"R_ohm", "0x1.4p+1", "not a finite number", NULL});
	expect_error(6, "Vbat_V = 0x30", (const char *[]){"Vbat_V", "0x30", NULL});
	/* a repeated empty section, after the last key */
	char text[1024], msg[512], path[64];
	snprintf(text, sizeof text, "%s[driver]\n[driver]\n", good);
	assert_int_not_equal(load_text(text, msg, path), HS_OK);
	assert_non_null(strstr(msg, ":11: [driver]: section given twice (first on line 10)"));
	/* -0 loads as +0 (the quasi-static L), and writes back as 0 */
	hs_motor_params p;
	hs_err e;
	char file[] = "/tmp/hs_test_cfg_XXXXXX";
	int fd = mkstemp(file);
	const char *t = replace_line(good, 3, "L_H = -0");
	assert_int_equal(write(fd, t, strlen(t)), (ssize_t)strlen(t));
	close(fd);
	assert_int_equal(hs_motor_load_file(file, &p, &e), HS_OK);
	assert_false(signbit(p.L_H));
	FILE *f = fopen(file, "w");
	assert_int_equal(hs_motor_write(f, &p, NULL), HS_OK);
	fclose(f);
	char *back = NULL;
	f = fopen(file, "r");
	char line[256];
	while (fgets(line, sizeof line, f))
		if (!strncmp(line, "L_H", 3))
			back = strdup(line);
	fclose(f);
	unlink(file);
	assert_non_null(back);
	assert_null(strstr(back, "-0"));
	free(back);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_good_file_loads_with_defaults_for_optional_keys),
	    cmocka_unit_test(test_bad_values_name_file_line_key_and_value),
	    cmocka_unit_test(test_missing_key_is_named_with_its_section_lines),
	    cmocka_unit_test(test_loose_syntax_is_refused_with_its_line),
	    cmocka_unit_test(test_extreme_values_are_refused_with_the_range),
	    cmocka_unit_test(test_nul_bytes_and_folders_are_refused_by_name),
	    cmocka_unit_test(test_unknown_preset_lists_the_presets),
	    cmocka_unit_test(test_written_config_reads_back_exactly),
	    cmocka_unit_test(test_hex_and_negative_zero_and_repeated_sections),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
