/* Output-error refinement (see hs_ident_oe.h). */
#include "hs_ident_oe.h"

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/plant.h"

typedef struct oe {
	const hs_log *log;
	const hs_oe_opts *o;
	hs_plant *pl;
	double vbat_V; /* the duty's scale for the plant: the log's largest |V| */
	size_t end;    /* rows simulated: 0 .. end-1 */
	size_t *rows;  /* the residual rows: every row's current, */
	size_t nrows;
	size_t k0, nspeed;               /* and the speed of every fold-th row from k0 */
	double *i_sim, *th_sim;          /* per simulated row; th_sim has end + 1 */
	double scale[HS_OE_N];           /* x = p / scale */
	int free_idx[HS_OE_N];           /* the parameters fitted */
	int q;                           /* how many */
	double lower[HS_OE_N];           /* their bounds, scaled */
	double fixed[HS_OE_N];           /* the full parameter vector, the fixed ones from start */
	double sig_i, sig_w;             /* channel weights */
	char why[sizeof(hs_err){0}.msg]; /* the plant's refusal of the latest set */
} oe;

/* The plant re-simulated with p; false if it refuses p. */
static bool simulate(oe *s, const double p[HS_OE_N])
{
	s->why[0] = 0;
	hs_motor_params mp;
	hs_motor_params_defaults(&mp);
	mp.R_ohm = p[HS_OE_R];
	mp.L_H = p[HS_OE_L];
	mp.Kt_Nm_per_A = mp.Ke_V_s_per_rad = p[HS_OE_K];
	mp.J_kg_m2 = p[HS_OE_J];
	mp.b_Nm_s_per_rad = p[HS_OE_B];
	mp.tau_coulomb_Nm = p[HS_OE_TC];
	mp.tau_static_Nm = 0; /* = tau_c: one friction, as the equation-error fit */
	mp.Vbat_V = s->vbat_V;
	mp.duty_mode = HS_DUTY_BIPOLAR;
	mp.cpr = 4; /* the angle is read, not the counts */
	if (!(p[HS_OE_R] > 0 && p[HS_OE_K] > 0 && p[HS_OE_J] > 0 && p[HS_OE_L] >= 0 &&
	      p[HS_OE_B] >= 0 && p[HS_OE_TC] >= 0)) {
		snprintf(s->why, sizeof s->why, "R, K and J must be > 0, L, b and tau_c >= 0");
		return false;
	}
	hs_err e; /* hs_plant_configure validates the rest */
	if (hs_plant_configure(s->pl, 0, &mp, HS_SOLVER_ZOH, s->log->dt_s, false, &e)) {
		snprintf(s->why, sizeof s->why, "%s", e.msg);
		return false;
	}
	s->th_sim[0] = 0;
	for (size_t k = 0; k < s->end; k++) {
		double duty = s->log->voltage_V[k] / s->vbat_V;
		hs_axis_sample pre;
		hs_plant_step(s->pl, &duty, NULL, &pre);
		s->i_sim[k] = pre.current_A;
		s->th_sim[k + 1] = hs_plant_theta_rad(s->pl, 0);
	}
	return isfinite(s->th_sim[s->end]);
}

/* Weighted residuals (2 per row: current, speed) of parameters x (the
 * free ones, scaled); false if the plant refuses them. */
static bool residuals(oe *s, const double *x, double *e)
{
	double p[HS_OE_N];
	memcpy(p, s->fixed, sizeof p);
	for (int j = 0; j < s->q; j++)
		p[s->free_idx[j]] = x[j] * s->scale[s->free_idx[j]];
	if (!simulate(s, p))
		return false;
	const hs_log *l = s->log;
	const double span = s->o->fold * l->dt_s;
	for (size_t r = 0; r < s->nrows; r++) {
		const size_t k = s->rows[r];
		e[2 * r] = (l->current_A[k] - s->i_sim[k]) / s->sig_i;
		e[2 * r + 1] = 0;
		if ((k - s->k0) % s->o->fold == 0) {
			const double wm = (l->theta_rad[k + s->o->fold] - l->theta_rad[k]) / span;
			const double ws = (s->th_sim[k + s->o->fold] - s->th_sim[k]) / span;
			e[2 * r + 1] = (wm - ws) / s->sig_w;
		}
	}
	return true;
}

