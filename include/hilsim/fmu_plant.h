/* An FMU as the plant behind the HIL cycle, bound by a map file.
 *
 *   [fmu]                          ; optional
 *   vbat_V = 48                    ; the supply: voltage column = duty*vbat_V when
 *                                  ; no voltage output is bound
 *   max_step_fraction = 0.5        ; warm-up doStep p99 must stay below this share
 *   warmup_steps = 200             ; of the period (hs_fmu_plant_warmup)
 *
 *   [axis1]                        ; one section per axis, axis1..axisN
 *   duty = axis1.duty              ; required: the FMU input the link's duty drives
 *   load = axis1.load_torque       ; optional: the input the load torque drives
 *   counts = axis1.counts          ; the reply's counts: an integer output, or
 *   angle = shaft.angle            ; an angle output (rad) through hilsim's encoder
 *                                  ; (both: counts from counts, angle for the trace)
 *   cpr = 2000                     ; required: counts per turn (INFO, index pulse)
 *   counter_bits = 32              ; optional: 16, 32 or 64
 *   duty_mode = unipolar           ; optional: the duty range, as a motor's
 *   speed = axis1.speed            ; optional outputs: telemetry and the trace
 *   current = axis1.current
 *   torque = axis1.torque
 *   voltage = axis1.voltage
 *
 *   [parameters]                   ; optional: FMU variables set before initialization
 *   J_kg_m2 = 3.5e-6
 *
 * Every name must be a variable of the FMU with the right causality (an
 * input for duty and load, an output for the rest, a parameter or
 * structural parameter in [parameters]); every error names the map file,
 * the line, the key and the value. The plant model then steps the FMU
 * once per period by the period (one doStep of dt). */
#ifndef HILSIM_FMU_PLANT_H
#define HILSIM_FMU_PLANT_H

#include <stddef.h>
#include <stdint.h>

#include "hilsim/fmu.h"
#include "hilsim/motor.h"
#include "hilsim/plant_model.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_fmu_plant hs_fmu_plant; /* opaque */

/* Opens fmu_path, reads map_path, sets [parameters] and then each
 * "name=value" of sets (n_sets of them; --set), and initializes the FMU
 * for steps of dt_s. Init time. */
HS_API hs_status hs_fmu_plant_new(const char *fmu_path, const char *map_path,
				  const char *const *sets, size_t n_sets, double dt_s,
				  hs_fmu_plant **out, hs_err *err);
/* As hs_fmu_plant_new, the FMU unpacked within lim (NULL: the defaults). */
HS_API hs_status hs_fmu_plant_new_opts(const char *fmu_path, const char *map_path,
				       const char *const *sets, size_t n_sets, double dt_s,
				       const hs_fmu_opts *lim, hs_fmu_plant **out, hs_err *err);
HS_API void hs_fmu_plant_free(hs_fmu_plant *p);
HS_API unsigned hs_fmu_plant_axes(const hs_fmu_plant *p);
/* A motor whose encoder and duty mode are the map's (cpr, counter_bits,
 * duty_mode) for INFO and the record header; its physics are the preset's
 * and unused. */
HS_API void hs_fmu_plant_info_motor(const hs_fmu_plant *p, hs_motor_params *out);
HS_API hs_fmu *hs_fmu_plant_fmu(hs_fmu_plant *p);

typedef struct hs_fmu_timing {
	uint64_t steps;
	double p50_us, p99_us, max_us;
	double limit_fraction; /* the map's max_step_fraction */
} hs_fmu_timing;

/* Times the map's warmup_steps doSteps of dt (duty 0), then puts the FMU
 * back to its start (Reset and initialization again). Init time. */
HS_API hs_status hs_fmu_plant_warmup(hs_fmu_plant *p, hs_fmu_timing *out, hs_err *err);

/* The plant model over p (borrowed: p must outlive the session; ops free
 * NULL). The first failing FMU call ends the session (failed), and
 * hs_fmu_plant_error says which call. */
HS_API hs_plant_model hs_fmu_plant_model(hs_fmu_plant *p);
HS_API const char *hs_fmu_plant_error(const hs_fmu_plant *p); /* NULL: none */

/* Adds FMUs to the core's plant-file kinds (hilsim/plant_file.h), so a
 * scenario's plant = FILE.fmu runs. Once, before the first run. */
HS_API hs_status hs_fmi_register(void);

#ifdef __cplusplus
}
#endif
#endif
