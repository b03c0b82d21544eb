/* The motor FMU's variable table (see hs_fmu_vars.h). */
#include "hs_fmu_vars.h"

#include <stdio.h>
#include <string.h>

#include "../config/hs_motor_keys.h"

typedef struct axis_row {
	const char *name;
	hs_fv_type type;
	hs_fv_causality causality;
	const char *unit;
	const char *description;
	bool feedthrough;
} axis_row;

/* in hs_fv_what order from HS_FV_DUTY */
static const axis_row axis_rows[HS_FV_PER_AXIS] = {
    {"duty", HS_FV_FLOAT64, HS_FV_INPUT, NULL, "PWM duty (unipolar 0..1, bipolar -1..1)", false},
    {"load_torque", HS_FV_FLOAT64, HS_FV_INPUT, "N.m", "load torque at the output shaft", false},
    {"fault.locked_rotor", HS_FV_BOOLEAN, HS_FV_INPUT, NULL, "fault: rotor held still", false},
    {"fault.resistance_scale", HS_FV_FLOAT64, HS_FV_INPUT, NULL,
     "fault: winding resistance times this (1: none)", false},
    {"fault.friction_scale", HS_FV_FLOAT64, HS_FV_INPUT, NULL,
     "fault: viscous and Coulomb friction times this (1: none)", false},
    {"fault.encoder_stuck", HS_FV_BOOLEAN, HS_FV_INPUT, NULL,
     "fault: the counts hold their value from when it went on", false},
    {"fault.open_circuit", HS_FV_BOOLEAN, HS_FV_INPUT, NULL,
     "fault: open winding (resistance times 1e6)", false},
    {"counts", HS_FV_INT64, HS_FV_OUTPUT, NULL,
     "encoder counter, wrapped to counter_bits (FMI 2: to 32 bits)", false},
    {"enc_a", HS_FV_BOOLEAN, HS_FV_OUTPUT, NULL, "quadrature channel A", false},
    {"enc_b", HS_FV_BOOLEAN, HS_FV_OUTPUT, NULL, "quadrature channel B", false},
    {"enc_index", HS_FV_BOOLEAN, HS_FV_OUTPUT, NULL, "index pulse", false},
    {"speed", HS_FV_FLOAT64, HS_FV_OUTPUT, "rad/s", "motor shaft speed", false},
    {"angle", HS_FV_FLOAT64, HS_FV_OUTPUT, "rad", "motor shaft angle", false},
    /* with L = 0 the current is algebraic in the voltage; with L > 0 it
     * does not depend on the inputs, but the dependency is declared for
     * any L an importer may set */
    {"current", HS_FV_FLOAT64, HS_FV_OUTPUT, "A", "winding current under the applied voltage",
     true},
    {"torque", HS_FV_FLOAT64, HS_FV_OUTPUT, "N.m", "motor torque Kt*current", true},
    {"voltage", HS_FV_FLOAT64, HS_FV_OUTPUT, "V", "applied average voltage, duty*Vbat_V", true},
    {"winding_temperature", HS_FV_FLOAT64, HS_FV_OUTPUT, "degC",
     "winding temperature (the thermal model, Rth_winding_housing_K_per_W > 0; without it "
     "the constant T_ambient_C)",
     false},
};

#define FIRST_AXIS_VR (2u + (uint32_t)hs_motor_n_keys)

static bool fill(unsigned n_axes, uint32_t vr, hs_fmu_var *v, bool named);

size_t hs_fmu_var_count(unsigned n_axes)
{
	return FIRST_AXIS_VR + (size_t)n_axes * HS_FV_PER_AXIS;
}

uint32_t hs_fmu_var_vr(hs_fv_what what, unsigned axis)
{
	return FIRST_AXIS_VR + axis * HS_FV_PER_AXIS + (uint32_t)(what - HS_FV_DUTY);
}

bool hs_fmu_var_at(unsigned n_axes, uint32_t vr, hs_fmu_var *v)
{
	return fill(n_axes, vr, v, true);
}

bool hs_fmu_var_info(unsigned n_axes, uint32_t vr, hs_fmu_var *v)
{
	return fill(n_axes, vr, v, false);
}

static bool fill(unsigned n_axes, uint32_t vr, hs_fmu_var *v, bool named)
{
	if (vr >= hs_fmu_var_count(n_axes))
		return false;
	v->name[0] = '\0';
	v->axis = 0;
	v->key = 0;
	v->unit = v->description = NULL;
	v->feedthrough = false;
	v->vr = vr;
	if (vr == 0) {
		if (named)
			snprintf(v->name, sizeof v->name, "time");
		v->type = HS_FV_FLOAT64;
		v->causality = HS_FV_INDEPENDENT;
		v->what = HS_FV_TIME;
		v->unit = "s";
		v->description = "simulation time";
	} else if (vr == 1) {
		if (named)
			snprintf(v->name, sizeof v->name, "solver");
		v->type = HS_FV_INT32;
		v->causality = HS_FV_STRUCTURAL;
		v->what = HS_FV_SOLVER;
		v->description = "0 zoh (exact), 1 backward-euler, 2 euler";
	} else if (vr < FIRST_AXIS_VR) {
		const hs_motor_key *k = &hs_motor_keys[vr - 2];
		if (named)
			snprintf(v->name, sizeof v->name, "%s", k->key);
		v->type = k->kind == HS_KEY_DOUBLE ? HS_FV_FLOAT64 : HS_FV_INT32;
		v->causality = strcmp(k->key, "Vbat_V") == 0 ? HS_FV_INPUT : HS_FV_PARAMETER;
		v->what = HS_FV_KEY;
		v->key = vr - 2;
		v->unit = k->unit;
		v->description = k->what;
	} else {
		uint32_t r = vr - FIRST_AXIS_VR;
		const axis_row *a = &axis_rows[r % HS_FV_PER_AXIS];
		v->axis = r / HS_FV_PER_AXIS;
		v->what = (hs_fv_what)(HS_FV_DUTY + r % HS_FV_PER_AXIS);
		if (named)
			snprintf(v->name, sizeof v->name, "axis%u.%s", v->axis + 1, a->name);
		v->type = a->type;
		v->causality = a->causality;
		v->unit = a->unit;
		v->description = a->description;
		v->feedthrough = a->feedthrough;
	}
	return true;
}