static double sumsq(const double *e, size_t m)
{
	double c = 0;
	for (size_t k = 0; k < m; k++)
		c += e[k] * e[k];
	return c;
}

/* Channel RMS of the unweighted residuals, from e and the current weights. */
static void channel_rms(const oe *s, const double *e, double *ri, double *rw)
{
	double a = 0, b = 0;
	for (size_t r = 0; r < s->nrows; r++) {
		a += e[2 * r] * e[2 * r];
		b += e[2 * r + 1] * e[2 * r + 1];
	}
	*ri = s->sig_i * sqrt(a / (double)s->nrows);
	*rw = s->sig_w * sqrt(b / (double)s->nspeed);
}

/* The Jacobian (m x q, row-major) of the residuals at x by central
 * differences (forward ones stalled the descent on noise-free currents,
 * whose weights make the cost's curvature huge), one-sided at a bound
 * (b, tau_c or L at 0); false if the plant refuses a perturbed set. */
static bool jacobian(oe *s, const double *x, const double *e0, double *Jm, double *e1, double *e2)
{
	const size_t m = 2 * s->nrows;
	for (int j = 0; j < s->q; j++) {
		double xx[HS_OE_N];
		memcpy(xx, x, (size_t)s->q * sizeof *x);
		const double h = 1e-5 * fmax(fabs(x[j]), 1e-3);
		xx[j] = x[j] + h;
		const bool up = residuals(s, xx, e1);
		xx[j] = x[j] - h;
		const bool down = residuals(s, xx, e2);
		if (!up && !down)
			return false;
		for (size_t k = 0; k < m; k++)
			Jm[k * (size_t)s->q + (size_t)j] = up && down ? (e1[k] - e2[k]) / (2 * h)
							   : up       ? (e1[k] - e0[k]) / h
								      : (e0[k] - e2[k]) / h;
	}
	return true;
}

static void normal(const oe *s, const double *Jm, const double *e, double *A, double *g)
{
	const size_t m = 2 * s->nrows;
	const int q = s->q;
	memset(A, 0, (size_t)(q * q) * sizeof *A);
	memset(g, 0, (size_t)q * sizeof *g);
	for (size_t k = 0; k < m; k++) {
		const double *jr = Jm + k * (size_t)q;
		for (int a = 0; a < q; a++) {
			g[a] += jr[a] * e[k];
			for (int b = 0; b < q; b++)
				A[a * q + b] += jr[a] * jr[b];
		}
	}
}

