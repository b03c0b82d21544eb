/* libFuzzer target: the motor-config loader (the INI syntax gate, libinih,
 * the key table and the ranges) on arbitrary text. An accepted config must
 * be in range, and written out and read back it must give the same
 * parameters bit for bit.
 *   build: cmake -DHS_FUZZ=ON -DCMAKE_C_COMPILER=clang; run: fuzz_config tests/fuzz/corpus-config
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	if (size > 1 << 16)
		return 0;
	char *text = malloc(size + 1);
	if (!text)
		return 0;
	memcpy(text, data, size);
	text[size] = '\0'; /* the loader takes text; NUL bytes are the file reader's test */
	hs_motor_params p, q;
	hs_err err;
	if (hs_motor_load_string(text, "fuzz.ini", &p, &err) == HS_OK) {
		if (hs_motor_params_check_ranges(&p, &err) != HS_OK)
			abort(); /* accepted out of range */
		char *buf = NULL;
		size_t len = 0;
		FILE *f = open_memstream(&buf, &len);
		if (f && hs_motor_write(f, &p, NULL) == HS_OK && fclose(f) == 0) {
			if (hs_motor_load_string(buf, "again.ini", &q, &err) != HS_OK ||
			    memcmp(&p, &q, sizeof p) != 0)
				abort(); /* does not read back exactly */
		}
		free(buf);
	}
	free(text);
	return 0;
}
