/* Output-error refinement of an identified motor: R, L, K (= Kt = Ke), J,
 * b and tau_c fitted to a log's current and step-average speed by
 * re-simulating the plant (its exact zoh step) from rest over the log.
 * The equation-error fit (hs_ident.c) gives the start; its regressors
 * carry the current's noise, the counts' quantisation and, where L/R is
 * near the sample time, a transient its quadrature misreads, all of which
 * bias it. Here the noise is in the outputs only.
 *
 * Levenberg-Marquardt on a central-difference Jacobian, each channel
 * weighted by its own residual RMS. The covariance is a sandwich with a
 * Newey-West (Bartlett) middle over a few mechanical time constants, so
 * residuals correlated by model error or by differenced counts widen the
 * intervals rather than being taken for white noise. */
#ifndef HS_IDENT_OE_H
#define HS_IDENT_OE_H

#include <stdbool.h>
#include <stddef.h>

#include "hilsim/ident.h"

enum { HS_OE_R, HS_OE_L, HS_OE_K, HS_OE_J, HS_OE_B, HS_OE_TC, HS_OE_N };

typedef struct hs_oe_opts {
	unsigned fold;       /* a speed sample spans fold rows (hs_identify's folding) */
	size_t first, count; /* the rows whose residuals count, in the log's rows */
	double w_min_rad_s;  /* rows turning slower than this are left out */
	size_t burn_in;      /* and the rows before this one: the start from rest,
			      * where a friction the model lacks (static, Stribeck)
			      * leaves an offset that decays with 1/p */
	bool fix_L;          /* L held at start[HS_OE_L] */
} hs_oe_opts;

typedef struct hs_oe_result {
	double p[HS_OE_N];                     /* R, L, K, J, b, tau_c */
	double cov[HS_OE_N][HS_OE_N];          /* their covariance (0 rows/columns for a fixed L) */
	double rms_current_A, rms_speed_rad_s; /* the residuals' RMS at the optimum */
	size_t rows;                           /* residual rows used */
} hs_oe_result;

/* Refines start (R, L, K, J, b, tau_c, all >= 0, R, K, J > 0) on log,
 * which must carry current_A. HS_ERR_INVALID when the plant cannot take a
 * parameter set, too few rows turn, or the fit does not improve on start. */
hs_status hs_ident_oe(const hs_log *log, const hs_oe_opts *o, const double start[HS_OE_N],
		      hs_oe_result *out, hs_err *err);

#endif
