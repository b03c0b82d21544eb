/* Motor parameter defaults and validation. */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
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
	p->tau_static_Nm = 0.0;
	p->gear_ratio = 1.0;
	p->cpr = 0;
	p->counter_bits = 32;
	p->duty_mode = HS_DUTY_UNIPOLAR;
	p->T_ambient_C = 25.0;
	p->T_ref_C = 25.0;
	p->R_tempco_per_K = 0.0039; /* copper */
}

bool hs_motor_has_thermal(const hs_motor_params *p)
{
	return p->Rth_winding_housing_K_per_W > 0.0;
}

bool hs_motor_has_driver(const hs_motor_params *p)
{
	return p->drive != HS_DRIVE_IDEAL;
}

const char *const hs_drive_mode_names[] = {"ideal", "sign-magnitude", "locked-antiphase", NULL};
const char *const hs_zero_duty_names[] = {"brake", "coast", NULL};
const char *const hs_pwm_resolve_names[] = {"average", "switching", NULL};

const char *hs_drive_mode_name(hs_drive_mode m)
{
	return hs_drive_mode_names[(unsigned)m <= HS_DRIVE_LOCKED_ANTIPHASE ? m : 0];
}

const char *hs_zero_duty_name(hs_zero_duty z)
{
	return hs_zero_duty_names[(unsigned)z <= HS_ZERO_DUTY_COAST ? z : 0];
}

const char *hs_pwm_resolve_name(hs_pwm_resolve r)
{
	return hs_pwm_resolve_names[(unsigned)r <= HS_RESOLVE_SWITCHING ? r : 0];
}

/* The range every physical key must lie in: wide enough for any real
 * motor from a watch to a traction drive, narrow enough that the
 * discretisation stays finite (docs/plant.md, "Ranges"). */
typedef struct param_range {
	const char *key;
	double lo, hi;
	bool zero_ok; /* 0 is allowed besides [lo, hi] */
} param_range;

static const param_range ranges[] = {
    {"R_ohm", 1e-4, 1e4, false},
    {"L_H", 1e-9, 10.0, true},
    {"Kt_Nm_per_A", 1e-5, 100.0, false},
    {"Ke_V_s_per_rad", 1e-5, 100.0, false},
    {"Vbat_V", 0.1, 1000.0, false},
    {"J_kg_m2", 1e-10, 1e3, false},
    {"b_Nm_s_per_rad", 0.0, 1e3, false},
    {"tau_coulomb_Nm", 0.0, 1e4, false},
    {"gear_ratio", 1e-3, 1e5, false},
    {"tau_static_Nm", 0.0, 1e4, false},
    {"Rth_winding_housing_K_per_W", 1e-3, 1e3, true},
    {"Rth_housing_ambient_K_per_W", 1e-3, 1e3, true},
    {"tau_winding_s", 1e-3, 1e6, true},
    {"tau_motor_s", 1e-3, 1e6, true},
    {"T_ambient_C", -100.0, 300.0, false},
    {"T_ref_C", -100.0, 300.0, false},
    {"R_tempco_per_K", 0.0, 0.01, false},
    {"Kt_tempco_per_K", -0.01, 0.01, false},
    {"pwm_hz", 10.0, 1e7, true},
    {"dead_time_s", 1e-10, 1e-3, true},
    {"V_diode_V", 0.0, 10.0, false},
    {"current_limit_A", 1e-6, 1e5, true},
    {"sample_point", 0.0, 0.999999, false},
    {"stribeck_speed_rad_s", 1e-6, 1e6, true},
};