/* Levenberg-Marquardt from x, to its minimum or 60 iterations. */
static bool minimise(oe *s, double *x, double *e, double *Jm, double *e1, double *e2)
{
	const size_t m = 2 * s->nrows;
	const int q = s->q;
	if (!residuals(s, x, e))
		return false;
	double c = sumsq(e, m), lambda = 1e-3;
	for (int it = 0; it < 60; it++) {
		if (!jacobian(s, x, e, Jm, e1, e2))
			return false;
		double A[HS_OE_N * HS_OE_N], g[HS_OE_N];
		normal(s, Jm, e, A, g);
		bool better = false;
		for (int tries = 0; tries < 12 && !better; tries++) {
			double M[HS_OE_N * HS_OE_N], d[HS_OE_N], xt[HS_OE_N];
			memcpy(M, A, sizeof M);
			for (int a = 0; a < q; a++) {
				M[a * q + a] += lambda * (A[a * q + a] > 0 ? A[a * q + a] : 1.0);
				d[a] = -g[a];
			}
			if (LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', q, 1, M, q, d, 1) != 0) {
				lambda *= 10;
				continue;
			}
			/* projected onto the bounds: a step that would take b, tau_c
			 * or L below 0 stops there, so the descent slides along the
			 * bound instead of being refused at it (refusals had left b
			 * at 0 and tau_c +31 % on a 10 kHz log) */
			for (int a = 0; a < q; a++)
				xt[a] = fmax(x[a] + d[a], s->lower[a]);
			double ct = residuals(s, xt, e1) ? sumsq(e1, m) : INFINITY;
			if (ct < c) {
				const double drop = (c - ct) / c;
				memcpy(x, xt, (size_t)q * sizeof *x);
				memcpy(e, e1, m * sizeof *e);
				c = ct;
				lambda = fmax(lambda / 4, 1e-9);
				better = true;
				double dmax = 0;
				for (int a = 0; a < q; a++)
					dmax = fmax(dmax, fabs(d[a]) / fmax(fabs(x[a]), 1e-3));
				if (drop < 1e-12 || dmax < 1e-10)
					return true;
			} else {
				lambda *= 8;
			}
		}
		if (!better)
			break; /* no step lowers the cost: at the minimum to rounding */
	}
	return residuals(s, x, e);
}

/* The sandwich covariance of x: A^-1 S A^-1, A = J'J, S the Newey-West
 * (Bartlett) sum of the rows' scores J_r' e_r over lags up to `lag` rows.
 * Each score is mapped through A^-1 first (A equilibrated to a unit
 * diagonal, then Cholesky), and the lagged products are summed of those:
 * a noise-free current makes A's columns differ by many orders, and the
 * product A^-1 S A^-1 formed afterwards cancelled to negative variances. */
static bool sandwich(const oe *s, const double *Jm, const double *e, size_t lag,
		     double cov[HS_OE_N][HS_OE_N])
{
	const int q = s->q;
	const size_t n = s->nrows;
	double A[HS_OE_N * HS_OE_N], g[HS_OE_N], D[HS_OE_N];
	normal(s, Jm, e, A, g);
	for (int a = 0; a < q; a++) {
		if (!(A[a * q + a] > 0))
			return false;
		D[a] = 1.0 / sqrt(A[a * q + a]);
	}
	for (int a = 0; a < q; a++)
		for (int b = 0; b < q; b++)
			A[a * q + b] *= D[a] * D[b];
	/* a noise-free log can leave D A D singular to rounding (b at its
	 * bound 0, its column a near combination of the others): a ridge of
	 * 1e-12, then 1e-9, on its unit diagonal, far below any determined
	 * parameter's share */
	double A0[HS_OE_N * HS_OE_N];
	memcpy(A0, A, sizeof A0);
	bool factored = LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', q, A, q) == 0;
	for (double ridge = 1e-12; !factored && ridge <= 1e-9; ridge *= 1e3) {
		memcpy(A, A0, sizeof A0);
		for (int a = 0; a < q; a++)
			A[a * q + a] += ridge;
		factored = LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', q, A, q) == 0;
	}
	if (!factored)
		return false;
	double *u = calloc(n * (size_t)q, sizeof *u);
	if (!u)
		return false;
	for (size_t r = 0; r < n; r++) {
		double *ur = u + r * (size_t)q;
		for (int a = 0; a < q; a++) {
			for (int c = 0; c < 2; c++)
				ur[a] += Jm[(2 * r + (size_t)c) * (size_t)q + (size_t)a] *
					 e[2 * r + (size_t)c];
			ur[a] *= D[a];
		}
		/* ur = D (D A D)^-1 D s_r */
		LAPACKE_dpotrs(LAPACK_ROW_MAJOR, 'U', q, 1, A, q, ur, 1);
		for (int a = 0; a < q; a++)
			ur[a] *= D[a];
	}
	double C[HS_OE_N * HS_OE_N] = {0};
	for (size_t l = 0; l <= lag && l < n; l++) {
		const double w = 1.0 - (double)l / (double)(lag + 1);
		for (size_t r = l; r < n; r++) {
			const double *ua = u + r * (size_t)q, *ub = u + (r - l) * (size_t)q;
			for (int a = 0; a < q; a++)
				for (int b = 0; b < q; b++)
					C[a * q + b] += l == 0
							    ? ua[a] * ub[b]
							    : w * (ua[a] * ub[b] + ub[a] * ua[b]);
		}
	}
	free(u);
	const double dof = (double)(2 * n) / (double)(2 * n - (size_t)q);
	for (int a = 0; a < q; a++)
		for (int b = 0; b < q; b++)
			cov[a][b] = dof * C[a * q + b];
	return true;
}

