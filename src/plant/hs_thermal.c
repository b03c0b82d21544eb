/* The two-node thermal model: exact steps of a linear network. */
#include "hs_thermal.h"

#include <math.h>
#include <string.h>

#include "hs_expm.h"

hs_status hs_thermal_init(hs_thermal *th, const hs_motor_params *mp, double dt_s, hs_err *err)
{
	memset(th, 0, sizeof *th);
	th->base = *mp;
	if (!hs_motor_has_thermal(mp))
		return HS_OK;
	const double Rwh = mp->Rth_winding_housing_K_per_W, Rha = mp->Rth_housing_ambient_K_per_W;
	const double Cw = mp->tau_winding_s / Rwh, Ch = mp->tau_motor_s / Rha;
	/* Van Loan: exp([A B; 0 0] dt) = [phi gam; 0 I], x = (Tw, Th), u = (P, Ta) */
	double m[16] = {0}, e[16];
	m[0 * 4 + 0] = -1.0 / (Rwh * Cw) * dt_s;
	m[0 * 4 + 1] = 1.0 / (Rwh * Cw) * dt_s;
	m[0 * 4 + 2] = 1.0 / Cw * dt_s;
	m[1 * 4 + 0] = 1.0 / (Rwh * Ch) * dt_s;
	m[1 * 4 + 1] = -(1.0 / Rwh + 1.0 / Rha) / Ch * dt_s;
	m[1 * 4 + 3] = 1.0 / (Rha * Ch) * dt_s;
	if (hs_expm(4, m, e))
		return hs_fail(err, HS_ERR_INVALID,
			       "the thermal model is not finite at dt = %g s (tau_winding_s = %g, "
			       "tau_motor_s = %g)",
			       dt_s, mp->tau_winding_s, mp->tau_motor_s);
	for (int r = 0; r < 2; r++) {
		th->phi[r][0] = e[r * 4 + 0];
		th->phi[r][1] = e[r * 4 + 1];
		th->gam_P[r] = e[r * 4 + 2];
		th->gam_a[r] = e[r * 4 + 3];
	}
	th->Ta_C = mp->T_ambient_C;
	th->Tref_C = mp->T_ref_C;
	th->aR = mp->R_tempco_per_K;
	th->aK = mp->Kt_tempco_per_K;
	th->on = true;
	hs_thermal_reset(th);
	return HS_OK;
}

void hs_thermal_reset(hs_thermal *th)
{
	th->Tw_C = th->Th_C = th->Ta_C;
	th->R_used = th->K_used = 0.0; /* the coefficients are redone at the next step */
	th->i_start_A = 0.0;
}

void hs_thermal_step(hs_thermal *th, double P_W)
{
	const double w = th->Tw_C, h = th->Th_C;
	th->Tw_C =
	    th->phi[0][0] * w + th->phi[0][1] * h + th->gam_P[0] * P_W + th->gam_a[0] * th->Ta_C;
	th->Th_C =
	    th->phi[1][0] * w + th->phi[1][1] * h + th->gam_P[1] * P_W + th->gam_a[1] * th->Ta_C;
}

double hs_thermal_R_ohm(const hs_thermal *th)
{
	/* validation keeps the factor above 0.1 at the ambient; the winding is never colder */
	return th->base.R_ohm * fmax(0.1, 1.0 + th->aR * (th->Tw_C - th->Tref_C));
}

double hs_thermal_K_factor(const hs_thermal *th)
{
	return fmax(0.1, 1.0 + th->aK * (th->Th_C - th->Tref_C));
}