hs_status hs_motor_param_check(const char *key, double v, hs_err *err)
{
	for (size_t k = 0; k < sizeof ranges / sizeof ranges[0]; k++) {
		const param_range *r = &ranges[k];
		if (strcmp(r->key, key) != 0)
			continue;
		if (isfinite(v) && ((v >= r->lo && v <= r->hi) || (r->zero_ok && v == 0.0)))
			return HS_OK;
		return hs_fail(err, HS_ERR_INVALID,
			       "%s = %g: must be %swithin [%g, %g] (see docs/plant.md)", key, v,
			       r->zero_ok ? "0 or " : "", r->lo, r->hi);
	}
	return hs_fail(err, HS_ERR_INVALID, "%s: not a motor parameter", key);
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

hs_status hs_motor_params_check_ranges(const hs_motor_params *p, hs_err *err)
{
	hs_status st;
	if ((st = hs_motor_param_check("R_ohm", p->R_ohm, err)) ||
	    (st = hs_motor_param_check("L_H", p->L_H, err)) ||
	    (st = hs_motor_param_check("Kt_Nm_per_A", p->Kt_Nm_per_A, err)) ||
	    (st = hs_motor_param_check("Ke_V_s_per_rad", p->Ke_V_s_per_rad, err)) ||
	    (st = hs_motor_param_check("Vbat_V", p->Vbat_V, err)) ||
	    (st = hs_motor_param_check("J_kg_m2", p->J_kg_m2, err)) ||
	    (st = hs_motor_param_check("b_Nm_s_per_rad", p->b_Nm_s_per_rad, err)) ||
	    (st = hs_motor_param_check("tau_coulomb_Nm", p->tau_coulomb_Nm, err)) ||
	    (st = hs_motor_param_check("gear_ratio", p->gear_ratio, err)) ||
	    (st = hs_motor_param_check("tau_static_Nm", p->tau_static_Nm, err)) ||
	    (st = hs_motor_param_check("Rth_winding_housing_K_per_W",
				       p->Rth_winding_housing_K_per_W, err)) ||
	    (st = hs_motor_param_check("Rth_housing_ambient_K_per_W",
				       p->Rth_housing_ambient_K_per_W, err)) ||
	    (st = hs_motor_param_check("tau_winding_s", p->tau_winding_s, err)) ||
	    (st = hs_motor_param_check("tau_motor_s", p->tau_motor_s, err)) ||
	    (st = hs_motor_param_check("T_ambient_C", p->T_ambient_C, err)) ||
	    (st = hs_motor_param_check("T_ref_C", p->T_ref_C, err)) ||
	    (st = hs_motor_param_check("R_tempco_per_K", p->R_tempco_per_K, err)) ||
	    (st = hs_motor_param_check("Kt_tempco_per_K", p->Kt_tempco_per_K, err)) ||
	    (st = hs_motor_param_check("pwm_hz", p->pwm_hz, err)) ||
	    (st = hs_motor_param_check("dead_time_s", p->dead_time_s, err)) ||
	    (st = hs_motor_param_check("V_diode_V", p->V_diode_V, err)) ||
	    (st = hs_motor_param_check("current_limit_A", p->current_limit_A, err)) ||
	    (st = hs_motor_param_check("sample_point", p->sample_point, err)) ||
	    (st = hs_motor_param_check("stribeck_speed_rad_s", p->stribeck_speed_rad_s, err)))
		return st;
	return hs_motor_params_validate(p, err);
}

/* A key of an optional model, its value and the value that means "not
 * given". */
typedef struct opt_key {
	const char *key;
	double v, dflt;
} opt_key;

/* Refuses the first of n keys given (not at its default) while its model
 * is off (as off says), where it would be ignored; how says how to turn
 * the model on. */
static hs_status refuse_while_off(const opt_key *k, size_t n, const char *model, const char *off,
				  const char *how, hs_err *err)
{
	for (size_t i = 0; i < n; i++)
		if (k[i].v != k[i].dflt)
			return hs_fail(err, HS_ERR_INVALID,
				       "%s = %g: %s is off (%s), so it would be ignored; %s, or "
				       "leave it out",
				       k[i].key, k[i].v, model, off, how);
	return HS_OK;
}

/* The [driver] keys: consistent among themselves, and none given while the
 * power stage is off (it would be ignored). The step-dependent rule (a
 * whole number of PWM periods a step, for switching) is the plant's. */
static hs_status validate_driver(const hs_motor_params *p, hs_err *err)
{
	if ((unsigned)p->drive > HS_DRIVE_LOCKED_ANTIPHASE ||
	    (unsigned)p->zero_duty > HS_ZERO_DUTY_COAST ||
	    (unsigned)p->resolve > HS_RESOLVE_SWITCHING)
		return hs_fail(err, HS_ERR_INVALID,
			       "drive = %d, zero_duty = %d, resolve = %d: not a known mode",
			       (int)p->drive, (int)p->zero_duty, (int)p->resolve);
	const opt_key k[] = {{"pwm_hz", p->pwm_hz, 0.0},
			     {"dead_time_s", p->dead_time_s, 0.0},
			     {"V_diode_V", p->V_diode_V, 0.0},
			     {"current_limit_A", p->current_limit_A, 0.0},
			     {"sample_point", p->sample_point, 0.0},
			     {"zero_duty", (double)p->zero_duty, 0.0},
			     {"resolve", (double)p->resolve, 0.0}};
	hs_status st;
	for (size_t n = 0; n < sizeof k / sizeof k[0]; n++)
		if ((st = need_nonnegative(k[n].key, k[n].v, err)))
			return st;
	if (!hs_motor_has_driver(p))
		return refuse_while_off(k, sizeof k / sizeof k[0], "the power stage",
					"drive = ideal",
					"give drive = sign-magnitude or locked-antiphase", err);
	if (p->drive == HS_DRIVE_LOCKED_ANTIPHASE && p->duty_mode == HS_DUTY_BIPOLAR)
		return hs_fail(err, HS_ERR_INVALID,
			       "drive = locked-antiphase: its duty is 0..1 (0.5 is 0 V), so "
			       "duty_mode must be unipolar, not bipolar");
	if (p->drive == HS_DRIVE_LOCKED_ANTIPHASE && p->zero_duty == HS_ZERO_DUTY_COAST)
		return hs_fail(err, HS_ERR_INVALID,
			       "zero_duty = coast: a locked anti-phase bridge at duty 0 drives "
			       "full reverse; coasting at duty 0 is sign-magnitude's");
	if (!(p->pwm_hz > 0.0) && (p->dead_time_s > 0.0 || p->resolve == HS_RESOLVE_SWITCHING))
		return hs_fail(err, HS_ERR_INVALID, "pwm_hz = 0: %s needs the PWM frequency",
			       p->dead_time_s > 0.0 ? "dead_time_s > 0" : "resolve = switching");
	if (p->dead_time_s * p->pwm_hz > 0.25)
		return hs_fail(err, HS_ERR_INVALID,
			       "dead_time_s = %g: two dead times a period take %g %% of the PWM "
			       "period at pwm_hz = %g; at most 50 %%",
			       p->dead_time_s, 200.0 * p->dead_time_s * p->pwm_hz, p->pwm_hz);
	if (p->sample_point > 0.0 && p->resolve != HS_RESOLVE_SWITCHING)
		return hs_fail(err, HS_ERR_INVALID,
			       "sample_point = %g: the current is sampled within the PWM period "
			       "only with resolve = switching (averaged, there is no ripple)",
			       p->sample_point);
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
	    (st = need_positive("gear_ratio", p->gear_ratio, err)) ||
	    (st = need_nonnegative("tau_static_Nm", p->tau_static_Nm, err)))
		return st;
	if (p->tau_static_Nm > 0.0 &&
	    !(p->tau_coulomb_Nm > 0.0 && p->tau_static_Nm >= p->tau_coulomb_Nm))
		return hs_fail(
		    err, HS_ERR_INVALID,
		    "tau_static_Nm = %g: the breakaway friction must be at least the "
		    "kinetic tau_coulomb_Nm = %g, which must be > 0 (or 0: one friction)",
		    p->tau_static_Nm, p->tau_coulomb_Nm);
	if ((st = need_nonnegative("stribeck_speed_rad_s", p->stribeck_speed_rad_s, err)))
		return st;
	if (p->stribeck_speed_rad_s > 0.0 && !(p->tau_static_Nm > p->tau_coulomb_Nm))
		return hs_fail(err, HS_ERR_INVALID,
			       "stribeck_speed_rad_s = %g: a Stribeck curve falls from the static "
			       "friction to the kinetic one, so it needs tau_static_Nm (%g) above "
			       "tau_coulomb_Nm (%g)",
			       p->stribeck_speed_rad_s, p->tau_static_Nm, p->tau_coulomb_Nm);
	if ((st = need_nonnegative("Rth_winding_housing_K_per_W", p->Rth_winding_housing_K_per_W,
				   err)))
		return st;
	if (!hs_motor_has_thermal(p)) {
		/* a thermal key given while the model is off would be ignored */
		hs_motor_params d;
		hs_motor_params_defaults(&d);
		const opt_key k[] = {
		    {"Rth_housing_ambient_K_per_W", p->Rth_housing_ambient_K_per_W, 0.0},
		    {"tau_winding_s", p->tau_winding_s, 0.0},
		    {"tau_motor_s", p->tau_motor_s, 0.0},
		    {"T_ambient_C", p->T_ambient_C, d.T_ambient_C},
		    {"T_ref_C", p->T_ref_C, d.T_ref_C},
		    {"R_tempco_per_K", p->R_tempco_per_K, d.R_tempco_per_K},
		    {"Kt_tempco_per_K", p->Kt_tempco_per_K, d.Kt_tempco_per_K}};
		if ((st = refuse_while_off(
			 k, sizeof k / sizeof k[0], "the thermal model",
			 "Rth_winding_housing_K_per_W = 0",
			 "give Rth_winding_housing_K_per_W > 0 (and the rest of [thermal])", err)))
			return st;
	} else {
		hs_err e;
		if ((st = need_positive("Rth_housing_ambient_K_per_W",
					p->Rth_housing_ambient_K_per_W, &e)) ||
		    (st = need_positive("tau_winding_s", p->tau_winding_s, &e)) ||
		    (st = need_positive("tau_motor_s", p->tau_motor_s, &e)))
			return hs_fail(
			    err, st,
			    "%s (the thermal model, on with Rth_winding_housing_K_per_W "
			    "> 0, needs both thermal resistances and both time constants)",
			    e.msg);
		/* R and Kt must stay positive down to absolute zero's side of the range */
		if (!isfinite(p->T_ambient_C) || !isfinite(p->T_ref_C) ||
		    !isfinite(p->R_tempco_per_K) || !isfinite(p->Kt_tempco_per_K) ||
		    p->R_tempco_per_K < 0.0 ||
		    1.0 + p->R_tempco_per_K * (p->T_ambient_C - p->T_ref_C) <= 0.1 ||
		    1.0 + p->Kt_tempco_per_K * (p->T_ambient_C - p->T_ref_C) <= 0.1)
			return hs_fail(err, HS_ERR_INVALID,
				       "T_ambient_C = %g, T_ref_C = %g, R_tempco_per_K = %g, "
				       "Kt_tempco_per_K = %g: R and Kt at the ambient temperature "
				       "must stay above a tenth of their values at T_ref_C",
				       p->T_ambient_C, p->T_ref_C, p->R_tempco_per_K,
				       p->Kt_tempco_per_K);
	}
	if ((st = validate_driver(p, err)))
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

bool hs_motor_energy_note(const hs_motor_params *p, char *buf, size_t cap)
{
	double kt = p->Kt_Nm_per_A, ke = p->Ke_V_s_per_rad;
	double rel = (kt - ke) / ke;
	if (!(fabs(rel) > 1e-6))
		return false;
	snprintf(
	    buf, cap,
	    "Kt_Nm_per_A = %.9g and Ke_V_s_per_rad = %.9g differ by %+.3g %%: in SI units they "
	    "are one constant, so this motor %s %.3g %% of the electrical power it converts "
	    "(docs/plant.md)",
	    kt, ke, 100.0 * rel, rel > 0 ? "makes" : "loses", 100.0 * fabs(rel));
	return true;
}
