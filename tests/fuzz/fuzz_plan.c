/* libFuzzer target: the campaign plan reader on arbitrary text. An
 * accepted plan expands to at most HS_PLAN_MAX_RUNS runs, and each run's
 * line (the first, the last and a few between) reads back as the same run:
 * the line is all that resumes and reproduces it.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_plan tests/fuzz/corpus-plan
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fuzz_file.h"
#include "hilsim/campaign.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void same_run(const hs_run_line *a, const hs_run_line *b)
{
	if (a->id != b->id || a->seed != b->seed || strcmp(a->scenario, b->scenario) ||
	    a->n_sets != b->n_sets)
		abort(); /* the line does not read back as its run */
	for (int k = 0; k < a->n_sets; k++)
		if (strcmp(a->set[k], b->set[k]))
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
	static hs_plan p; /* 600 kB: not on the stack */
	hs_err err;
	if (hs_plan_load(path, &p, &err) == HS_OK) {
		uint64_t n = hs_plan_count(&p);
		if (n < 1 || n > HS_PLAN_MAX_RUNS)
			abort(); /* accepted, but expands to no run or past the bound */
		uint64_t ids[] = {1, 2, n / 2 + 1, n - 1, n};
		for (size_t k = 0; k < sizeof ids / sizeof *ids; k++) {
			if (ids[k] < 1 || ids[k] > n)
				continue;
			hs_run_line r, back;
			char line[4096];
			hs_plan_run(&p, ids[k], &r);
			if (hs_run_line_format(&r, line, sizeof line)) {
				if (hs_run_line_parse(line, &back, &err) != HS_OK)
					abort(); /* a line of ours is refused */
				same_run(&r, &back);
			}
		}
	}
	close(fd);
	return 0;
}
