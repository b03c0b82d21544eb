/* Matrix exponential of a small dense matrix (internal to the plant). */
#ifndef HS_EXPM_H
#define HS_EXPM_H

#define HS_EXPM_MAX 6

/* out = exp(m), both n x n row-major, n <= HS_EXPM_MAX. Scaling and
 * squaring with a Taylor series: the matrix is halved until its 1-norm is
 * at most 1/4, so 20 terms leave a truncation error far below one ulp, then
 * squared back. Init time only. */
void hs_expm(int n, const double *m, double *out);

#endif
