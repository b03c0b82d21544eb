/* Identification by linear least squares (LAPACK dgels, covariance from
 * the Cholesky inverse of X'X) on the exact discretised model. */
#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/hs_csv.h"
#include "hilsim/ident.h"
#include "hilsim/plant.h"
#include "hilsim/units.h"
#include "hs_ident_oe.h"

void hs_log_free(hs_log *l)
{
	free(l->t_s);
	free(l->voltage_V);
	free(l->theta_rad);
	free(l->current_A);
	memset(l, 0, sizeof *l);
}

static int cmp_double(const void *a, const void *b)
{
	const double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

/* How many rows of a counts log to fold into one (see hs_identify). */
static unsigned counts_fold(const hs_log *l, unsigned cpr)
{
	if (!l->from_counts || cpr == 0 || l->n < 2)
		return 1;
	double *d = malloc((l->n - 1) * sizeof *d);
	if (!d)
		return 1;
	size_t m = 0;
	for (size_t k = 0; k + 1 < l->n; k++) {
		const double c = fabs(l->theta_rad[k + 1] - l->theta_rad[k]) * cpr / HS_TWO_PI;
		if (c >= 0.5) /* turning rows only */
			d[m++] = c;
	}
	unsigned fold = 1;
	if (m > 10) {
		qsort(d, m, sizeof *d, cmp_double);
		const double p90 = d[(size_t)(0.9 * (double)(m - 1))];
		if (p90 < 40.0)
			fold = (unsigned)ceil(40.0 / p90);
		while (fold > 1 && l->n / fold < 600)
			fold--;
	}
	free(d);
	return fold;
}

/* out: every fold-th row of in (its time, angle and current as sampled),
 * the voltage the mean of the fold rows it stands for (the mean over the
 * new, longer step), dt fold times as long. */
static hs_status log_fold(const hs_log *in, unsigned fold, hs_log *out, hs_err *err)
{
	memset(out, 0, sizeof *out);
	const size_t n = fold ? in->n / fold : 0;
	if (fold == 0 || n < 2)
		return hs_fail(err, HS_ERR_INVALID, "fold %u of %zu rows: too few left", fold,
			       in->n);
	out->t_s = malloc(n * sizeof *out->t_s);
	out->voltage_V = malloc(n * sizeof *out->voltage_V);
	out->theta_rad = malloc(n * sizeof *out->theta_rad);
	out->current_A = in->current_A ? malloc(n * sizeof *out->current_A) : NULL;
	if (!out->t_s || !out->voltage_V || !out->theta_rad || (in->current_A && !out->current_A)) {
		hs_log_free(out);
		return hs_fail(err, HS_ERR_NOMEM, "out of memory folding %zu rows", in->n);
	}
	for (size_t j = 0; j < n; j++) {
		const size_t k = j * fold;
		double v = 0.0;
		for (unsigned q = 0; q < fold; q++)
			v += in->voltage_V[k + q];
		out->t_s[j] = in->t_s[k];
		out->voltage_V[j] = v / fold;
		out->theta_rad[j] = in->theta_rad[k];
		if (in->current_A)
			out->current_A[j] = in->current_A[k];
	}
	out->n = n;
	out->dt_s = in->dt_s * fold;
	out->from_counts = in->from_counts;
	return HS_OK;
}

hs_status hs_log_read(const char *path, const hs_log_opts *o, hs_log *l, hs_err *err)
{
	memset(l, 0, sizeof *l);
	hs_csv t;
	hs_status st =
	    hs_csv_read(path, &t, err); /* NaN and non-numbers: named by line and column */
	if (st)
		return st;
	int ct = hs_csv_col(&t, "t_s"), cv = hs_csv_col(&t, "voltage_V"),
	    cd = hs_csv_col(&t, "duty"), cth = hs_csv_col(&t, "theta_rad"),
	    cc = hs_csv_col(&t, "counts"),
	    ci = o->ignore_current ? -1 : hs_csv_col(&t, "current_A");
	if (o->cpr && cc >= 0)
		cth = -1; /* --cpr: the encoder's counts, as an ECU would log them */
	if (ct < 0) {
		st = hs_fail(err, HS_ERR_PARSE, "%s:1: missing column t_s", path);
		goto out;
	}
	if (cv < 0 && (cd < 0 || o->vbat_V <= 0)) {
		st = hs_fail(err, HS_ERR_PARSE,
			     "%s:1: missing column voltage_V (or duty, with --vbat)", path);
		goto out;
	}
	if (cth < 0 && (cc < 0 || o->cpr == 0)) {
		st = hs_fail(err, HS_ERR_PARSE,
			     "%s:1: missing column theta_rad (or counts, with --cpr)", path);
		goto out;
	}
	if (t.nrows < 100) {
		st = hs_fail(err, HS_ERR_INVALID,
			     "%s: too short: %zu rows; identification needs at least 100 (several "
			     "mechanical time constants of varied input)",
			     path, t.nrows);
		goto out;
	}
	size_t n = t.nrows;
	l->n = n;
	l->t_s = malloc(n * sizeof *l->t_s);
	l->voltage_V = malloc(n * sizeof *l->voltage_V);
	l->theta_rad = malloc(n * sizeof *l->theta_rad);
	l->current_A = ci >= 0 ? malloc(n * sizeof *l->current_A) : NULL;
	l->from_counts = cth < 0;
	for (size_t r = 0; r < n; r++) {
		l->t_s[r] = hs_csv_at(&t, r, (size_t)ct);
		l->voltage_V[r] = cv >= 0 ? hs_csv_at(&t, r, (size_t)cv)
					  : hs_csv_at(&t, r, (size_t)cd) * o->vbat_V;
		l->theta_rad[r] = cth >= 0
				      ? hs_csv_at(&t, r, (size_t)cth)
				      : hs_csv_at(&t, r, (size_t)cc) * HS_TWO_PI / (double)o->cpr;
		if (l->current_A)
			l->current_A[r] = hs_csv_at(&t, r, (size_t)ci);
		if (r > 0 && !(l->t_s[r] > l->t_s[r - 1])) {
			st = hs_fail(err, HS_ERR_PARSE,
				     "%s:%d: t_s = %g: time must increase (previous row %g)", path,
				     t.line[r], l->t_s[r], l->t_s[r - 1]);
			goto out;
		}
	}
	l->dt_s = (l->t_s[n - 1] - l->t_s[0]) / (double)(n - 1);
	for (size_t r = 1; r < n; r++)
		if (fabs(l->t_s[r] - l->t_s[r - 1] - l->dt_s) > 1e-6 * l->dt_s + 1e-9) {
			st = hs_fail(
			    err, HS_ERR_PARSE,
			    "%s:%d: t_s = %g: the sample time must be uniform (%g s; decimate with "
			    "--every instead of dropping rows)",
			    path, t.line[r], l->t_s[r], l->dt_s);
			goto out;
		}
out:
	hs_csv_free(&t);
	if (st)
		hs_log_free(l);
	return st;
}

/* The 1-norm (largest column sum) of an m x m row-major matrix, for
 * LAPACK's condition estimates. */
static double norm1(const double *a, int m)
{
	double norm = 0;
	for (int j = 0; j < m; j++) {
		double s = 0;
		for (int i = 0; i < m; i++)
			s += fabs(a[i * m + j]);
		norm = fmax(norm, s);
	}
	return norm;
}

/* Intervals for residuals correlated over a few steps: a speed
 * differenced from counts is a moving average of the angle's errors, which
 * the residual-only covariance s^2 (X'X)^-1 misjudges (on 512-count logs
 * its standard errors were 3-6 times the spread of the estimates over 40
 * logs). A moving block bootstrap keeps that correlation inside its
 * blocks: BOOT_REPS refits on rows resampled as blocks of BOOT_BLOCK
 * consecutive rows, their covariance the estimate's. Blocks of 25 rows
 * were 1.4-2.2 times too wide (a differenced error cancels across a block
 * edge, which resampling cuts), 100 rows 0.96-1.4 times, with 90-100 %
 * coverage of the truth (bench/ident_coverage.sh). The generator is seeded
 * from the row count, so a log gives the same intervals every time. */
#define BOOT_REPS  200
#define BOOT_BLOCK 100

static uint64_t splitmix64(uint64_t *s)
{
	uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

static hs_status lsq(const double *X, const double *y, bool boot, size_t n, int m, double *beta,
		     double cov[6][6], double *rms);
static hs_status ivq(const double *X, const double *Z, const double *y, bool boot, size_t n, int m,
		     double *beta, double cov[6][6], double *rms);

/* cov from the bootstrap of the fit lsq (Z NULL) or ivq; unchanged when
 * too few rows or memory. */
static void boot_cov(const double *X, const double *Z, const double *y, size_t n, int m,
		     double cov[6][6])
{
	if (n < 4 * BOOT_BLOCK)
		return;
	size_t nb = n / BOOT_BLOCK, rows = nb * BOOT_BLOCK;
	double *Xb = malloc(rows * (size_t)m * sizeof *Xb), *yb = malloc(rows * sizeof *yb);
	double *Zb = Z ? malloc(rows * (size_t)m * sizeof *Zb) : NULL;
	double(*bs)[6] = malloc(BOOT_REPS * sizeof *bs);
	if (!Xb || !yb || (Z && !Zb) || !bs)
		goto done;
	uint64_t seed = n;
	int ok = 0;
	for (int rep = 0; rep < BOOT_REPS; rep++) {
		for (size_t q = 0; q < nb; q++) {
			size_t start = (size_t)(splitmix64(&seed) % (n - BOOT_BLOCK + 1));
			memcpy(&Xb[q * BOOT_BLOCK * (size_t)m], &X[start * (size_t)m],
			       BOOT_BLOCK * (size_t)m * sizeof *Xb);
			if (Z)
				memcpy(&Zb[q * BOOT_BLOCK * (size_t)m], &Z[start * (size_t)m],
				       BOOT_BLOCK * (size_t)m * sizeof *Zb);
			memcpy(&yb[q * BOOT_BLOCK], &y[start], BOOT_BLOCK * sizeof *yb);
		}
		double c[6][6], r;
		if ((Z ? ivq(Xb, Zb, yb, false, rows, m, bs[ok], c, &r)
		       : lsq(Xb, yb, false, rows, m, bs[ok], c, &r)) == HS_OK)
			ok++;
	}
	if (ok < BOOT_REPS / 2)
		goto done; /* mostly singular resamples: keep the residual-only one */
	double mean[6] = {0};
	for (int k = 0; k < ok; k++)
		for (int i = 0; i < m; i++)
			mean[i] += bs[k][i] / ok;
	for (int i = 0; i < m; i++)
		for (int j = 0; j < m; j++) {
			double s = 0;
			for (int k = 0; k < ok; k++)
				s += (bs[k][i] - mean[i]) * (bs[k][j] - mean[j]);
			cov[i][j] = s / (ok - 1);
		}
done:
	free(Xb);
	free(yb);
	free(Zb);
	free(bs);
}

/* Least squares y ~ X beta (n rows, m <= 6 columns, row-major). Fills beta,
 * the covariance sigma^2 (X'X)^-1 and the residual RMS. HS_ERR_INVALID if
 * the columns are (nearly) collinear: the input does not excite them. */
static hs_status lsq(const double *X, const double *y, bool boot, size_t n, int m, double *beta,
		     double cov[6][6], double *rms)
{
	double *A = malloc(n * (size_t)m * sizeof *A), *b = malloc(n * sizeof *b);
	if (!A || !b) {
		free(A);
		free(b);
		return HS_ERR_NOMEM;
	}
	memcpy(A, X, n * (size_t)m * sizeof *A);
	memcpy(b, y, n * sizeof *b);
	/* column scaling keeps X'X well conditioned whatever the units */
	double scale[6];
	for (int c = 0; c < m; c++) {
		double s = 0;
		for (size_t r = 0; r < n; r++)
			s += A[r * (size_t)m + (size_t)c] * A[r * (size_t)m + (size_t)c];
		scale[c] = s > 0 ? 1.0 / sqrt(s) : 1.0;
		for (size_t r = 0; r < n; r++)
			A[r * (size_t)m + (size_t)c] *= scale[c];
	}
	double xtx[36] = {0};
	for (int i = 0; i < m; i++)
		for (int j = 0; j < m; j++)
			for (size_t r = 0; r < n; r++)
				xtx[i * m + j] +=
				    A[r * (size_t)m + (size_t)i] * A[r * (size_t)m + (size_t)j];
	const double anorm = norm1(xtx, m);
	hs_status st = HS_OK;
	double rcond = 0;
	if (LAPACKE_dpotrf(LAPACK_ROW_MAJOR, 'U', m, xtx, m) != 0 ||
	    LAPACKE_dpocon(LAPACK_ROW_MAJOR, 'U', m, xtx, m, anorm, &rcond) != 0 || rcond < 1e-13 ||
	    LAPACKE_dpotri(LAPACK_ROW_MAJOR, 'U', m, xtx, m) != 0) {
		st = HS_ERR_INVALID;
		goto done;
	}
	if (LAPACKE_dgels(LAPACK_ROW_MAJOR, 'N', (lapack_int)n, m, 1, A, m, b, 1) != 0) {
		st = HS_ERR_INVALID;
		goto done;
	}
	double rss = 0;
	for (size_t r = m; r < n; r++)
		rss += b[r] * b[r];
	double s2 = n > (size_t)m ? rss / (double)(n - (size_t)m) : 0.0;
	for (int i = 0; i < m; i++) {
		beta[i] = b[i] * scale[i];
		for (int j = 0; j < m; j++) {
			double v = i <= j ? xtx[i * m + j] : xtx[j * m + i]; /* upper triangle */
			cov[i][j] = s2 * v * scale[i] * scale[j];
		}
	}
	if (boot)
		boot_cov(X, NULL, y, n, m, cov);
	*rms = sqrt(rss / (double)n);
done:
	free(A);
	free(b);
	return st;
}

/* Instrumental variables: y ~ X beta with instruments Z (the same shape),
 * beta = (Z'X)^-1 Z'y, covariance s^2 (Z'X)^-1 Z'Z (X'Z)^-1. A regressor
 * whose noise is correlated with the equation's noise (a speed differenced
 * from quantised counts: w[k] and w[k+1] share the angle error of sample
 * k+1) biases least squares; a regressor from further back, whose noise
 * shares no sample with either, is an instrument that removes the bias. */
static hs_status ivq(const double *X, const double *Z, const double *y, bool boot, size_t n, int m,
		     double *beta, double cov[6][6], double *rms)
{
	double sx[6], sz[6];
	for (int c = 0; c < m; c++) {
		double a = 0, b = 0;
		for (size_t r = 0; r < n; r++) {
			a += X[r * (size_t)m + (size_t)c] * X[r * (size_t)m + (size_t)c];
			b += Z[r * (size_t)m + (size_t)c] * Z[r * (size_t)m + (size_t)c];
		}
		sx[c] = a > 0 ? 1.0 / sqrt(a) : 1.0;
		sz[c] = b > 0 ? 1.0 / sqrt(b) : 1.0;
	}
	double zx[36] = {0}, zz[36] = {0}, zy[6] = {0};
	for (size_t r = 0; r < n; r++) {
		const double *x = X + r * (size_t)m, *z = Z + r * (size_t)m;
		for (int i = 0; i < m; i++) {
			zy[i] += z[i] * sz[i] * y[r];
			for (int j = 0; j < m; j++) {
				zx[i * m + j] += z[i] * sz[i] * x[j] * sx[j];
				zz[i * m + j] += z[i] * sz[i] * z[j] * sz[j];
			}
		}
	}
	const double anorm = norm1(zx, m);
	lapack_int ipiv[6];
	double rcond = 0;
	if (LAPACKE_dgetrf(LAPACK_ROW_MAJOR, m, m, zx, m, ipiv) != 0 ||
	    LAPACKE_dgecon(LAPACK_ROW_MAJOR, '1', m, zx, m, anorm, &rcond) != 0 || rcond < 1e-13 ||
	    LAPACKE_dgetri(LAPACK_ROW_MAJOR, m, zx, m, ipiv) != 0)
		return HS_ERR_INVALID;
	/* zx now holds (Z'X)^-1 of the scaled columns */
	double b[6];
	for (int i = 0; i < m; i++) {
		b[i] = 0;
		for (int j = 0; j < m; j++)
			b[i] += zx[i * m + j] * zy[j];
	}
	double rss = 0;
	for (size_t r = 0; r < n; r++) {
		double e = y[r];
		for (int j = 0; j < m; j++)
			e -= X[r * (size_t)m + (size_t)j] * sx[j] * b[j];
		rss += e * e;
	}
	double s2 = n > (size_t)m ? rss / (double)(n - (size_t)m) : 0.0;
	double tz[36] = {0}; /* (Z'X)^-1 Z'Z */
	for (int i = 0; i < m; i++)
		for (int j = 0; j < m; j++)
			for (int k = 0; k < m; k++)
				tz[i * m + j] += zx[i * m + k] * zz[k * m + j];
	for (int i = 0; i < m; i++) {
		beta[i] = b[i] * sx[i];
		for (int j = 0; j < m; j++) {
			double v = 0;
			for (int k = 0; k < m; k++)
				v += tz[i * m + k] * zx[j * m + k];
			cov[i][j] = s2 * v * sx[i] * sx[j];
		}
	}
	if (boot)
		boot_cov(X, Z, y, n, m, cov);
	*rms = sqrt(rss / (double)n);
	return HS_OK;
}

/* Instrumental variables where Z is given (a log read from counts), least
 * squares where not; both with the bootstrap covariance. */
static hs_status fit_rows(const double *X, const double *Z, const double *y, size_t n, int m,
			  double *beta, double cov[6][6], double *rms)
{
	return Z ? ivq(X, Z, y, true, n, m, beta, cov, rms) : lsq(X, y, true, n, m, beta, cov, rms);
}

static void note(hs_ident_result *r, const char *s)
{
	size_t l = strlen(r->notes);
	snprintf(r->notes + l, sizeof r->notes - l, "%s%s", l ? "\n" : "", s);
}

/* Standard error of f(beta) by the delta method, with a numerical gradient. */
typedef double (*fn)(const double *b, const void *ctx);
static double delta_se(fn f, const double *b, int m, double cov[6][6], const void *ctx)
{
	double g[6], bb[6];
	for (int i = 0; i < m; i++) {
		memcpy(bb, b, (size_t)m * sizeof *b);
		double h = 1e-6 * (fabs(b[i]) + 1e-12);
		bb[i] = b[i] + h;
		double fp = f(bb, ctx);
		bb[i] = b[i] - h;
		double fm = f(bb, ctx);
		g[i] = (fp - fm) / (2 * h);
	}
	double v = 0;
	for (int i = 0; i < m; i++)
		for (int j = 0; j < m; j++)
			v += g[i] * cov[i][j] * g[j];
	return sqrt(fabs(v));
}

/* ARX parameters -> continuous: b = (a, bV1, bV0, bs), ctx = &dt */
static double f_p(const double *b, const void *c)
{
	return -log(b[0]) / *(const double *)c;
}
static double f_g(const double *b, const void *c)
{
	return (b[1] + b[2]) * f_p(b, c) / (1 - b[0]);
}
static double f_f(const double *b, const void *c)
{
	return -b[3] * f_p(b, c) / (1 - b[0]);
}

/* Individual parameters from (R, Ke, g, p, f) with Kt = Ke; or from R fixed
 * with b assumed. x = (R, Ke_or_nan, g, p, f, b_assumed) */
static double kt_of(const double *x)
{
	if (!isnan(x[1]))
		return x[1];
	/* Kt^2 g - p Kt + b R g = 0, the larger root (b = 0: Kt = p/g) */
	double disc = x[3] * x[3] - 4 * x[2] * x[2] * x[5] * x[0];
	return (x[3] + sqrt(disc > 0 ? disc : 0)) / (2 * x[2]);
}
static double f_J(const double *x, const void *c)
{
	(void)c;
	return kt_of(x) / (x[0] * x[2]);
}
static double f_b(const double *x, const void *c)
{
	double kt = kt_of(x);
	return isnan(x[1]) ? x[5] : x[3] * f_J(x, c) - kt * kt / x[0];
}
static double f_tc(const double *x, const void *c)
{
	return x[4] * f_J(x, c);
}
static double f_kt(const double *x, const void *c)
{
	(void)c;
	return kt_of(x);
}

/* A friction term whose 95 % interval is wider than +-20 % of its value
 * (or holds 0) is said to be barely determined. The config still gets the
 * estimate (0 where it is negative): writing 0 for an insignificant tau_c
 * made the re-simulation worse (a 512-count log: validation NRMSE 0.9 %
 * with the estimate, 2.4 % with 0). */
static void note_if_barely_determined(hs_ident_result *r, hs_estimate *e, const char *name)
{
	if (!e->determined || 2.0 * e->se <= 0.2 * fabs(e->value))
		return;
	char msg[256];
	snprintf(msg, sizeof msg,
		 "%s: barely determined by this log (%.3g +- %.3g: its 95 %% interval is "
		 "wider than +-20 %%); excite nearer standstill and reversals to pin it down",
		 name, e->value, e->se);
	note(r, msg);
}

static hs_estimate est(double v, double se, const char *how)
{
	return (hs_estimate){.value = v, .se = se, .determined = true, .how = how};
}

/* The speed below which a row is left out: dry friction holds the rotor
 * there and the linear model does not apply (2 % of the peak, or three
 * counts of a 1024-count encoder a step from counts). */
static double speed_floor(double wmax, bool from_counts, double dt_s)
{
	return fmax(0.02 * wmax, from_counts ? 3.0 * HS_TWO_PI / 1024.0 / dt_s : 0.0);
}

static hs_status identify_rows(const hs_log *log, const hs_ident_opts *o, hs_ident_result *r,
			       hs_err *err)
{
	memset(r, 0, sizeof *r);
	size_t first = o->first, count = o->count ? o->count : log->n - o->first;
	if (first + count > log->n || count < 50)
		return hs_fail(err, HS_ERR_INVALID,
			       "identify: %zu rows to fit: too short (at least 50)", count);
	const double dt = log->dt_s;
	const double *V = log->voltage_V + first, *th = log->theta_rad + first;
	const size_t n = count;

	/* excitation: the voltage must vary */
	double vmin = INFINITY, vmax = -INFINITY;
	for (size_t k = 0; k < n; k++) {
		vmin = fmin(vmin, V[k]);
		vmax = fmax(vmax, V[k]);
	}
	if (vmax - vmin < 1e-6 * fmax(fabs(vmax), 1.0))
		return hs_fail(
		    err, HS_ERR_INVALID,
		    "no excitation: the voltage is constant (%g V) over the fitted rows, so only "
		    "the steady state is seen and no time constant; drive it with a varied duty "
		    "(hilsim excite makes PRBS, chirp, multisine and step profiles)",
		    vmin);

	/* speed: the count (angle) difference over one step, which is the exact
	 * average speed of the step; the regression is written for it, so no
	 * filter is applied (one would bias it) */
	double *w = malloc(n * sizeof *w), wmax = 0;
	for (size_t k = 0; k + 1 < n; k++) {
		w[k] = (th[k + 1] - th[k]) / dt;
		wmax = fmax(wmax, fabs(w[k]));
	}
	/* rows where the rotor turns: below this, dry friction holds it and
	 * the linear model does not apply */
	double w_min = speed_floor(wmax, log->from_counts, dt);

	/* ARX on step averages: w[k+1] = a w[k] + bV1 V[k+1] + bV0 V[k] + bs s.
	 * From counts, w[k] and w[k+1] share sample k+1's quantisation error
	 * with opposite signs, which least squares turns into a bias (the pole
	 * came out 19 % fast at 512 cpr, the friction negative): the speed two
	 * steps back, w[k-2], instruments w[k] (instrumental variables, ivq) */
	const bool iv = log->from_counts;
	double *X = malloc(4 * n * sizeof *X), *y = malloc(n * sizeof *y);
	double *Z = iv ? malloc(4 * n * sizeof *Z) : NULL;
	size_t m = 0;
	for (size_t k = iv ? 2 : 0; k + 2 < n; k++) {
		if (fabs(w[k]) < w_min || fabs(w[k + 1]) < w_min || (w[k] > 0) != (w[k + 1] > 0))
			continue;
		if (iv && (fabs(w[k - 2]) < w_min || (w[k - 2] > 0) != (w[k] > 0)))
			continue;
		X[4 * m + 0] = w[k];
		X[4 * m + 1] = V[k + 1];
		X[4 * m + 2] = V[k];
		X[4 * m + 3] = w[k] > 0 ? 1.0 : -1.0;
		if (iv) {
			memcpy(&Z[4 * m], &X[4 * m], 4 * sizeof *Z);
			Z[4 * m + 0] = w[k - 2];
		}
		y[m++] = w[k + 1];
	}
	double beta[6], cov[6][6], rms;
	hs_status st = HS_OK;
	hs_status fit = m < 30 ? HS_ERR_INVALID : fit_rows(X, Z, y, m, 4, beta, cov, &rms);
	free(Z);
	if (fit != HS_OK || !(beta[0] > 0 && beta[0] < 1)) {
		st = hs_fail(
		    err, HS_ERR_INVALID,
		    "cannot identify the mechanical pole: %zu usable rows (the rotor must turn, "
		    "and "
		    "the voltage must move it up and down: steps, PRBS or a chirp well below the "
		    "sample rate; hilsim excite makes these)",
		    m);
		goto out;
	}
	r->rows = m;
	r->p = est(f_p(beta, &dt), delta_se(f_p, beta, 4, cov, &dt), "estimated");
	r->g = est(f_g(beta, &dt), delta_se(f_g, beta, 4, cov, &dt), "estimated");
	r->f = est(f_f(beta, &dt), delta_se(f_f, beta, 4, cov, &dt), "estimated");
	r->fit_nrmse = rms / (wmax > 0 ? wmax : 1);

	/* electrical: V = R i + Ke w + L di/dt, at the sample instants, on
	 * rows away from voltage switches (where w's curvature and di/dt jump) */
	double R = NAN, Ke = NAN, se_R = 0, se_Ke = 0;
	bool unresolved_L = false;
	if (o->fix_L)
		r->L = est(o->fix_L_H, 0, "fixed (datasheet or measured)");
	if (log->current_A) {
		const double *cur = log->current_A + first;
		size_t e = 0;
		const bool fixL = o->fix_L;
		const int me = fixL ? 2 : 3;
		double *Xe = malloc(3 * n * sizeof *Xe), *ye = malloc(n * sizeof *ye);
		/* from counts, the angle difference carries the quantisation
		 * errors of samples k+1 and k-1, and the noise-free current's
		 * difference, nearly a combination of the other two columns
		 * where L/R is much shorter than a step, stood in for the
		 * speed without them: an L = 0 log with a clean current gave
		 * L = 7.9 mH "determined" and R +1.6 %. The speed three steps
		 * back, w[k-3], shares no sample with it and instruments it. */
		double *Ze = iv ? malloc(3 * n * sizeof *Ze) : NULL;
		/* Integrated over the two steps around t_k, with the voltage held:
		 *   L (i[k+1] - i[k-1]) = 2 dt V - R int(i) - Ke (theta[k+1] - theta[k-1])
		 * The angle difference is exact, int(i) is Simpson's rule, so no
		 * derivative is estimated. Divided by 2 dt:
		 *   V = R (i[k-1] + 4 i[k] + i[k+1])/6 + Ke w2 + L (i[k+1] - i[k-1])/(2 dt)
		 * With L given (--fix-L), its term moves to the left-hand side,
		 * where the current's noise is the dependent variable's. */
		for (size_t k = iv ? 4 : 2; k + 2 < n; k++) {
			/* the voltage held from a step before the window too: a switch
			 * at t[k-1] leaves a current transient (L > 0) inside it */
			if (V[k - 2] != V[k] || V[k] != V[k - 1] || V[k + 1] != V[k] ||
			    fabs(w[k]) < w_min || fabs(w[k - 1]) < w_min)
				continue;
			if (iv && (fabs(w[k - 3]) < w_min || (w[k - 3] > 0) != (w[k] > 0)))
				continue;
			const double di = (cur[k + 1] - cur[k - 1]) / (2 * dt);
			double *x = &Xe[(size_t)me * e];
			x[0] = (cur[k - 1] + 4 * cur[k] + cur[k + 1]) / 6;
			x[1] = (th[k + 1] - th[k - 1]) / (2 * dt);
			if (!fixL)
				x[2] = di;
			if (iv) {
				memcpy(&Ze[(size_t)me * e], x, (size_t)me * sizeof *Ze);
				Ze[(size_t)me * e + 1] = w[k - 3];
			}
			ye[e++] = V[k] - (fixL ? o->fix_L_H * di : 0.0);
		}
		double be[6], ce[6][6], rmse;
		bool fitted = e > 30 && fit_rows(Xe, Ze, ye, e, me, be, ce, &rmse) == HS_OK;
		if (fixL) {
			/* r->L is set above */
		} else if (fitted && be[2] > 0 && be[2] > 3 * sqrt(ce[2][2]) &&
			   be[2] / be[0] >= 0.5 * dt) {
			/* resolved: significant, and an electrical time constant L/R
			 * of at least half a sample (noise-free data makes any misfit
			 * "significant", so significance alone is not enough) */
			r->L = est(be[2], sqrt(ce[2][2]), "estimated");
		} else {
			char msg[256];
			snprintf(msg, sizeof msg,
				 "L: not resolvable from this log (estimate %.3g +- %.3g H): the "
				 "electrical "
				 "time constant is too short for a %.3g s sample time; the config "
				 "gets L_H = 0",
				 fitted ? be[2] : NAN, fitted ? sqrt(ce[2][2]) : NAN, dt);
			note(r, msg);
			unresolved_L = true;
			if (fitted && be[2] > 0)
				r->L.value = be[2]; /* not determined: the refinement's start */
		}
		/* an unresolved L stays in the fit as a nuisance term; refit
		 * without it only when the three columns cannot be fitted */
		if (!fitted && !fixL) {
			for (size_t k = 0; k < e; k++) {
				Xe[2 * k + 0] = Xe[3 * k + 0];
				Xe[2 * k + 1] = Xe[3 * k + 1];
				if (iv) {
					Ze[2 * k + 0] = Ze[3 * k + 0];
					Ze[2 * k + 1] = Ze[3 * k + 1];
				}
			}
			fitted = e > 30 && fit_rows(Xe, Ze, ye, e, 2, be, ce, &rmse) == HS_OK;
			if (!fitted) {
				note(r, "R, Ke: the current does not determine them (too few "
					"steady rows)");
			}
		}
		free(Ze);
		free(Xe);
		free(ye);
		if (fitted) {
			R = be[0];
			Ke = be[1];
			se_R = sqrt(ce[0][0]);
			se_Ke = sqrt(ce[1][1]);
			r->used_current = true;
			r->R = est(R, se_R, "estimated from the current");
			r->Ke = est(Ke, se_Ke, "estimated from the current");
			r->Kt = est(Ke, se_Ke, "= Ke (in SI units the two constants are one)");
		}
	} else {
		note(r, "no current_A column: R, Kt, J and b cannot be told apart from voltage and "
			"speed; "
			"only g = Kt/(R J), p = (Kt Ke/R + b)/J and f = tau_c/J are determined");
		/* the refinement needs the current: what is left is first order */
		note(r, "g, p and f come from a first-order model, which takes L/R as far below "
			"the sample time; where it is not they are biased beyond their intervals "
			"(f +74 % on a 24 V motor with L/R = 0.4 ms at 1 kHz, docs/"
			"identification.md): log the current to have L in the fit");
	}
	if (!r->used_current && o->fix_R_ohm > 0) {
		R = o->fix_R_ohm;
		r->R = est(R, 0, "fixed (measured)");
		char msg[256];
		snprintf(msg, sizeof msg,
			 "R fixed at %g ohm; b assumed %g N m s/rad (viscous and electrical "
			 "damping cannot "
			 "be told apart without current); Kt = Ke assumed",
			 R, o->assume_b);
		note(r, msg);
	}
	if (r->used_current) {
		/* Mechanics from the current, whatever L: averaged over two steps
		 * with a triangular weight centred on t[k+1],
		 *   J (w[k+1] - w[k]) / dt = Kt it - b wt - tau_c s,
		 * it = (i[k] + 10 i[k+1] + i[k+2])/12 (the triangle-weighted
		 * mean, exact for a quadratic i),
		 * wt = (w[k] + w[k+1])/2. Rows away from voltage switches (an
		 * L = 0 current jumps with the voltage). */
		const double *cur = log->current_A + first;
		size_t e = 0;
		/* from counts, wt and the speed change share the quantisation
		 * errors of samples k and k+2: w[k-2] instruments wt, as above */
		double *Zm = iv ? malloc(3 * n * sizeof *Zm) : NULL;
		for (size_t k = iv ? 2 : 1; k + 3 < n; k++) {
			/* the voltage held from a step before the window on: with L,
			 * a switch at t[k] leaves a current transient in the window
			 * that the quadratic weighting misreads (b came out +79 %,
			 * tau_c -14 % at 1 kHz with L/R = 75 us) */
			if (V[k - 1] != V[k] || V[k + 1] != V[k] || V[k + 2] != V[k] ||
			    fabs(w[k]) < w_min || fabs(w[k + 1]) < w_min ||
			    (w[k] > 0) != (w[k + 1] > 0))
				continue;
			if (iv && (fabs(w[k - 2]) < w_min || (w[k - 2] > 0) != (w[k] > 0)))
				continue;
			X[3 * e + 0] = (cur[k] + 10 * cur[k + 1] + cur[k + 2]) / 12;
			X[3 * e + 1] = 0.5 * (w[k] + w[k + 1]);
			X[3 * e + 2] = w[k] > 0 ? 1.0 : -1.0;
			if (iv) {
				memcpy(&Zm[3 * e], &X[3 * e], 3 * sizeof *Zm);
				Zm[3 * e + 1] = w[k - 2];
			}
			y[e++] = (w[k + 1] - w[k]) / dt;
		}
		double bm[6], cm[6][6], rmsm;
		hs_status fm = e < 30 ? HS_ERR_INVALID : fit_rows(X, Zm, y, e, 3, bm, cm, &rmsm);
		free(Zm);
		if (fm != HS_OK || !(bm[0] > 0)) {
			st = hs_fail(err, HS_ERR_INVALID,
				     "cannot identify the mechanics from the current: %zu usable "
				     "rows (the speed "
				     "must change while the voltage is held)",
				     e);
			goto out;
		}
		/* Kt = Ke: J = Kt / (Kt/J), b = -(coef) J, tau_c = -(coef) J */
		double kt = r->Kt.value, kj = bm[0];
		double J = kt / kj;
		double se_J = J * sqrt(pow(r->Kt.se / kt, 2) + cm[0][0] / (kj * kj));
		r->J = est(J, se_J, "Kt over the fitted Kt/J");
		r->b = est(-bm[1] * J, fabs(J) * sqrt(cm[1][1] + pow(bm[1] * se_J / J, 2)),
			   "from the current");
		r->tau_c = est(-bm[2] * J, fabs(J) * sqrt(cm[2][2] + pow(bm[2] * se_J / J, 2)),
			       "from the current");
		r->individual = J > 0 && kt > 0 && R > 0;
		if (unresolved_L && J > 0) {
			/* the two steps' rows see the current after its transient:
			 * there, L's share of the voltage, L di/dt with di/dt from
			 * the rotor's acceleration, is a combination of the other
			 * columns; the log fixes R - L Kt Ke / (R J), and the
			 * nuisance L moves R along it by its own estimate */
			char msg[320];
			snprintf(
			    msg, sizeof msg,
			    "R: at this sample rate R cannot be told from L: the log fixes R - "
			    "L Kt Ke/(R J), and each 100 us of L/R moves R by %.2g %% with "
			    "this motor; give the motor's L (datasheet, LCR meter) with "
			    "--fix-L to take its share out",
			    100 * 1e-4 * kt * Ke / (R * J));
			note(r, msg);
		}
		note_if_barely_determined(r, &r->b, "b");
		note_if_barely_determined(r, &r->tau_c, "tau_c");
		if (r->L.determined)
			note(r, "L > 0: g, p and f above come from a first-order fit and are "
				"approximate; the "
				"motor parameters come from the current and are not");
		if (r->b.value < 0) {
			char msg[160];
			snprintf(msg, sizeof msg,
				 "b came out %.3g +- %.3g: negative; the config gets 0", r->b.value,
				 r->b.se);
			note(r, msg);
		}
	} else if (!isnan(R)) {
		/* x = (R, Ke, g, p, f, b_assumed); covariance: independent blocks */
		double x[6] = {R, Ke, r->g.value, r->p.value, r->f.value, o->assume_b};
		double cx[6][6] = {{0}};
		cx[0][0] = se_R * se_R;
		cx[1][1] = se_Ke * se_Ke;
		cx[2][2] = r->g.se * r->g.se;
		cx[3][3] = r->p.se * r->p.se;
		cx[4][4] = r->f.se * r->f.se;
		double xx[6];
		memcpy(xx, x, sizeof xx);
		if (isnan(Ke)) { /* R fixed: Kt from g and p */
			r->Kt = est(f_kt(x, NULL), delta_se(f_kt, x, 5, cx, NULL),
				    "from g and p with R fixed");
			r->Ke = est(r->Kt.value, r->Kt.se, "= Kt");
			r->b = est(o->assume_b, 0, "assumed");
		}
		r->J = est(f_J(x, NULL), delta_se(f_J, x, 5, cx, NULL), "from g and R");
		if (!isnan(Ke))
			r->b =
			    est(f_b(x, NULL), delta_se(f_b, x, 5, cx, NULL), "from p, J, Kt and R");
		r->tau_c = est(f_tc(x, NULL), delta_se(f_tc, x, 5, cx, NULL), "from f and J");
		r->individual = r->J.value > 0 && r->Kt.value > 0 && R > 0;
		if (!isnan(Ke))
			note_if_barely_determined(r, &r->b, "b");
		note_if_barely_determined(r, &r->tau_c, "tau_c");
		if (r->b.value < 0) {
			char msg[160];
			snprintf(msg, sizeof msg,
				 "b came out %.3g +- %.3g: negative; the config gets 0", r->b.value,
				 r->b.se);
			note(r, msg);
		}
	} else if (!log->current_A) {
		note(r, "to write a motor config, log current_A or give --fix-R OHM");
	}
out:
	free(w);
	free(X);
	free(y);
	return st;
}

/* An L the log does not determine, held where the fit held it (the
 * config gets it: not a silent 0). */
static const char L_held[] = "held: not determined";

/* Drops every note line that starts with prefix. */
static void drop_note(hs_ident_result *r, const char *prefix)
{
	char out[sizeof r->notes] = "";
	size_t n = 0;
	for (const char *s = r->notes; *s;) {
		size_t len = strcspn(s, "\n");
		if (strncmp(s, prefix, strlen(prefix)) != 0)
			n += (size_t)snprintf(out + n, sizeof out - n, "%s%.*s", n ? "\n" : "",
					      (int)len, s);
		s += len + (s[len] == '\n');
	}
	memcpy(r->notes, out, sizeof out);
}

/* g, p and f of an output-error vector (R, L, K, J, b, tau_c) */
static double oe_g(const double *x, const void *c)
{
	(void)c;
	return x[HS_OE_K] / (x[HS_OE_R] * x[HS_OE_J]);
}
static double oe_p(const double *x, const void *c)
{
	(void)c;
	return (x[HS_OE_K] * x[HS_OE_K] / x[HS_OE_R] + x[HS_OE_B]) / x[HS_OE_J];
}
static double oe_f(const double *x, const void *c)
{
	(void)c;
	return x[HS_OE_TC] / x[HS_OE_J];
}

/* The rows' speed floor for the refinement, as identify_rows sets it on
 * the (folded) log's step speeds. */
static double oe_w_min(const hs_log *log, unsigned fold)
{
	const double span = fold * log->dt_s;
	double wmax = 0;
	for (size_t k = 0; k + fold < log->n; k += fold)
		wmax = fmax(wmax, fabs(log->theta_rad[k + fold] - log->theta_rad[k]) / span);
	return speed_floor(wmax, log->from_counts, span);
}

/* The refinement from start with L at L_H (held there if fix_L); kept in
 * *best if it is the first to succeed (*st) or fits better: by the
 * likelihood of both channels, the least rms_i rms_w. */
static bool oe_try(const hs_log *log, const hs_oe_opts *oo, const double start[HS_OE_N], double L_H,
		   bool fix_L, hs_oe_result *best, hs_status *st)
{
	double s1[HS_OE_N];
	memcpy(s1, start, sizeof s1);
	s1[HS_OE_L] = L_H;
	hs_oe_opts o1 = *oo;
	o1.fix_L = fix_L;
	hs_oe_result q1;
	hs_err e1;
	if (hs_ident_oe(log, &o1, s1, &q1, &e1) != HS_OK ||
	    (*st == HS_OK && !(q1.rms_current_A * q1.rms_speed_rad_s <
			       best->rms_current_A * best->rms_speed_rad_s)))
		return false;
	*best = q1;
	*st = HS_OK;
	return true;
}

/* The equation-error result r refined by output error on the log's own
 * rows (hs_ident_oe.h); r unchanged, with a note, if that fails. */
static void refine(const hs_log *log, const hs_ident_opts *o, unsigned fold, hs_ident_result *r)
{
	const double L0 = o->fix_L ? o->fix_L_H : r->L.value > 0 ? r->L.value : 0.0;
	const double start[HS_OE_N] = {r->R.value,
				       L0,
				       r->Kt.value,
				       r->J.value,
				       fmax(r->b.value, 0.0),
				       fmax(r->tau_c.value, 0.0)};
	hs_oe_opts oo = {.fold = fold,
			 .first = o->first,
			 .count = o->count ? o->count : log->n - o->first,
			 .w_min_rad_s = oe_w_min(log, fold),
			 .fix_L = o->fix_L,
			 /* five mechanical time constants */
			 .burn_in = (size_t)ceil(5.0 / (r->p.value * log->dt_s))};
	hs_oe_result q;
	hs_err e;
	hs_status st = hs_ident_oe(log, &oo, start, &q, &e);
	/* L from more than one start: where L/R is near or below the sample
	 * time the cost is flat in L along R - L Kt Ke/(R J) and the descent
	 * can stop at L = 0 (a 12 V, L/R = 75 us motor at 1 kHz from counts:
	 * current residual 3.6e-4 A there, 7.5e-6 A at L/R = 0.1 ms). */
	const double L_starts[] = {0.1 * r->R.value * log->dt_s, 0.5 * r->R.value * log->dt_s};
	for (size_t k = 0; !o->fix_L && k < sizeof L_starts / sizeof L_starts[0]; k++)
		oe_try(log, &oo, start, L_starts[k], false, &q, &st);
	/* and the quasi-static model, L = 0 exactly: its current follows the
	 * row's own voltage at once, which no L > 0 does (a log made with
	 * L = 0: the refit at L/R = dt/10 missed every switch's row) */
	const bool quasi_static =
	    !o->fix_L && oe_try(log, &oo, st == HS_OK ? q.p : start, 0.0, true, &q, &st);
	if (st) {
		char msg[sizeof e.msg + 160];
		snprintf(msg, sizeof msg,
			 "the output-error refinement failed (%s): the parameters above are the "
			 "equation-error fit's, whose intervals do not cover its bias",
			 e.msg);
		note(r, msg);
		return;
	}
	const double se_L = sqrt(fmax(q.cov[HS_OE_L][HS_OE_L], 0));
	const bool L_known =
	    o->fix_L || (!quasi_static && q.p[HS_OE_L] > 0 && 1.96 * se_L <= 0.2 * q.p[HS_OE_L]);
	char lmsg[sizeof e.msg + 400] = "";
	if (quasi_static) {
		snprintf(lmsg, sizeof lmsg,
			 "L: not determined by this log: the quasi-static model (L = 0, the "
			 "current following each row's voltage at once) fits it better than any "
			 "L > 0, so the fit and the config take L_H = 0; give the motor's L with "
			 "--fix-L where the datasheet has it");
	} else if (!L_known) {
		/* The log cannot pin L: hold it at its estimate, or where that is
		 * shorter at L/R = dt/10, whose transient (e^-10 of a step) no
		 * sample sees. Not 0: the quasi-static model's current jumps
		 * with the voltage at the row's own instant, where any L > 0
		 * leaves the sample on the old voltage's side (a 12 V, L/R =
		 * 75 us motor at 1 kHz: R +7 % and J -7 % refitted at L = 0). */
		const double L_hold = fmax(q.p[HS_OE_L], 0.1 * q.p[HS_OE_R] * log->dt_s);
		snprintf(
		    lmsg, sizeof lmsg,
		    "L: not determined by this log (%.3g +- %.3g H: its 95 %% interval is "
		    "wider than +-20 %%); the fit and the config hold it at %.3g H, L/R = "
		    "%.3g s, which a %.3g s sample time cannot tell from any shorter one; give "
		    "the motor's L with --fix-L where the datasheet has it",
		    q.p[HS_OE_L], se_L, L_hold, L_hold / q.p[HS_OE_R], log->dt_s);
		double s0[HS_OE_N];
		memcpy(s0, q.p, sizeof s0);
		s0[HS_OE_L] = L_hold;
		oo.fix_L = true;
		hs_oe_result q0;
		if (hs_ident_oe(log, &oo, s0, &q0, &e) == HS_OK)
			q = q0;
		else
			snprintf(
			    lmsg, sizeof lmsg,
			    "L: not determined by this log (%.3g +- %.3g H), and the refit "
			    "with L held at %.3g H failed (%s): the config gets the fit's value",
			    q.p[HS_OE_L], se_L, L_hold, e.msg);
	}
	static const char *const superseded[] = {"L: not resolvable", "R: at this sample rate",
						 "L > 0: g, p and f", "b: barely",
						 "tau_c: barely",     "b came out"};
	for (size_t k = 0; k < sizeof superseded / sizeof superseded[0]; k++)
		drop_note(r, superseded[k]);
	const char *how = "output error: the log re-simulated";
	double se[HS_OE_N];
	for (int j = 0; j < HS_OE_N; j++)
		se[j] = sqrt(fmax(q.cov[j][j], 0));
	r->R = est(q.p[HS_OE_R], se[HS_OE_R], how);
	r->Kt = est(q.p[HS_OE_K], se[HS_OE_K], "= Ke (in SI units the two constants are one)");
	r->Ke = est(q.p[HS_OE_K], se[HS_OE_K], how);
	r->J = est(q.p[HS_OE_J], se[HS_OE_J], how);
	r->b = est(q.p[HS_OE_B], se[HS_OE_B], how);
	r->tau_c = est(q.p[HS_OE_TC], se[HS_OE_TC], how);
	if (o->fix_L)
		r->L = est(o->fix_L_H, 0, "fixed (datasheet or measured)");
	else if (L_known)
		r->L = est(q.p[HS_OE_L], se[HS_OE_L], how);
	else /* not determined: held (the note says at what) */
		r->L = (hs_estimate){.value = q.p[HS_OE_L], .how = L_held};
	const char *from = "from R, Kt, J, b and tau_c";
	r->g = est(oe_g(q.p, NULL), delta_se(oe_g, q.p, HS_OE_N, q.cov, NULL), from);
	r->p = est(oe_p(q.p, NULL), delta_se(oe_p, q.p, HS_OE_N, q.cov, NULL), from);
	r->f = est(oe_f(q.p, NULL), delta_se(oe_f, q.p, HS_OE_N, q.cov, NULL), from);
	if (lmsg[0])
		note(r, lmsg);
	note_if_barely_determined(r, &r->b, "b");
	note_if_barely_determined(r, &r->tau_c, "tau_c");
	char msg[400];
	/* the compared rows' span in mechanical time constants: the intervals
	 * come from the residuals' correlation over about two of them, which
	 * a short log estimates poorly (bench/ident_coverage.sh, docs/
	 * identification.md: 33-39 of 40 intervals held the truth at 18) */
	const double tau_m_s = 1.0 / r->p.value, spans = (double)q.rows * log->dt_s / tau_m_s;
	if (spans < 30) {
		snprintf(msg, sizeof msg,
			 "the compared rows span %.0f mechanical time constants (1/p = %.3g s): "
			 "intervals from fewer than 30 are optimistic; log longer (about %.2g s "
			 "with the default --split 0.7)",
			 spans, tau_m_s, 30.0 * tau_m_s / 0.7 + 5.0 * tau_m_s);
		note(r, msg);
	}
	if (q.p[HS_OE_B] == 0 || q.p[HS_OE_TC] == 0) {
		snprintf(msg, sizeof msg,
			 "%s at its bound 0: the fit keeps friction non-negative, so its interval "
			 "is the curvature's there, not a coverage",
			 q.p[HS_OE_B] == 0 ? "b" : "tau_c");
		note(r, msg);
	}
	snprintf(msg, sizeof msg,
		 "refined by output error: the plant re-simulated from rest, %zu of the fitted "
		 "rows compared (from %.3g s on, five mechanical time constants), residual RMS "
		 "%.3g A and %.3g rad/s; intervals from a Newey-West sandwich over their "
		 "correlation (docs/identification.md)",
		 q.rows, (double)oo.burn_in * log->dt_s, q.rms_current_A, q.rms_speed_rad_s);
	note(r, msg);
}

hs_status hs_identify(const hs_log *log, const hs_ident_opts *o, hs_ident_result *r, hs_err *err)
{
	const unsigned fold = counts_fold(log, o->cpr);
	if (fold == 1) {
		hs_status st = identify_rows(log, o, r, err);
		if (st == HS_OK && r->used_current && r->individual)
			refine(log, o, 1, r);
		return st;
	}
	hs_log f;
	hs_status st = log_fold(log, fold, &f, err);
	if (st) {
		memset(r, 0, sizeof *r);
		return st;
	}
	hs_ident_opts of = *o;
	of.first = o->first / fold;
	of.count = o->count / fold;
	st = identify_rows(&f, &of, r, err);
	if (st == HS_OK && r->used_current && r->individual)
		refine(log, o, fold, r);
	if (st == HS_OK) {
		char msg[200];
		snprintf(msg, sizeof msg,
			 "the counts change by fewer than 40 a step (90th percentile): folded to "
			 "one row in %u (dt %g s), each with the mean voltage of its %u rows, for "
			 "the fit and its validation",
			 fold, f.dt_s, fold);
		note(r, msg);
	}
	hs_log_free(&f);
	return st;
}

hs_status hs_ident_params(const hs_ident_result *r, const hs_ident_opts *o, hs_motor_params *mp,
			  hs_err *err)
{
	if (!(o->vbat_V > 0) || o->cpr == 0)
		return hs_fail(err, HS_ERR_INVALID,
			       "the config needs %s, which the log does not give: %s",
			       !(o->vbat_V > 0) ? "Vbat_V" : "the encoder's cpr",
			       !(o->vbat_V > 0) ? "give --vbat V (or log duty beside voltage_V)"
						: "give --cpr N");
	if (!r->individual)
		return hs_fail(
		    err, HS_ERR_INVALID, "the individual parameters are not determined (%s)",
		    r->used_current ? "the fit failed" : "log current_A, or give --fix-R OHM");
	hs_motor_params_defaults(mp);
	mp->R_ohm = r->R.value;
	mp->L_H = r->L.determined || r->L.how == L_held ? r->L.value : 0.0;
	mp->Kt_Nm_per_A = r->Kt.value;
	mp->Ke_V_s_per_rad = r->Ke.value;
	mp->Vbat_V = o->vbat_V;
	mp->J_kg_m2 = r->J.value;
	mp->b_Nm_s_per_rad = r->b.value > 0 ? r->b.value : 0.0;
	mp->tau_coulomb_Nm = r->tau_c.value > 0 ? r->tau_c.value : 0.0;
	mp->cpr = o->cpr;
	return hs_motor_params_validate(mp, err);
}

static double validate_rows(const hs_log *log, const hs_motor_params *mp, size_t first,
			    size_t count, FILE *csv)
{
	hs_plant *pl;
	hs_err e;
	if (hs_plant_new(1, &pl, &e) ||
	    hs_plant_configure(pl, 0, mp, HS_SOLVER_ZOH, log->dt_s, false, &e))
		return NAN;
	double *ws = malloc(log->n * sizeof *ws);
	if (!ws) {
		hs_plant_free(pl);
		return NAN;
	}
	double th_prev = 0;
	for (size_t k = 0; k < log->n; k++) {
		double duty = log->voltage_V[k] / mp->Vbat_V;
		hs_plant_step(pl, &duty, NULL, NULL);
		double th = hs_plant_theta_rad(pl, 0);
		ws[k] = (th - th_prev) / log->dt_s; /* the step's average speed */
		th_prev = th;
	}
	double se = 0, lo = INFINITY, hi = -INFINITY;
	size_t n = 0;
	for (size_t k = first; k < first + count && k + 1 < log->n; k++) {
		double wm = (log->theta_rad[k + 1] - log->theta_rad[k]) / log->dt_s;
		se += (ws[k] - wm) * (ws[k] - wm);
		lo = fmin(lo, wm);
		hi = fmax(hi, wm);
		n++;
	}
	if (csv) {
		fprintf(csv, "t_s,voltage_V,measured_rad_s,model_rad_s,validated\n");
		for (size_t k = 0; k + 1 < log->n; k++)
			fprintf(csv, "%.9g,%.9g,%.9g,%.9g,%d\n", (double)k * log->dt_s,
				log->voltage_V[k],
				(log->theta_rad[k + 1] - log->theta_rad[k]) / log->dt_s, ws[k],
				k >= first && k < first + count);
	}
	free(ws);
	hs_plant_free(pl);
	return n && hi > lo ? sqrt(se / (double)n) / (hi - lo) : NAN;
}

double hs_ident_validate_csv(const hs_log *log, const hs_motor_params *mp, size_t first,
			     size_t count, FILE *csv)
{
	const unsigned fold = counts_fold(log, mp->cpr);
	if (fold == 1)
		return validate_rows(log, mp, first, count, csv);
	hs_log f;
	hs_err e;
	if (log_fold(log, fold, &f, &e))
		return NAN;
	const double nrmse = validate_rows(&f, mp, first / fold, count / fold, csv);
	hs_log_free(&f);
	return nrmse;
}

double hs_ident_validate(const hs_log *log, const hs_motor_params *mp, size_t first, size_t count)
{
	return hs_ident_validate_csv(log, mp, first, count, NULL);
}
