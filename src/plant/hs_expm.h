/* Matrix exponential of a small dense matrix (internal to the plant). */
#ifndef HS_EXPM_H
#define HS_EXPM_H

#include "hilsim/status.h"

#define HS_EXPM_MAX 6

/* out = exp(m), both n x n row-major, n <= HS_EXPM_MAX. Scaling and
 * squaring with a Taylor series: the matrix is halved until its 1-norm is
 * at most 1/4, so 20 terms leave a truncation error far below one ulp, then
 * squared back. Total: a matrix whose norm is not finite, or so large that
 * the squarings would not fit, gives HS_ERR_INVALID (out untouched), never
 * undefined behaviour. Init time only. */
hs_status hs_expm(int n, const double *m, double *out);

#endif
