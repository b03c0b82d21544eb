/* The core's table of plant-file kinds: empty until a part registers, a
 * kind found by its suffix, registered once, the table bounded; the FMI
 * part's hs_fmi_register() adds FMUs. */
#include <stdio.h>
#include <string.h>

#include "hilsim/fmu_plant.h"
#include "hilsim/plant_file.h"
#include "hs_test.h"

static const hs_plant_file_kind fake = {.suffix = ".fake", .what = "fake"};

static void test_no_kind_names_the_part_to_register(void **state)
{
	(void)state;
	hs_err e;
	assert_null(hs_plant_file_find("motor.fmu", &e));
	assert_non_null(
	    strstr(e.msg, "motor.fmu: no plant kind reads this file; known here: none"));
	assert_non_null(strstr(e.msg, "hs_fmi_register()"));
}

static void test_the_fmi_part_registers_fmus(void **state)
{
	(void)state;
	hs_err e;
	assert_int_equal(hs_fmi_register(), HS_OK);
	const hs_plant_file_kind *k = hs_plant_file_find("dir/motor.fmu", &e);
	assert_non_null(k);
	assert_string_equal(k->what, "FMU");
	assert_non_null(k->open);
	assert_non_null(k->model);
	/* what it opens is the FMI part's: a missing file is named */
	void *obj = NULL;
	assert_int_not_equal(
	    k->open("/nonexistent/motor.fmu", "/nonexistent/map.ini", 1e-3, true, &obj, &e), HS_OK);
	assert_null(obj);
	assert_non_null(strstr(e.msg, "/nonexistent/"));
}

static void test_a_kind_is_found_by_suffix_and_registered_once(void **state)
{
	(void)state;
	hs_err e;
	assert_int_equal(hs_plant_file_register(&fake), HS_OK);
	assert_int_equal(hs_plant_file_register(&fake), HS_OK);
	assert_ptr_equal(hs_plant_file_find("dir/x.fake", &e), &fake);
	assert_null(hs_plant_file_find("x.fake.txt", &e));
	assert_non_null(strstr(e.msg, "known here: .fmu (FMU), .fake (fake)"));
	/* with .fmu and .fake, 10 more fill the table of 12 (src/util/hs_registry.h);
	 * the next is refused */
	static hs_plant_file_kind more[11];
	static char suffix[11][8];
	for (int k = 0; k < 11; k++) {
		snprintf(suffix[k], sizeof suffix[k], ".k%d", k);
		more[k] = (hs_plant_file_kind){.suffix = suffix[k], .what = "k"};
		assert_int_equal(hs_plant_file_register(&more[k]), k < 10 ? HS_OK : HS_ERR_INVALID);
	}
	assert_ptr_equal(hs_plant_file_find("a.k9", &e), &more[9]);
	assert_null(hs_plant_file_find("a.k10", &e));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
	    cmocka_unit_test(test_no_kind_names_the_part_to_register),
	    cmocka_unit_test(test_the_fmi_part_registers_fmus),
	    cmocka_unit_test(test_a_kind_is_found_by_suffix_and_registered_once),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