hs_status hs_ident_oe(const hs_log *log, const hs_oe_opts *o, const double start[HS_OE_N],
		      hs_oe_result *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	if (!log->current_A || o->fold == 0)
		return hs_fail(err, HS_ERR_INVALID, "output error: needs the current");
	oe s = {.log = log, .o = o};
	s.end = o->first + o->count;
	if (s.end + o->fold > log->n)
		s.end = log->n - o->fold;
	for (size_t k = 0; k < log->n; k++)
		s.vbat_V = fmax(s.vbat_V, fabs(log->voltage_V[k]));
	if (!(s.vbat_V > 0))
		return hs_fail(err, HS_ERR_INVALID, "output error: no voltage");
	s.rows = malloc(log->n * sizeof *s.rows);
	s.i_sim = malloc((s.end + 1) * sizeof *s.i_sim);
	s.th_sim = malloc((s.end + o->fold + 1) * sizeof *s.th_sim);
	double *e = NULL, *e1 = NULL, *e2 = NULL, *Jm = NULL;
	hs_status st = HS_OK;
	if (!s.rows || !s.i_sim || !s.th_sim || hs_plant_new(1, &s.pl, err)) {
		st = hs_fail(err, HS_ERR_NOMEM, "output error: out of memory");
		goto done;
	}
	const double span = o->fold * log->dt_s;
	/* every row's current (a folded 10 kHz log has nine a speed sample),
	 * the speed over the fold rows from each fold-th one */
	s.k0 = o->first > o->burn_in ? o->first : o->burn_in;
	for (size_t k = s.k0; k + o->fold <= s.end; k++) {
		const double wm = (log->theta_rad[k + o->fold] - log->theta_rad[k]) / span;
		if (fabs(wm) >= o->w_min_rad_s) {
			s.rows[s.nrows++] = k;
			s.nspeed += (k - s.k0) % o->fold == 0;
		}
	}
	if (s.nspeed < 50) {
		st = hs_fail(err, HS_ERR_INVALID, "output error: %zu rows turn", s.nspeed);
		goto done;
	}
	/* each simulated row's speed window ends within the simulation */
	s.end = s.rows[s.nrows - 1] + o->fold;
	const size_t m = 2 * s.nrows;
	memcpy(s.fixed, start, sizeof s.fixed);
	for (int j = 0; j < HS_OE_N; j++) {
		if (j == HS_OE_L && o->fix_L)
			continue;
		s.free_idx[s.q++] = j;
	}
	/* scales: the start, or where that is 0 (no friction, no L) a size
	 * that matters to the fit */
	const double R = start[HS_OE_R], K = start[HS_OE_K];
	double irms = 0, wrms = 0;
	for (size_t r = 0; r < s.nrows; r++) {
		const size_t k = s.rows[r];
		const double wm = (log->theta_rad[k + o->fold] - log->theta_rad[k]) / span;
		irms += log->current_A[k] * log->current_A[k];
		wrms += wm * wm;
	}
	irms = sqrt(irms / (double)s.nrows);
	wrms = sqrt(wrms / (double)s.nrows);
	const double floor_[HS_OE_N] = {R,
					0.1 * R * log->dt_s,
					K,
					start[HS_OE_J],
					1e-3 * K * K / R,
					1e-3 * K * fmax(irms, 1e-6)};
	for (int j = 0; j < HS_OE_N; j++)
		s.scale[j] = fmax(fabs(start[j]), floor_[j]);
	e = malloc(m * sizeof *e);
	e1 = malloc(m * sizeof *e1);
	e2 = malloc(m * sizeof *e2);
	Jm = malloc(m * (size_t)s.q * sizeof *Jm);
	if (!e || !e1 || !e2 || !Jm) {
		st = hs_fail(err, HS_ERR_NOMEM, "output error: out of memory");
		goto done;
	}
	double x[HS_OE_N];
	for (int j = 0; j < s.q; j++) {
		const int k = s.free_idx[j];
		x[j] = start[k] / s.scale[k];
		/* R, K and J stay positive, L, b and tau_c non-negative */
		s.lower[j] = k == HS_OE_R || k == HS_OE_K || k == HS_OE_J ? 1e-6 * x[j] : 0.0;
	}
	/* weights: first from the start's residuals, then from the fit's */
	s.sig_i = fmax(1e-3 * irms, 1e-12);
	s.sig_w = fmax(1e-3 * wrms, 1e-12);
	for (int round = 0; round < 3; round++) {
		if (!residuals(&s, x, e)) {
			st = hs_fail(err, HS_ERR_INVALID,
				     "output error: the plant refuses the start%s%s",
				     s.why[0] ? ": " : "", s.why);
			goto done;
		}
		double ri, rw;
		channel_rms(&s, e, &ri, &rw);
		s.sig_i = fmax(ri, 1e-9 * fmax(irms, 1e-9));
		s.sig_w = fmax(rw, 1e-9 * fmax(wrms, 1e-9));
		if (!minimise(&s, x, e, Jm, e1, e2)) {
			st = hs_fail(err, HS_ERR_INVALID,
				     "output error: the plant refused a parameter set");
			goto done;
		}
	}
	if (!jacobian(&s, x, e, Jm, e1, e2)) {
		st = hs_fail(err, HS_ERR_INVALID, "output error: no Jacobian at the optimum");
		goto done;
	}
	/* residuals correlated over the mechanical time constant, 1/p */
	double p_all[HS_OE_N];
	memcpy(p_all, s.fixed, sizeof p_all);
	for (int j = 0; j < s.q; j++)
		p_all[s.free_idx[j]] = x[j] * s.scale[s.free_idx[j]];
	const double pole =
	    (p_all[HS_OE_K] * p_all[HS_OE_K] / p_all[HS_OE_R] + p_all[HS_OE_B]) / p_all[HS_OE_J];
	size_t lag = (size_t)ceil(2.0 / (pole * log->dt_s)); /* the rows are dt apart */
	lag = lag < 5 ? 5 : lag > s.nrows / 10 ? s.nrows / 10 : lag;
	double cx[HS_OE_N][HS_OE_N];
	if (!sandwich(&s, Jm, e, lag, cx)) {
		st = hs_fail(err, HS_ERR_INVALID, "output error: singular at the optimum");
		goto done;
	}
	memcpy(out->p, p_all, sizeof out->p);
	for (int a = 0; a < s.q; a++)
		for (int b = 0; b < s.q; b++)
			out->cov[s.free_idx[a]][s.free_idx[b]] =
			    cx[a][b] * s.scale[s.free_idx[a]] * s.scale[s.free_idx[b]];
	channel_rms(&s, e, &out->rms_current_A, &out->rms_speed_rad_s);
	out->rows = s.nrows;
done:
	hs_plant_free(s.pl);
	free(s.rows);
	free(s.i_sim);
	free(s.th_sim);
	free(e);
	free(e1);
	free(e2);
	free(Jm);
	return st;
}
