/* The two-node thermal model of one axis (internal to the plant).
 *
 *   Cw dTw/dt = P - (Tw - Th)/Rwh                 winding
 *   Ch dTh/dt = (Tw - Th)/Rwh - (Th - Ta)/Rha     housing
 *
 * with Cw = tau_winding/Rwh and Ch = tau_motor/Rha (the datasheet's time
 * constants are capacity times resistance), P the Joule losses. Over one
 * step P is held at its mean: the step's mean square current (exact for a
 * current linear over the step) times the resistance in force. The
 * linear network is stepped exactly for that held input (its matrix
 * exponential, computed once at configure). */
#ifndef HS_THERMAL_H
#define HS_THERMAL_H

#include <stdbool.h>

#include "hilsim/motor.h"
#include "hilsim/status.h"

typedef struct hs_thermal {
	bool on;
	double phi[2][2]; /* T[n+1] = phi T[n] + gam_P P + gam_a Ta */
	double gam_P[2], gam_a[2];
	double Tw_C, Th_C; /* winding, housing */
	double Ta_C, Tref_C, aR, aK;
	double R_used, K_used; /* the R and Kt the axis's coefficients hold (0: none yet) */
	double i_start_A;      /* the current as this step began (for its mean square) */
	hs_motor_params base;  /* the axis's parameters at T_ref (faults' scaling included) */
} hs_thermal;

/* From mp's thermal keys for step dt_s: th->on = false when mp has none.
 * Both nodes at the ambient. A fixed amount of arithmetic (hs_expm), no
 * allocation: the plant also calls it when a fault changes the network
 * (cooling_loss), keeping the temperatures. */
hs_status hs_thermal_init(hs_thermal *th, const hs_motor_params *mp, double dt_s, hs_err *err);

/* Both nodes back to the ambient. RT-safe. */
void hs_thermal_reset(hs_thermal *th);

/* One step with losses P_W held over it. RT-safe. */
void hs_thermal_step(hs_thermal *th, double P_W);

/* R, and the factor on Kt and Ke, at the present temperatures. RT-safe. */
double hs_thermal_R_ohm(const hs_thermal *th);
double hs_thermal_K_factor(const hs_thermal *th);

#endif
