/* Discretisation of the DC motor model: every solver becomes the same
 * precomputed linear update (see solver.h). */
#include <math.h>
#include <string.h>

#include "hilsim/solver.h"
#include "hilsim/units.h"
#include "hs_expm.h"

const char *hs_solver_name(hs_solver s)
{
	switch (s) {
	case HS_SOLVER_ZOH: return "zoh";
	case HS_SOLVER_BACKWARD_EULER: return "backward-euler";
	case HS_SOLVER_EULER: return "euler";
	}
	return "?";
}

hs_status hs_solver_from_name(const char *name, hs_solver *out)
{
	static const hs_solver all[] = {HS_SOLVER_ZOH, HS_SOLVER_BACKWARD_EULER, HS_SOLVER_EULER};
	for (size_t k = 0; k < sizeof all / sizeof all[0]; k++)
		if (strcmp(name, hs_solver_name(all[k])) == 0) {
			*out = all[k];
			return HS_OK;
		}
	return HS_ERR_INVALID;
}

/* Continuous model x' = A x + B u, x = (i, omega, theta_rev), u = (V, tau_ext). */
static void continuous_model(const hs_motor_params *p, double A[3][3], double B[3][2])
{
	memset(A, 0, sizeof(double) * 9);
	memset(B, 0, sizeof(double) * 6);
	double J = p->J_kg_m2;
	if (p->L_H > 0.0) {
		A[0][0] = -p->R_ohm / p->L_H;
		A[0][1] = -p->Ke_V_s_per_rad / p->L_H;
		A[1][0] = p->Kt_Nm_per_A / J;
		A[1][1] = -p->b_Nm_s_per_rad / J;
		B[0][0] = 1.0 / p->L_H;
	} else {
		/* Quasi-static: i = (V - Ke*omega)/R substituted into the torque. */
		A[1][1] = -(p->Kt_Nm_per_A * p->Ke_V_s_per_rad / p->R_ohm + p->b_Nm_s_per_rad) / J;
		B[1][0] = p->Kt_Nm_per_A / (p->R_ohm * J);
	}
	B[1][1] = -1.0 / J;
	A[2][1] = 1.0 / HS_TWO_PI;
}

/* Forward Euler on x' = lambda x is stable iff |1 + lambda dt| < 1, i.e.
 * dt < -2 Re(lambda) / |lambda|^2. */
static double euler_limit_for_eig(double re, double im)
{
	double mag2 = re * re + im * im;
	return mag2 > 0.0 ? -2.0 * re / mag2 : INFINITY;
}

double hs_euler_dt_limit_s(const hs_motor_params *p)
{
	double A[3][3], B[3][2];
	continuous_model(p, A, B);
	if (p->L_H <= 0.0)
		return euler_limit_for_eig(A[1][1], 0.0);

	/* Eigenvalues of the 2x2 electromechanical block. */
	double tr = A[0][0] + A[1][1];
	double det = A[0][0] * A[1][1] - A[0][1] * A[1][0];
	double disc = tr * tr / 4.0 - det;
	double limit;
	if (disc >= 0.0) {
		double r = sqrt(disc);
		limit = fmin(euler_limit_for_eig(tr / 2.0 + r, 0.0),
			     euler_limit_for_eig(tr / 2.0 - r, 0.0));
	} else {
		limit = euler_limit_for_eig(tr / 2.0, sqrt(-disc));
	}
	/* With the rotor held by friction the current alone has pole -R/L. */
	return fmin(limit, euler_limit_for_eig(A[0][0], 0.0));
}

static hs_status zoh(const double A[3][3], const double B[3][2], double dt, double Ad[3][3],
		     double Bd[3][2])
{
	/* Van Loan: exp([A B; 0 0] dt) = [Ad Bd; 0 I]. */
	double m[25] = {0}, e[25];
	for (int r = 0; r < 3; r++) {
		for (int c = 0; c < 3; c++)
			m[r * 5 + c] = A[r][c] * dt;
		for (int c = 0; c < 2; c++)
			m[r * 5 + 3 + c] = B[r][c] * dt;
	}
	if (hs_expm(5, m, e))
		return HS_ERR_INVALID;
	for (int r = 0; r < 3; r++) {
		for (int c = 0; c < 3; c++)
			Ad[r][c] = e[r * 5 + c];
		for (int c = 0; c < 2; c++)
			Bd[r][c] = e[r * 5 + 3 + c];
	}
	return HS_OK;
}

/* Solves m x = rhs in place for a 3 x 3 m and 5 right-hand sides, both
 * row-major: Gaussian elimination with partial pivoting, in the order of
 * operations of LAPACK's dgesv (reference dgetrf2, then dgetrs's two
 * column-oriented triangular solves), so the result is the one the library
 * gives, bit for bit (tests/test_solver.c checks it against LAPACKE_dgesv).
 * Returns the 1-based column of a zero pivot, 0 when m is regular. */
