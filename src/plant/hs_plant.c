/* The bank of motor axes. Structure of arrays, so that one step over many
 * axes is a straight loop of multiply-adds the compiler can vectorise. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hilsim/encoder.h"
#include "hilsim/plant.h"

#define TWO_PI 6.283185307179586476925286766559

/* Per-axis double arrays: coefficients, parameters, then state. */
#define HS_PLANT_DOUBLES(X)                                                                \
	X(a00) X(a01) X(a10) X(a11) X(a20) X(a21) X(b00) X(b01) X(b10) X(b11) X(b20) X(b21) \
	X(sa) X(sb) X(cis) X(civ) X(ciw) X(kt) X(tc) X(inv_gear) X(vbat) X(dmin) X(cprd)     \
	X(i) X(w) X(frac) X(last_v) X(last_i) X(zero)

/* Per-axis 64-bit integer arrays. */
#define HS_PLANT_INTS(X) X(rev) X(count) X(maxdelta) X(cpr) X(bits) X(flags) \
	X(n_nan) X(n_clamp) X(n_sat) X(n_nonfinite)

struct hs_plant {
	size_t n;
	uint64_t steps;
	double dt_s; /* shared by all axes; 0 until the first configure */
#define DECL(f) double *f;
	HS_PLANT_DOUBLES(DECL)
#undef DECL
#define DECL(f) int64_t *f;
	HS_PLANT_INTS(DECL)
#undef DECL
};

hs_status hs_plant_new(size_t n_axes, hs_plant **out, hs_err *err)
{
	*out = NULL;
	if (n_axes == 0 || n_axes > (1u << 24))
		return hs_fail(err, HS_ERR_INVALID, "axes = %zu: must be 1..%u", n_axes, 1u << 24);
	hs_plant *p = calloc(1, sizeof *p);
	if (!p)
		goto nomem;
	p->n = n_axes;
#define ALLOC(f) if (!(p->f = calloc(n_axes, sizeof *p->f))) goto nomem;
	HS_PLANT_DOUBLES(ALLOC)
	HS_PLANT_INTS(ALLOC)
#undef ALLOC
	*out = p;
	return HS_OK;
nomem:
	hs_plant_free(p);
	return hs_fail(err, HS_ERR_NOMEM, "out of memory for %zu axes", n_axes);
}

void hs_plant_free(hs_plant *p)
{
	if (!p)
		return;
#define FREE(f) free(p->f);
	HS_PLANT_DOUBLES(FREE)
	HS_PLANT_INTS(FREE)
#undef FREE
	free(p);
}

size_t hs_plant_axes(const hs_plant *p)
{
	return p->n;
}

hs_status hs_plant_configure(hs_plant *p, size_t axis, const hs_motor_params *mp, hs_solver s,
			     double dt_s, bool force, hs_err *err)
{
	if (axis >= p->n)
		return hs_fail(err, HS_ERR_INVALID, "axis %zu: bank has %zu axes", axis, p->n);
	if (p->dt_s != 0.0 && dt_s != p->dt_s)
		return hs_fail(err, HS_ERR_INVALID, "axis %zu: dt = %g s differs from the bank's %g s",
			       axis, dt_s, p->dt_s);
	hs_discrete d;
	hs_status st = hs_discretize(mp, s, dt_s, force, &d, err);
	if (st)
		return st;
	size_t k = axis;
	p->dt_s = dt_s;
	p->a00[k] = d.a[0][0], p->a01[k] = d.a[0][1], p->a10[k] = d.a[1][0];
	p->a11[k] = d.a[1][1], p->a20[k] = d.a[2][0], p->a21[k] = d.a[2][1];
	p->b00[k] = d.b[0][0], p->b01[k] = d.b[0][1], p->b10[k] = d.b[1][0];
	p->b11[k] = d.b[1][1], p->b20[k] = d.b[2][0], p->b21[k] = d.b[2][1];
	p->sa[k] = d.stuck_a, p->sb[k] = d.stuck_b;
	p->cis[k] = d.i_state, p->civ[k] = d.i_V, p->ciw[k] = d.i_omega;
	p->kt[k] = mp->Kt_Nm_per_A;
	p->tc[k] = mp->tau_coulomb_Nm;
	p->inv_gear[k] = 1.0 / mp->gear_ratio;
	p->vbat[k] = mp->Vbat_V;
	p->dmin[k] = mp->duty_mode == HS_DUTY_BIPOLAR ? -1.0 : 0.0;
	p->cpr[k] = mp->cpr;
	p->cprd[k] = (double)mp->cpr;
	p->bits[k] = mp->counter_bits;
	p->maxdelta[k] = hs_encoder_max_delta(mp->counter_bits);
	p->i[k] = p->w[k] = p->frac[k] = p->last_v[k] = p->last_i[k] = 0.0;
	p->rev[k] = p->count[k] = p->flags[k] = 0;
	p->n_nan[k] = p->n_clamp[k] = p->n_sat[k] = p->n_nonfinite[k] = 0;
	p->steps = 0;
	return HS_OK;
}

