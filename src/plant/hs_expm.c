/* Matrix exponential by scaling and squaring (Moler & Van Loan, method 3). */
#include <math.h>
#include <string.h>

#include "hs_expm.h"

static void matmul(int n, const double *a, const double *b, double *out)
{
	for (int r = 0; r < n; r++)
		for (int c = 0; c < n; c++) {
			double s = 0.0;
			for (int k = 0; k < n; k++)
				s += a[r * n + k] * b[k * n + c];
			out[r * n + c] = s;
		}
}

hs_status hs_expm(int n, const double *m, double *out)
{
	double norm = 0.0;
	for (int c = 0; c < n; c++) {
		double col = 0.0;
		for (int r = 0; r < n; r++)
			col += fabs(m[r * n + c]);
		norm = fmax(norm, col);
	}
	/* a norm over 2^1000 cannot be scaled down in a sane number of squarings */
	if (!isfinite(norm) || norm > 0x1p1000)
		return HS_ERR_INVALID;
	int squarings = 0;
	if (norm > 0.25)
		squarings = (int)ceil(log2(norm / 0.25));
	double scale = ldexp(1.0, -squarings);

	double x[HS_EXPM_MAX * HS_EXPM_MAX], term[HS_EXPM_MAX * HS_EXPM_MAX];
	double tmp[HS_EXPM_MAX * HS_EXPM_MAX];
	for (int k = 0; k < n * n; k++)
		x[k] = m[k] * scale;

	/* out = sum_{k=0}^{20} x^k / k!, built term by term. */
	memset(out, 0, sizeof(double) * (size_t)(n * n));
	memset(term, 0, sizeof(double) * (size_t)(n * n));
	for (int k = 0; k < n; k++)
		out[k * n + k] = term[k * n + k] = 1.0;
	for (int k = 1; k <= 20; k++) {
		matmul(n, term, x, tmp);
		for (int j = 0; j < n * n; j++) {
			term[j] = tmp[j] / k;
			out[j] += term[j];
		}
	}
	for (int s = 0; s < squarings; s++) {
		matmul(n, out, out, tmp);
		memcpy(out, tmp, sizeof(double) * (size_t)(n * n));
	}
	for (int k = 0; k < n * n; k++)
		if (!isfinite(out[k]))
			return HS_ERR_INVALID;
	return HS_OK;
}