static int solve3(double m[9], double rhs[15])
{
	for (int k = 0; k < 3; k++) {
		int p = k;
		for (int r = k + 1; r < 3; r++)
			if (fabs(m[r * 3 + k]) > fabs(m[p * 3 + k]))
				p = r;
		if (m[p * 3 + k] == 0.0)
			return k + 1;
		if (p != k) {
			for (int c = 0; c < 3; c++) {
				double t = m[k * 3 + c];
				m[k * 3 + c] = m[p * 3 + c], m[p * 3 + c] = t;
			}
			for (int c = 0; c < 5; c++) {
				double t = rhs[k * 5 + c];
				rhs[k * 5 + c] = rhs[p * 5 + c], rhs[p * 5 + c] = t;
			}
		}
		double inv = 1.0 / m[k * 3 + k];
		for (int r = k + 1; r < 3; r++)
			m[r * 3 + k] *= inv;
		for (int c = k + 1; c < 3; c++)
			for (int r = k + 1; r < 3; r++)
				m[r * 3 + c] -= m[k * 3 + c] * m[r * 3 + k];
	}
	for (int c = 0; c < 5; c++) {
		/* dtrsm skips a zero entry, which keeps the signs of zeros */
		for (int k = 0; k < 3; k++)
			if (rhs[k * 5 + c] != 0.0)
				for (int r = k + 1; r < 3; r++)
					rhs[r * 5 + c] -= rhs[k * 5 + c] * m[r * 3 + k];
		for (int k = 2; k >= 0; k--) {
			if (rhs[k * 5 + c] == 0.0)
				continue;
			rhs[k * 5 + c] /= m[k * 3 + k];
			for (int r = 0; r < k; r++)
				rhs[r * 5 + c] -= rhs[k * 5 + c] * m[r * 3 + k];
		}
	}
	return 0;
}

static hs_status backward_euler(const double A[3][3], const double B[3][2], double dt,
				double Ad[3][3], double Bd[3][2], hs_err *err)
{
	/* (I - A dt) x[n+1] = x[n] + B dt u  =>  solve for [Ad | Bd] at once. */
	double m[9], rhs[15] = {0};
	for (int r = 0; r < 3; r++) {
		for (int c = 0; c < 3; c++)
			m[r * 3 + c] = (r == c ? 1.0 : 0.0) - A[r][c] * dt;
		rhs[r * 5 + r] = 1.0;
		for (int c = 0; c < 2; c++)
			rhs[r * 5 + 3 + c] = B[r][c] * dt;
	}
	int zero = solve3(m, rhs);
	if (zero)
		return hs_fail(err, HS_ERR_INVALID,
			       "backward Euler: I - A*dt is singular (pivot %d is zero)", zero);
	for (int r = 0; r < 3; r++) {
		for (int c = 0; c < 3; c++)
			Ad[r][c] = rhs[r * 5 + c];
		for (int c = 0; c < 2; c++)
			Bd[r][c] = rhs[r * 5 + 3 + c];
	}
	return HS_OK;
}

hs_status hs_discretize(const hs_motor_params *p, hs_solver s, double dt_s, bool force,
			hs_discrete *d, hs_err *err)
{
	hs_status st = hs_motor_params_validate(p, err);
	if (st)
		return st;
	if (!isfinite(dt_s) || dt_s <= 0.0)
		return hs_fail(err, HS_ERR_INVALID, "dt = %g s: must be a finite number > 0", dt_s);

	if (s == HS_SOLVER_EULER && !force) {
		double limit = hs_euler_dt_limit_s(p);
		if (dt_s >= limit)
			return hs_fail(
			    err, HS_ERR_UNSTABLE,
			    "forward Euler is unstable for this motor at dt = %g s: "
			    "dt must be below %.6g s (-2*Re(lambda)/|lambda|^2 over the model's "
			    "eigenvalues); use --solver zoh or backward-euler, a smaller --dt, "
			    "or --force",
			    dt_s, limit);
	}

	double A[3][3], B[3][2], Ad[3][3], Bd[3][2];
	continuous_model(p, A, B);
	memset(d, 0, sizeof *d);
	d->dt_s = dt_s;
	d->solver = s;

	double R = p->R_ohm, L = p->L_H;
	switch (s) {
	case HS_SOLVER_ZOH:
		if (zoh(A, B, dt_s, Ad, Bd))
			return hs_fail(
			    err, HS_ERR_INVALID,
			    "the exact discretisation is not finite for this motor at dt = "
			    "%g s (its time constants are far outside any real motor's)",
			    dt_s);
		if (L > 0.0) {
			d->stuck_a = exp(-R * dt_s / L);
			d->stuck_b = -expm1(-R * dt_s / L) / R;
		}
		break;
	case HS_SOLVER_BACKWARD_EULER:
		if ((st = backward_euler(A, B, dt_s, Ad, Bd, err)))
			return st;
		if (L > 0.0) {
			d->stuck_a = 1.0 / (1.0 + R * dt_s / L);
			d->stuck_b = d->stuck_a * dt_s / L;
		}
		break;
	case HS_SOLVER_EULER:
		for (int r = 0; r < 3; r++) {
			for (int c = 0; c < 3; c++)
				Ad[r][c] = (r == c ? 1.0 : 0.0) + A[r][c] * dt_s;
			for (int c = 0; c < 2; c++)
				Bd[r][c] = B[r][c] * dt_s;
		}
		if (L > 0.0) {
			d->stuck_a = 1.0 - R * dt_s / L;
			d->stuck_b = dt_s / L;
		}
		break;
	default: return hs_fail(err, HS_ERR_INVALID, "unknown solver %d", (int)s);
	}

	/* theta does not feed back, and Ad[2][2] = 1 carries the old angle, so
	 * only the i and omega columns are kept: row 2 is then the increment. */
	for (int r = 0; r < 3; r++) {
		d->a[r][0] = Ad[r][0];
		d->a[r][1] = Ad[r][1];
		d->b[r][0] = Bd[r][0];
		d->b[r][1] = Bd[r][1];
	}
	if (L > 0.0) {
		d->i_state = 1.0;
	} else {
		d->a[0][0] = d->a[0][1] = d->b[0][0] = d->b[0][1] = 0.0;
		d->i_V = 1.0 / R;
		d->i_omega = -p->Ke_V_s_per_rad / R;
	}
	return HS_OK;
}
