/* libFuzzer target: the record reader on arbitrary files, and the replay
 * of what it accepts (short ones: a record may rightly ask for 1e10
 * steps), live controls included (version 3: hs_live_replay). An accepted
 * record must be self-consistent: its commands carry the session's axes,
 * in cycle order; its controls come in step order.
 *   run: fuzz_record tests/fuzz/corpus-record */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "fuzz_file.h"
#include "hilsim/live.h"
#include "hilsim/record.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size > 1 << 18)
		return 0;
	char path[64];
	int fd = fuzz_file(data, size, path, sizeof path);
	if (fd < 0)
		return 0;
	hs_record r;
	hs_err err;
	if (hs_record_read(path, &r, &err) == HS_OK) {
		for (size_t k = 0; k < r.n_cmds; k++) {
			double duty[HS_PROTO_MAX_AXES];
			if (hs_hil_cmd_duties(&r.cmds[k].cmd, duty) != r.cfg.n_axes ||
			    r.cmds[k].cmd.n != r.cfg.n_axes)
				abort();
			if (k > 0 && r.cmds[k].cycle < r.cmds[k - 1].cycle)
				abort();
		}
		for (size_t k = 1; k < r.n_ctls; k++)
			if (r.ctls[k].step < r.ctls[k - 1].step)
				abort();
		if (r.n_ctls && !r.live)
			abort();
		if (r.steps <= 20000)
			hs_live_replay(&r, NULL, NULL, &err);
		hs_record_free(&r);
	}
	close(fd);
	return 0;
}
