/* libFuzzer target: the scenario loader on arbitrary files. Whatever it
 * accepts must hold together: counts within their arrays, every fault,
 * event and assertion on an existing axis and inside the run, every
 * safe_state assertion naming an existing fault.
 *   run: fuzz_scenario tests/fuzz/corpus-scenario */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "fuzz_file.h"
#include "hilsim/scenario.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void must(int cond)
{
	if (!cond)
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size > 1 << 16)
		return 0;
	char path[64];
	int fd = fuzz_file(data, size, path, sizeof path);
	if (fd < 0)
		return 0;
	hs_scenario s;
	hs_err err;
	if (hs_scenario_load(path, &s, &err) == HS_OK) {
		must(s.axes >= 1 && s.axes <= HS_PROTO_MAX_AXES);
		must(s.n_faults >= 0 && s.n_faults <= HS_SCN_MAX);
		must(s.n_events >= 0 && s.n_events <= HS_SCN_MAX);
		must(s.n_asserts >= 0 && s.n_asserts <= HS_SCN_MAX);
		must(s.duration_s > 0 && s.period_s > 0);
		for (int k = 0; k < s.n_faults; k++)
			must(s.fault[k].axis < s.axes && s.fault[k].at_s < s.duration_s);
		for (int k = 0; k < s.n_events; k++)
			must(s.event[k].axis < s.axes && s.event[k].at_s <= s.duration_s);
		for (int k = 0; k < s.n_asserts; k++) {
			must(s.assertion[k].axis < s.axes);
			if (s.assertion[k].kind == HS_A_SAFE_STATE)
				must(s.assertion[k].fault >= 0 &&
				     s.assertion[k].fault < s.n_faults);
		}
		hs_scenario_free(&s);
	}
	close(fd);
	return 0;
}
