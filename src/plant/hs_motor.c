/* Motor parameter defaults and validation. */
#include <math.h>
#include <string.h>

#include "hilsim/motor.h"

void hs_motor_params_defaults(hs_motor_params *p)
{
	memset(p, 0, sizeof *p);
	p->R_ohm = NAN;
	p->L_H = NAN;
	p->Kt_Nm_per_A = NAN;
	p->Ke_V_s_per_rad = NAN;
	p->Vbat_V = NAN;
	p->J_kg_m2 = NAN;
	p->b_Nm_s_per_rad = 0.0;
	p->tau_coulomb_Nm = 0.0;
	p->gear_ratio = 1.0;
	p->cpr = 0;
	p->counter_bits = 32;
	p->duty_mode = HS_DUTY_UNIPOLAR;
}

static hs_status need_positive(const char *name, double v, hs_err *err)
{
	if (!isfinite(v) || v <= 0.0)
		return hs_fail(err, HS_ERR_INVALID, "%s = %g: must be a finite number > 0", name,
			       v);
	return HS_OK;
}

static hs_status need_nonnegative(const char *name, double v, hs_err *err)
{
	if (!isfinite(v) || v < 0.0)
		return hs_fail(err, HS_ERR_INVALID, "%s = %g: must be a finite number >= 0", name,
			       v);
	return HS_OK;
}

hs_status hs_motor_params_validate(const hs_motor_params *p, hs_err *err)
{
	hs_status st;
	if ((st = need_positive("R_ohm", p->R_ohm, err)) ||
	    (st = need_nonnegative("L_H", p->L_H, err)) ||
	    (st = need_positive("Kt_Nm_per_A", p->Kt_Nm_per_A, err)) ||
	    (st = need_positive("Ke_V_s_per_rad", p->Ke_V_s_per_rad, err)) ||
	    (st = need_positive("Vbat_V", p->Vbat_V, err)) ||
	    (st = need_positive("J_kg_m2", p->J_kg_m2, err)) ||
	    (st = need_nonnegative("b_Nm_s_per_rad", p->b_Nm_s_per_rad, err)) ||
	    (st = need_nonnegative("tau_coulomb_Nm", p->tau_coulomb_Nm, err)) ||
	    (st = need_positive("gear_ratio", p->gear_ratio, err)))
		return st;
	if (p->cpr == 0 || p->cpr % 4 != 0)
		return hs_fail(
		    err, HS_ERR_INVALID,
		    "cpr = %u: must be a positive multiple of 4 (counts after x4 decoding)",
		    (unsigned)p->cpr);
	if (p->counter_bits != 16 && p->counter_bits != 32 && p->counter_bits != 64)
		return hs_fail(err, HS_ERR_INVALID, "counter_bits = %u: must be 16, 32 or 64",
			       p->counter_bits);
	if (p->duty_mode != HS_DUTY_UNIPOLAR && p->duty_mode != HS_DUTY_BIPOLAR)
		return hs_fail(err, HS_ERR_INVALID, "duty_mode = %d: must be unipolar or bipolar",
			       (int)p->duty_mode);
	return HS_OK;
}

const char *hs_duty_mode_name(hs_duty_mode m)
{
	return m == HS_DUTY_BIPOLAR ? "bipolar" : "unipolar";
}

hs_status hs_duty_mode_from_name(const char *name, hs_duty_mode *out)
{
	if (strcmp(name, "unipolar") == 0)
		*out = HS_DUTY_UNIPOLAR;
	else if (strcmp(name, "bipolar") == 0)
		*out = HS_DUTY_BIPOLAR;
	else
		return HS_ERR_INVALID;
	return HS_OK;
}

double hs_motor_stall_current_A(const hs_motor_params *p)
{
	return p->Vbat_V / p->R_ohm;
}

double hs_motor_mech_time_constant_s(const hs_motor_params *p)
{
	/* tau_m = J / (Kt*Ke/R + b): the L = 0 pole. */
	return p->J_kg_m2 / (p->Kt_Nm_per_A * p->Ke_V_s_per_rad / p->R_ohm + p->b_Nm_s_per_rad);
}
