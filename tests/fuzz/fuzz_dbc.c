/* libFuzzer target: the DBC reader on arbitrary text. An accepted file's
 * signals that it says fit must lie within their frames (packing every signal of every
 * frame into a buffer of the frame's length must stay inside it, which
 * ASan checks) and decode back what was packed.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_dbc tests/fuzz/corpus-dbc
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/dbc.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size > 1 << 16)
		return 0;
	char *text = malloc(size + 1);
	if (!text)
		return 0;
	memcpy(text, data, size);
	text[size] = '\0';
	hs_dbc d;
	hs_err err;
	if (hs_dbc_load_string(text, "fuzz.dbc", &d, &err) == HS_OK) {
		for (size_t m = 0; m < d.n_msgs; m++) {
			const hs_dbc_message *msg = &d.msg[m];
			uint8_t *buf = calloc(1, msg->dlc ? msg->dlc : 1); /* exactly its length */
			for (size_t s = 0; buf && s < msg->n_signals; s++) {
				const hs_dbc_signal *sg = &msg->signal[s];
				if (!sg->fits)
					continue; /* read with a warning; no map may use it */
				uint64_t v = 0x5A5A5A5A5A5A5A5Aull;
				if (sg->length < 64)
					v &= (1ull << sg->length) - 1;
				hs_dbc_set_raw(buf, sg, v);
				if (hs_dbc_get_raw(buf, sg) != v)
					abort(); /* packed and read back differ */
			}
			free(buf);
		}
		hs_dbc_free(&d);
	}
	free(text);
	return 0;
}
