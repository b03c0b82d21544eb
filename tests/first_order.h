/* The first-order closed form of the motor (L = 0): the oracle the
 * endpoint tests compare the cycle's replies with. For a step from rest
 * at voltage V, with no dry friction:
 *   w(t)     = w_ss (1 - exp(-t/tau)),
 *   theta(t) = w_ss (t - tau (1 - exp(-t/tau))),
 *   tau = J / (Kt Ke / R + b),  w_ss = (Kt V / R) / (Kt Ke / R + b).
 * test_solver.c checks the solvers against the same form on its own. */
#ifndef HS_TEST_FIRST_ORDER_H
#define HS_TEST_FIRST_ORDER_H

#include "hilsim/hil.h"
#include "hs_test.h"

/* A command of one channel: axis 0's duty. */
static inline hs_hil_cmd one_duty(uint32_t seq, double duty)
{
	hs_hil_cmd c = {.seq = seq};
	hs_hil_cmd_add(&c, HS_ROLE_DUTY, 0, duty);
	return c;
}

/* re30-48v with L = 0, b > 0 and no dry friction. */
static inline hs_motor_params first_order_motor(void)
{
	hs_motor_params p = test_preset("re30-48v");
	p.L_H = 0.0;
	p.b_Nm_s_per_rad = 2e-6;
	p.tau_coulomb_Nm = 0.0;
	p.tau_static_Nm = 0.0;
	return p;
}

/* A session's settings on that motor at step dt_s, for max_steps, no trace. */
static inline hs_hil_cfg first_order_cfg(double dt_s, uint64_t max_steps)
{
	hs_hil_cfg c;
	hs_hil_cfg_defaults(&c);
	c.motor = first_order_motor();
	c.dt_s = dt_s;
	c.max_steps = max_steps;
	c.trace_every = 0;
	return c;
}

static inline void first_order(const hs_motor_params *p, double V, double t, double *w, double *th)
{
	double den = p->Kt_Nm_per_A * p->Ke_V_s_per_rad / p->R_ohm + p->b_Nm_s_per_rad;
	double tau = p->J_kg_m2 / den;
	double w_ss = p->Kt_Nm_per_A * V / p->R_ohm / den;
	*w = w_ss * -expm1(-t / tau);
	*th = w_ss * (t + tau * expm1(-t / tau));
}

#endif
