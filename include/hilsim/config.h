/* Motor configuration files (INI, parsed with libinih) and built-in presets.
 *
 *   [motor]                       [encoder]
 *   R_ohm = 2.45                  cpr = 2000
 *   L_H = 0.513e-3                counter_bits = 32   ; optional
 *   Kt_Nm_per_A = 0.0538
 *   Ke_V_s_per_rad = 0.05365
 *   Vbat_V = 48
 *   J_kg_m2 = 3.47e-6
 *   b_Nm_s_per_rad = 0            ; optional, default 0
 *   tau_coulomb_Nm = 4.23e-3      ; optional, default 0
 *   tau_static_Nm = 5e-3          ; optional: breakaway friction (0: tau_coulomb)
 *   gear_ratio = 1                ; optional, default 1
 *   duty_mode = unipolar          ; optional: unipolar | bipolar
 *
 * Unknown sections and keys, repeated keys, non-numbers, NaN and values out
 * of range are errors; every message names the file, the line, the key and
 * the value. Init time only.
 */
#ifndef HILSIM_CONFIG_H
#define HILSIM_CONFIG_H

#include <stddef.h>
#include <stdio.h>

#include "hilsim/motor.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Reads a motor config file. */
HS_API hs_status hs_motor_load_file(const char *path, hs_motor_params *out, hs_err *err);

/* Reads a motor config from text; name is used in messages. */
HS_API hs_status hs_motor_load_string(const char *text, const char *name, hs_motor_params *out,
				      hs_err *err);

/* Sets one key of p by its config name ("R_ohm", "cpr", ...) from text,
 * with the loader's rules and ranges: a scenario's or a campaign's
 * override. HS_ERR_* with err naming "motor.KEY". */
HS_API hs_status hs_motor_set_key(hs_motor_params *p, const char *key, const char *value,
				  hs_err *err);

/* A preset name (see hs_preset_name) or else a file path. */
HS_API hs_status hs_motor_load(const char *file_or_preset, hs_motor_params *out, hs_err *err);

/* Built-in presets: count, i-th name, and the INI text of a name (NULL if
 * unknown). The strings are static. */
HS_API size_t hs_preset_count(void);
HS_API const char *hs_preset_name(size_t i);
HS_API const char *hs_preset_text(const char *name);

/* Writes p as a config file that hs_motor_load_file() reads back exactly
 * (every double with round-trip precision). comment lines go first, each
 * prefixed with "; ". */
HS_API hs_status hs_motor_write(FILE *f, const hs_motor_params *p, const char *comment);

#ifdef __cplusplus
}
#endif
#endif
