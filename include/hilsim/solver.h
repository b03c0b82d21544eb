/* Discretisation of the motor model for one fixed step dt.
 *
 * Every solver reduces to the same linear update, so a step costs the same
 * few multiply-adds whatever the solver:
 *
 *   x[n+1] = Ad x[n] + Bd u[n],   x = (i_A, omega_rad_s, dtheta_rev),
 *                                 u = (V, tau_ext_Nm)
 *
 * where tau_ext is every torque that is not the motor's own (load plus
 * Coulomb friction, at the motor shaft) and dtheta is the angle advanced in
 * this step, in revolutions. With L = 0 the current row is unused and the
 * current is the algebraic output i = (V - Ke*omega)/R.
 *
 *  zoh            exact for inputs held over the step (matrix exponential):
 *                 stable and exact at the sample instants for any dt
 *  backward-euler x[n+1] = x[n] + dt*(A x[n+1] + B u[n]): stable for any dt
 *  euler          x[n+1] = x[n] + dt*(A x[n] + B u[n]): unstable for large dt
 */
#ifndef HILSIM_SOLVER_H
#define HILSIM_SOLVER_H

#include <stdbool.h>

#include "hilsim/motor.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum hs_solver {
	HS_SOLVER_ZOH = 0,
	HS_SOLVER_BACKWARD_EULER = 1,
	HS_SOLVER_EULER = 2,
} hs_solver;

/* Precomputed step coefficients of one axis. Plain data; any thread. */
typedef struct hs_discrete {
	double dt_s;
	double a[3][2]; /* rows i, omega, dtheta_rev; columns i, omega */
	double b[3][2]; /* rows as a; columns V, tau_ext_Nm */
	double stuck_a; /* rotor held still: i[n+1] = stuck_a*i + stuck_b*V */
	double stuck_b;
	double i_state; /* current output: i = i_state*i + i_V*V + i_omega*omega */
	double i_V;
	double i_omega;
	hs_solver solver; /* what made it: zoh steps split exactly at friction events */
} hs_discrete;

HS_API const char *hs_solver_name(hs_solver s);
HS_API hs_status hs_solver_from_name(const char *name, hs_solver *out);

/* Largest dt for which forward Euler is stable for these parameters, in
 * seconds: min over the eigenvalues lambda of the continuous model (with
 * the rotor moving, and held by friction) of -2 Re(lambda)/|lambda|^2,
 * which is 2/|lambda| for a real eigenvalue. Any thread. */
HS_API double hs_euler_dt_limit_s(const hs_motor_params *p);

/* Fills d for parameters p, solver s and step dt_s. Refuses forward Euler
 * at dt >= hs_euler_dt_limit_s() with HS_ERR_UNSTABLE and a message giving
 * the limit in seconds, unless force is true. Init time only (not RT-safe:
 * it computes a matrix exponential or solves a 3 x 3 system). */
HS_API hs_status hs_discretize(const hs_motor_params *p, hs_solver s, double dt_s, bool force,
			       hs_discrete *d, hs_err *err);

#ifdef __cplusplus
}
#endif
#endif