void hs_plant_set_vbat(hs_plant *p, size_t axis, double vbat_V)
{
	/* A non-finite or negative supply would poison the state: hold 0 V. */
	p->vbat[axis] = isfinite(vbat_V) && vbat_V > 0.0 ? vbat_V : 0.0;
}

static inline double sign_or(double x, double if_zero)
{
	return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : if_zero);
}

/* One step of axes [first, first+count). want_pre is a compile-time
 * constant at each call site, so the sample stores vanish when unused. */
static inline __attribute__((always_inline)) void
step_kernel(hs_plant *p, size_t first, size_t count, const double *restrict duty,
	    const double *restrict load, hs_axis_sample *restrict pre, const bool want_pre)
{
	for (size_t j = 0; j < count; j++) {
		const size_t k = first + j;
		double d = duty[j];
		const bool d_bad = !isfinite(d);
		d = d_bad ? 0.0 : d;
		const double lo = p->dmin[k];
		const bool d_clamp = (d < lo) | (d > 1.0);
		d = d < lo ? lo : (d > 1.0 ? 1.0 : d);
		p->n_nan[k] += d_bad;
		p->n_clamp[k] += d_clamp;

		const double V = d * p->vbat[k];
		const double tl = load[j] * p->inv_gear[k];
		const double i0 = p->i[k], w0 = p->w[k], fr = p->tc[k];

		/* Net drive torque with the rotor still, at both ends of the step
		 * (the current is first order then, so these are its extremes). */
		const double ic0 = p->cis[k] * i0 + p->civ[k] * V;
		const double is1 = p->sa[k] * i0 + p->sb[k] * V;
		const double drive0 = p->kt[k] * ic0 - tl;
		const double drive1 = p->kt[k] * (p->cis[k] * is1 + p->civ[k] * V) - tl;
		const bool stuck = (w0 == 0.0) & (fr > 0.0) & (fabs(drive0) <= fr) & (fabs(drive1) <= fr);
		const double breakaway = fabs(drive1) > fr ? drive1 : drive0;
		const double sgn = sign_or(w0, sign_or(breakaway, 0.0));
		const double te = tl + fr * sgn;

		double i1 = p->a00[k] * i0 + p->a01[k] * w0 + p->b00[k] * V + p->b01[k] * te;
		double w1 = p->a10[k] * i0 + p->a11[k] * w0 + p->b10[k] * V + p->b11[k] * te;
		double dth = p->a20[k] * i0 + p->a21[k] * w0 + p->b20[k] * V + p->b21[k] * te;
		i1 = stuck ? is1 : i1;
		w1 = stuck ? 0.0 : w1;
		dth = stuck ? 0.0 : dth;
		/* Friction cannot reverse the motion: a speed that would cross
		 * zero within the step stops at zero (and sticks next step), and
		 * the angle does not step backwards either. */
		w1 = (fr > 0.0) & (w1 * sgn < 0.0) ? 0.0 : w1;
		dth = (fr > 0.0) & (dth * sgn < 0.0) ? 0.0 : dth;

		/* Beyond these the numbers mean nothing (and an angle step past
		 * 2^63 counts could not be held); fabs(NaN) < x is false. */
		const bool finite = (fabs(i1) < 1e9) & (fabs(w1) < 1e9) & (fabs(dth) < 1e9);
		p->n_nonfinite[k] += !finite;
		p->flags[k] |= finite ? 0 : HS_AXIS_FAULT_NONFINITE;
		i1 = finite ? i1 : i0;
		w1 = finite ? w1 : w0;
		dth = finite ? dth : 0.0;

		if (want_pre) {
			pre[j].duty = d;
			pre[j].voltage_V = V;
			pre[j].current_A = ic0 + p->ciw[k] * w0;
			pre[j].torque_Nm = p->kt[k] * pre[j].current_A;
			pre[j].omega_rad_s = w0;
			pre[j].theta_rad = ((double)p->rev[k] + p->frac[k]) * TWO_PI;
			pre[j].count = hs_encoder_wrap(p->count[k], (unsigned)p->bits[k]);
		}

		/* Whole revolutions in an integer, the fraction in [0, 1): the
		 * angle keeps full resolution however long the run. */
		double f = p->frac[k] + dth;
		double fl = floor(f);
		int64_t rev = p->rev[k] + (int64_t)fl;
		f -= fl;
		const bool wrap = f >= 1.0; /* f = -tiny rounds to 1.0 */
		f -= wrap ? 1.0 : 0.0;
		rev += wrap;
		const int64_t c = rev * p->cpr[k] + (int64_t)floor(f * p->cprd[k]);
		const int64_t dc = c - p->count[k];
		const bool sat = (dc > p->maxdelta[k]) | (dc < -p->maxdelta[k]);
		p->n_sat[k] += sat;
		p->flags[k] = (p->flags[k] & ~(int64_t)HS_AXIS_ENC_SATURATED) |
			      (sat ? HS_AXIS_ENC_SATURATED : 0);

		p->i[k] = i1;
		p->w[k] = w1;
		p->frac[k] = f;
		p->rev[k] = rev;
		p->count[k] = c;
		p->last_v[k] = V;
		p->last_i[k] = p->cis[k] * i1 + p->civ[k] * V + p->ciw[k] * w1;
	}
}

