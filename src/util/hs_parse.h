/* Number parsing and file reading shared by every reader (INI, CSV,
 * profiles, records). Init time, any thread. */
#ifndef HS_PARSE_H
#define HS_PARSE_H

#include "hilsim/status.h"
#include <stdbool.h>
#include <stdint.h>

/* Strict number parsing for values: the whole string must be a finite
 * number. */
hs_status hs_parse_double(const char *s, double *out);
hs_status hs_parse_uint(const char *s, unsigned long max, unsigned long *out);
/* A whole number 0..max in decimal digits alone: no sign, no white space,
 * no overflow (each is refused, not clamped). */
hs_status hs_parse_u64(const char *s, uint64_t max, uint64_t *out);

/* Reads a whole text file into a new NUL-terminated buffer (caller frees).
 * A directory ("is a directory") and a file with a NUL byte (naming its
 * line) are refused. */
hs_status hs_read_file(const char *path, char **out, hs_err *err);

/* mkdir -p: path and every missing folder on the way, with mode. false
 * with errno set (ENAMETOOLONG past PATH_MAX). */
bool hs_mkdir_p(const char *path, unsigned mode);
/* The folder of the running program (to find hilsim-ecu, the firmware,
 * the motor FMU beside it); false if /proc cannot say. */
bool hs_exe_dir(char *dir, size_t len);
/* Whether s ends in suffix (a file's extension, say). */
bool hs_ends_with(const char *s, const char *suffix);

#endif
