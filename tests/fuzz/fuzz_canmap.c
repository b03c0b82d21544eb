/* libFuzzer target: the CAN map reader against a DBC, both from the input
 * (the DBC's text, a NUL byte, the map's text). An accepted map fills each
 * of its frames within the frame's own length (ASan checks the buffer is
 * exactly that long), seals each E2E frame so that its own check passes,
 * and encodes the command frame within its length too.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_canmap tests/fuzz/corpus-canmap
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fuzz_file.h"
#include "hilsim/canlink.h"
#include "hilsim/canmap.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size > 1 << 16)
		return 0;
	const uint8_t *nul = memchr(data, 0, size);
	if (!nul)
		return 0;
	size_t dbc_len = (size_t)(nul - data);
	char dbc_path[64], map_path[64];
	int dfd = fuzz_file(data, dbc_len, dbc_path, sizeof dbc_path);
	int mfd = fuzz_file(nul + 1, size - dbc_len - 1, map_path, sizeof map_path);
	static hs_can_map m;
	hs_err err;
	if (dfd >= 0 && mfd >= 0 && hs_can_map_load(map_path, dbc_path, &m, &err) == HS_OK) {
		static hs_hil_reply r;
		r = (hs_hil_reply){.status = 0x5A};
		for (unsigned a = 0; a < m.n_axes; a++) {
			hs_hil_reply_add(&r, HS_ROLE_COUNTS, a, -123456789.0 + a);
			hs_hil_reply_add(&r, HS_ROLE_SPEED_RAD_S, a, 1e4);
			hs_hil_reply_add(&r, HS_ROLE_CURRENT_A, a, -3.5);
		}
		for (int k = 0; k < m.n_tx; k++) {
			unsigned dlc = m.tx[k].msg->dlc;
			uint8_t *f = calloc(1, dlc ? dlc : 1);
			hs_can_tx_state tx = {0};
			hs_can_rx_state rx = {0};
			if (!f)
				break;
			hs_can_tx_fill(&m, k, &r, &tx, f);
			if (m.tx[k].e2e.crc && !hs_can_e2e_check(&m.tx[k].e2e, f, dlc, &rx))
				abort(); /* a frame we sealed fails our own check */
			free(f);
		}
		double duty[HS_PROTO_MAX_AXES] = {0.5, -0.25, 1.0, 2.0};
		hs_can_frame cmd;
		hs_can_tx_state tx = {0};
		hs_can_ecu_command(&m, duty, &tx, &cmd);
		if (cmd.len != m.cmd->dlc)
			abort();
		hs_can_map_free(&m);
	}
	if (dfd >= 0)
		close(dfd);
	if (mfd >= 0)
		close(mfd);
	return 0;
}