void hs_plant_step_range(hs_plant *p, size_t first, size_t count, const double *duty,
			 const double *load_Nm, hs_axis_sample *pre)
{
	const double *load = load_Nm ? load_Nm : p->zero + first;
	if (pre)
		step_kernel(p, first, count, duty, load, pre, true);
	else
		step_kernel(p, first, count, duty, load, NULL, false);
}

void hs_plant_step(hs_plant *p, const double *duty, const double *load_Nm, hs_axis_sample *pre)
{
	hs_plant_step_range(p, 0, p->n, duty, load_Nm, pre);
	p->steps++;
}

void hs_plant_sensor(const hs_plant *p, size_t k, hs_axis_sensor *out)
{
	out->count = hs_encoder_wrap(p->count[k], (unsigned)p->bits[k]);
	out->ab = hs_encoder_ab(p->count[k]);
	out->index = hs_encoder_index(p->count[k], (uint32_t)p->cpr[k]);
	out->omega_rad_s = p->w[k];
	out->current_A = p->last_i[k];
	out->voltage_V = p->last_v[k];
	out->flags = (unsigned)p->flags[k];
}

int64_t hs_plant_count_raw(const hs_plant *p, size_t axis)
{
	return p->count[axis];
}

double hs_plant_theta_rad(const hs_plant *p, size_t axis)
{
	return ((double)p->rev[axis] + p->frac[axis]) * TWO_PI;
}

void hs_plant_counters(const hs_plant *p, size_t k, hs_axis_counters *out)
{
	out->duty_nan = (uint64_t)p->n_nan[k];
	out->duty_clamped = (uint64_t)p->n_clamp[k];
	out->enc_saturated = (uint64_t)p->n_sat[k];
	out->nonfinite_steps = (uint64_t)p->n_nonfinite[k];
}

uint64_t hs_plant_steps(const hs_plant *p)
{
	return p->steps;
}
