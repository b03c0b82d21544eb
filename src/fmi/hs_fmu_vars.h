/* The variables of hilsim's motor FMU, one table for the modelDescription
 * writer (hs_fmu_export.c) and the FMU itself (fmu/): the value reference
 * of a variable is its index in the table, so both sides agree by
 * construction. The motor parameters are the rows of hs_motor_keys.
 *
 *   vr 0             time (independent)
 *   vr 1             solver (structural parameter: 0 zoh, 1 backward-euler, 2 euler)
 *   vr 2..14         the motor config keys, in hs_motor_keys order; Vbat_V is
 *                    an input (the supply), the others fixed parameters
 *   then per axis k  axisK.duty, axisK.load_torque (inputs),
 *                    axisK.fault.{locked_rotor, resistance_scale,
 *                    friction_scale, encoder_stuck, open_circuit} (inputs),
 *                    axisK.{counts, enc_a, enc_b, enc_index, speed, angle,
 *                    current, torque, voltage} (outputs)
 */
#ifndef HS_FMU_VARS_H
#define HS_FMU_VARS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef enum { HS_FV_FLOAT64, HS_FV_INT32, HS_FV_INT64, HS_FV_BOOLEAN } hs_fv_type;

typedef enum {
	HS_FV_INDEPENDENT,
	HS_FV_STRUCTURAL, /* FMI 3 structuralParameter; FMI 2 parameter */
	HS_FV_PARAMETER,
	HS_FV_INPUT,
	HS_FV_OUTPUT,
} hs_fv_causality;

typedef enum {
	HS_FV_TIME,
	HS_FV_SOLVER,
	HS_FV_KEY, /* a motor config key: .key */
	/* per axis, inputs */
	HS_FV_DUTY,
	HS_FV_LOAD,
	HS_FV_F_LOCKED,
	HS_FV_F_RSCALE,
	HS_FV_F_FSCALE,
	HS_FV_F_ENC_STUCK,
	HS_FV_F_OPEN,
	/* per axis, outputs */
	HS_FV_COUNTS,
	HS_FV_ENC_A,
	HS_FV_ENC_B,
	HS_FV_ENC_INDEX,
	HS_FV_SPEED,
	HS_FV_ANGLE,
	HS_FV_CURRENT,
	HS_FV_TORQUE,
	HS_FV_VOLTAGE,
	HS_FV_WINDING, /* the winding's temperature ([thermal] keys; else the ambient) */
} hs_fv_what;

#define HS_FV_FIRST_AXIS_WHAT HS_FV_DUTY
#define HS_FV_PER_AXIS        (HS_FV_WINDING - HS_FV_DUTY + 1)

typedef struct hs_fmu_var {
	char name[64];
	uint32_t vr;
	hs_fv_type type;
	hs_fv_causality causality;
	hs_fv_what what;
	unsigned axis; /* 0-based; per-axis variables only */
	size_t key;    /* HS_FV_KEY: index into hs_motor_keys */
	const char *unit;
	const char *description;
	bool feedthrough; /* an output that depends on the inputs directly */
} hs_fmu_var;

/* Number of variables of an FMU with n_axes axes. */
size_t hs_fmu_var_count(unsigned n_axes);

/* Variable vr (its index) of an FMU with n_axes axes; false past the end. */
bool hs_fmu_var_at(unsigned n_axes, uint32_t vr, hs_fmu_var *out);
/* The same without the name (left empty): no formatting, for the FMU's
 * get and set on the real-time path. */
bool hs_fmu_var_info(unsigned n_axes, uint32_t vr, hs_fmu_var *out);

/* The value reference of the per-axis variable `what` of axis a. */
uint32_t hs_fmu_var_vr(hs_fv_what what, unsigned axis);

#endif
