/* For bindings that mirror hilsim's public structs (the Python package's
 * ctypes layer): the sizes and the field offsets the library was built
 * with, so a mirror that drifted from the headers is caught at load time,
 * not read wrong. */
#ifndef HILSIM_ABI_H
#define HILSIM_ABI_H

#include <stddef.h>

#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* sizeof the public struct named ("hs_motor_params", "hs_trace_row",
 * "hs_scenario", "hs_dbc", ...), 0 if unknown. Any thread. */
HS_API size_t hs_struct_size(const char *name);
/* The offset of field in the struct named, and its size into *size (may
 * be NULL); (size_t)-1 (size 0) if either is unknown. The fields known are
 * those the Python package mirrors (python/hilsim/_mirrors.py, from which
 * the build generates the table). Any thread. */
HS_API size_t hs_struct_field(const char *strct, const char *field, size_t *size);

#ifdef __cplusplus
}
#endif
#endif
