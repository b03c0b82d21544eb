/* The power stage, exactly per segment (see hs_driver.h). */
#include "hs_driver.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "hilsim/units.h"

#define SEG_MAX    12 /* mode segments in one interval, at most */
#define ROOT_ITERS 60

hs_status hs_drv_init(hs_drv *d, const hs_motor_params *mp, double dt_s, hs_err *err)
{
	*d = (hs_drv){.on = hs_motor_has_driver(mp)};
	if (!d->on)
		return HS_OK;
	d->drive = mp->drive;
	d->zero = mp->zero_duty;
	d->resolve = mp->resolve;
	d->T_pwm_s = mp->pwm_hz > 0.0 ? 1.0 / mp->pwm_hz : 0.0;
	d->td_s = mp->dead_time_s;
	d->Vd_V = mp->V_diode_V;
	d->ilim_A = mp->current_limit_A;
	if (d->resolve == HS_RESOLVE_SWITCHING) {
		double n = dt_s * mp->pwm_hz, r = round(n);
		if (!(r >= 1.0 && fabs(n - r) <= 1e-9 * r && r <= 1e6))
			return hs_fail(err, HS_ERR_INVALID,
				       "pwm_hz = %g: resolve = switching needs a whole number of "
				       "PWM periods a step (1 to 1e6); dt = %g s holds %.6g",
				       mp->pwm_hz, dt_s, n);
		d->n_pwm = (unsigned)r;
		d->T_pwm_s = dt_s / r; /* the step is exactly n_pwm periods */
	}
	d->sample_s = mp->sample_point * d->T_pwm_s;
	return HS_OK;
}

/* A bridge holding v whatever the current's sign. */
static hs_drv_src fixed(double v)
{
	return (hs_drv_src){v, v};
}

unsigned hs_drv_period(const hs_drv *d, double dc, double vbat, double len_s[HS_DRV_MAX_IV],
		       hs_drv_src src[HS_DRV_MAX_IV], int drives[HS_DRV_MAX_IV])
{
	const double T = d->T_pwm_s > 0.0 ? d->T_pwm_s : 1.0, Vd = d->Vd_V;
	hs_drv_src hi, lo, dead;
	int dhi, dlo;
	double a; /* the high state's share of the period */
	if (d->drive == HS_DRIVE_LOCKED_ANTIPHASE) {
		/* both legs switch: +Vbat high, -Vbat low; in the dead time both
		 * legs' diodes carry the current against the supply */
		hi = fixed(vbat), lo = fixed(-vbat);
		dead = (hs_drv_src){-(vbat + 2.0 * Vd), vbat + 2.0 * Vd};
		dhi = 1, dlo = -1;
		a = dc;
	} else {
		if (dc == 0.0) { /* no switching: shorted, or the bridge off */
			len_s[0] = T, drives[0] = 0;
			src[0] = d->zero == HS_ZERO_DUTY_COAST
				     ? (hs_drv_src){-(vbat + 2.0 * Vd), vbat + 2.0 * Vd}
				     : fixed(0.0);
			return 1;
		}
		/* one leg switches, the other holds its low side on; in the dead
		 * time the switching leg's diode carries the current: its low
		 * one (i > 0) or its high one (i < 0) for dc > 0, mirrored below */
		const double s = dc > 0.0 ? 1.0 : -1.0;
		hi = fixed(s * vbat), lo = fixed(0.0);
		dead = s > 0.0 ? (hs_drv_src){-Vd, vbat + Vd} : (hs_drv_src){-(vbat + Vd), Vd};
		dhi = s > 0.0 ? 1 : -1, dlo = 0;
		a = fabs(dc);
	}
	if (a >= 1.0 || a <= 0.0) { /* no edges: one state the whole period */
		len_s[0] = T;
		src[0] = a >= 1.0 ? hi : lo;
		drives[0] = a >= 1.0 ? dhi : dlo;
		return 1;
	}
	/* Centre-aligned: low, dead, high, dead, low; each switch's on time
	 * loses the dead time at its turn-on edge (a pulse shorter than it
	 * vanishes), split evenly about the edges. */
	const double H = fmax(a * T - d->td_s, 0.0), L = fmax((1.0 - a) * T - d->td_s, 0.0);
	const double D = T - H - L;
	const double lens[5] = {L / 2.0, D / 2.0, H, D / 2.0, L / 2.0};
	const hs_drv_src s5[5] = {lo, dead, hi, dead, lo};
	const int d5[5] = {dlo, 0, dhi, 0, dlo};
	unsigned n = 0;
	for (unsigned k = 0; k < 5; k++)
		if (lens[k] > 0.0) {
			len_s[n] = lens[k], src[n] = s5[k], drives[n] = d5[k];
			n++;
		}
	return n;
}

/* ---- one interval: a bridge held, the motion exact ---- */

/* Conduction modes: a voltage acting (+1: i > 0 under Vp, -1: i < 0 under
 * Vn), the current held at 0 (0) or at the limit (+2, -2). Mechanical
 * modes: slipping (+1, -1) or held at rest (0). */
typedef struct ivx {
	double i, w, th; /* th: the angle advanced in the step, rad */
	int c, s;
} ivx;

typedef struct ivctx {
	hs_drv *d; /* its matrix cache */
	const hs_seg_model *m;
	const hs_drv_mech *mc;
	hs_drv_src src;
	double ilim;   /* INFINITY: none */
	int limdir;    /* bit 0: limit i > 0, bit 1: limit i < 0 */
	bool chop;     /* the limit ends the interval (switching) instead of holding */
	double v_int;  /* integral of the terminal voltage, V s */
	double i2_int; /* integral of the current's square, A^2 s */
} ivctx;

enum {
	EV_I_ZERO,
	EV_I_LIM,
	EV_REL_LIM,
	EV_REL_ZERO_P,
	EV_REL_ZERO_N,
	EV_W_ZERO,
	EV_BRK_P,
	EV_BRK_N
};

static double held_current(const ivctx *c, int mode)
{
	return mode == 0 ? 0.0 : (mode > 0 ? c->ilim : -c->ilim);
}

/* (e^z - 1 - z) / z^2, also for small |z| */
static double phi2(double z)
{
	if (fabs(z) < 1e-2)
		return 0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z / 720.0)));
	return (expm1(z) - z) / (z * z);
}

/* The slip matrices for t: from the cache when this model made them for
 * this t (the intervals of a step's periods repeat a few lengths), else
 * made and kept in place of the oldest (root finding does not come here). */
static const hs_seg_mats *slip_mats(ivctx *c, double t)
{
	hs_drv *d = c->d;
	if (memcmp(&d->cache_m, c->m, sizeof d->cache_m) != 0) {
		d->cache_m = *c->m;
		for (unsigned k = 0; k < HS_DRV_CACHE; k++)
			d->cache[k].t = -1.0;
	}
	for (unsigned k = 0; k < HS_DRV_CACHE; k++)
		if (d->cache[k].t == t)
			return &d->cache[k];
	hs_seg_mats *o = &d->cache[d->cache_next++ % HS_DRV_CACHE];
	hs_seg_slip_mats(c->m, t, o);
	return o;
}

/* The state after t seconds in x's modes; cached: t is an interval's
 * length (or what is left of it), worth keeping its matrices for. */
static void traj(ivctx *c, const ivx *x, double t, ivx *o, bool cached)
{
	const hs_seg_model *m = c->m;
	*o = *x;
	if (x->c == 1 || x->c == -1) {
		const double V = x->c > 0 ? c->src.Vp : c->src.Vn;
		if (x->s == 0) { /* held rotor: the current alone, first order */
			const double iss = V / m->R;
			o->i = m->L > 0.0 ? iss + (x->i - iss) * exp(-m->R * t / m->L) : iss;
			o->w = 0.0;
			return;
		}
		double dth;
		const double te = c->mc->tl_Nm + c->mc->tc_Nm * x->s;
		if (cached)
			hs_seg_slip_apply(m, slip_mats(c, t), x->i, x->w, V, te, &o->i, &o->w,
					  &dth);
		else
			hs_seg_slip(m, x->i, x->w, V, te, t, &o->i, &o->w, &dth);
		o->th = x->th + dth;
		return;
	}
	o->i = held_current(c, x->c);
	if (x->s == 0) {
		o->w = 0.0;
		return;
	}
	/* the torque held: J dw/dt = Kt i - te - b w */
	const double a = -m->b / m->J;
	const double k = (m->Kt * o->i - c->mc->tl_Nm - c->mc->tc_Nm * x->s) / m->J;
	const double z = a * t, e1 = z != 0.0 ? expm1(z) / z : 1.0;
	o->w = x->w * exp(z) + k * t * e1;
	o->th = x->th + x->w * t * e1 + k * t * t * phi2(z);
}

/* The functions that stay >= 0 while x's modes hold, and which event each
 * one's crossing is. */
static unsigned guards(const ivctx *c, const ivx *x, double g[6], int kind[6])
{
	const hs_seg_model *m = c->m;
	const double Ke_w = m->Ke * x->w;
	const bool diode = c->src.Vp < c->src.Vn;
	unsigned n = 0;
	if (x->c == 1 || x->c == -1) {
		const double si = x->c * x->i; /* |i| in the mode's sign */
		/* the sign matters to the diodes, or to a limit on the other side */
		if (diode || (c->limdir & (x->c > 0 ? 2 : 1)))
			g[n] = si, kind[n++] = EV_I_ZERO;
		if (c->limdir & (x->c > 0 ? 1 : 2))
			g[n] = c->ilim - si, kind[n++] = EV_I_LIM;
	} else if (x->c == 0) {
		g[n] = Ke_w - c->src.Vp, kind[n++] = EV_REL_ZERO_P;
		g[n] = c->src.Vn - Ke_w, kind[n++] = EV_REL_ZERO_N;
	} else { /* at the limit while the supply can push it there */
		g[n] = x->c > 0 ? c->src.Vp - m->R * c->ilim - Ke_w
				: Ke_w - c->src.Vn - m->R * c->ilim;
		kind[n++] = EV_REL_LIM;
	}
	if (x->s != 0 && c->mc->tc_Nm > 0.0)
		g[n] = x->w * x->s, kind[n++] = EV_W_ZERO;
	if (x->s == 0 && (x->c == 1 || x->c == -1) && isfinite(c->mc->stick_Nm)) {
		const double drive = m->Kt * x->i - c->mc->tl_Nm;
		g[n] = c->mc->stick_Nm - drive, kind[n++] = EV_BRK_P;
		g[n] = c->mc->stick_Nm + drive, kind[n++] = EV_BRK_N;
	}
	return n;
}

/* The conduction mode a bridge gives at (i, w) (the current is continuous
 * with L > 0; algebraic, from w, with L = 0). */
static int decide_c(const ivctx *c, double i, double w)
{
	const hs_seg_model *m = c->m;
	const double Vp = c->src.Vp, Vn = c->src.Vn, Ke_w = m->Ke * w;
	if (!(m->L > 0.0)) {
		const double ia = (Vp - Ke_w) / m->R, ib = (Vn - Ke_w) / m->R;
		if (ia > 0.0)
			return (c->limdir & 1) && ia > c->ilim ? 2 : 1;
		if (ib < 0.0)
			return (c->limdir & 2) && -ib > c->ilim ? -2 : -1;
		return Vp == Vn ? 1 : 0;
	}
	if (i > 0.0)
		return (c->limdir & 1) && i >= c->ilim && Vp - m->R * c->ilim - Ke_w > 0.0 ? 2 : 1;
	if (i < 0.0)
		return (c->limdir & 2) && -i >= c->ilim && Ke_w - Vn - m->R * c->ilim > 0.0 ? -2
											    : -1;
	if (Vp - Ke_w > 0.0)
		return 1;
	if (Vn - Ke_w < 0.0)
		return -1;
	return Vp == Vn ? 1 : 0;
}

/* The current in mode cm at (i, w) (with L = 0, the algebraic one). */
static double current_in(const ivctx *c, int cm, double i, double w)
{
	if (cm != 1 && cm != -1)
		return held_current(c, cm);
	if (c->m->L > 0.0)
		return i;
	return ((cm > 0 ? c->src.Vp : c->src.Vn) - c->m->Ke * w) / c->m->R;
}

/* The mechanical mode at (i, w): turning, or at rest held while the drive
 * is within the static friction, else breaking away along it. */
static int decide_s(const ivctx *c, double i, double w)
{
	if (w != 0.0)
		return w > 0.0 ? 1 : -1;
	const double drive = c->m->Kt * i - c->mc->tl_Nm;
	if (fabs(drive) <= c->mc->stick_Nm)
		return 0;
	return drive >= 0.0 ? 1 : -1;
}

/* Enters the modes the bridge gives at x's state. */
static void enter(const ivctx *c, ivx *x)
{
	x->c = decide_c(c, x->i, x->w);
	x->i = current_in(c, x->c, x->i, x->w);
	x->s = decide_s(c, x->i, x->w);
}

/* The voltage's integral over t seconds from x to o. */
static double v_integral(const ivctx *c, const ivx *x, const ivx *o, double t)
{
	if (x->c == 1 || x->c == -1)
		return (x->c > 0 ? c->src.Vp : c->src.Vn) * t;
	/* the current held: the terminals at R i + Ke w (L di/dt = 0) */
	return c->m->R * held_current(c, x->c) * t + c->m->Ke * (o->th - x->th);
}

/* dw/dt and di/dt at o in its modes. */
static void rates(const ivctx *c, const ivx *o, double *dw, double *di)
{
	const hs_seg_model *m = c->m;
	*dw = 0.0, *di = 0.0;
	if (o->s != 0)
		*dw = (m->Kt * o->i - m->b * o->w - c->mc->tl_Nm - c->mc->tc_Nm * o->s) / m->J;
	if (o->c == 1 || o->c == -1) {
		const double V = o->c > 0 ? c->src.Vp : c->src.Vn;
		*di = m->L > 0.0 ? (V - m->R * o->i - m->Ke * o->w) / m->L : -m->Ke / m->R * *dw;
	}
}

/* The current's square integrated over a segment of t seconds from x to o
 * (x's modes throughout), for the losses with the PWM ripple in them: the
 * cubic through the ends' values and slopes, integrated exactly (the
 * Hermite mass matrix, over 420). A segment is a fraction of the
 * electrical time constant, and the error goes as its fourth power
 * (2.6e-6 of the losses at 20 kHz with L/R = 75 us, test_driver; 0.16 %
 * as for a current linear in each segment). */
static double i2_integral(const ivctx *c, const ivx *x, const ivx *o, double t)
{
	double dw, sa, sb;
	rates(c, x, &dw, &sa);
	rates(c, o, &dw, &sb);
	const double a = x->i, b = o->i, ma = sa * t, mb = sb * t;
	return t *
	       (156.0 * (a * a + b * b) + 108.0 * a * b + 4.0 * (ma * ma + mb * mb) -
		6.0 * ma * mb + 44.0 * (a * ma - b * mb) + 26.0 * (b * ma - a * mb)) /
	       420.0;
}

/* The rate of change of guard kind at o (its modes x's): from di/dt and
 * dw/dt of the modes, for the Newton steps of locate. */
static double guard_slope(const ivctx *c, const ivx *o, int kind)
{
	const hs_seg_model *m = c->m;
	double dw, di;
	rates(c, o, &dw, &di);
	switch (kind) {
	case EV_I_ZERO: return o->c * di;
	case EV_I_LIM: return -(o->c > 0 ? 1.0 : -1.0) * di;
	case EV_REL_ZERO_P: return m->Ke * dw;
	case EV_REL_ZERO_N: return -m->Ke * dw;
	case EV_REL_LIM: return (o->c > 0 ? -1.0 : 1.0) * m->Ke * dw;
	case EV_W_ZERO: return o->s * dw;
	case EV_BRK_P: return -m->Kt * di;
	case EV_BRK_N: return m->Kt * di;
	}
	return 0.0;
}

/* The instant in (0, h] at which guard k (of kind), >= 0 at 0 and < 0 at
 * h, crosses zero: Newton on the trajectory, kept inside its bracket
 * (the Illinois form of regula falsi where a step would leave it), at most
 * ROOT_ITERS steps. */
static double locate(ivctx *c, const ivx *x, unsigned k, int kind, double g0, double gh, double h)
{
	double lo = 0.0, hi = h, flo = g0 > 0.0 ? g0 : 1e-300, fhi = gh;
	double t = hi - fhi * (hi - lo) / (fhi - flo);
	int side = 0;
	for (int it = 0; it < ROOT_ITERS && hi - lo > 1e-15 * h; it++) {
		if (!(t > lo && t < hi))
			t = 0.5 * (lo + hi);
		ivx o;
		traj(c, x, t, &o, false);
		double g[6];
		int kinds[6];
		guards(c, &o, g, kinds); /* o keeps x's modes: the same guards */
		const double f = g[k];
		if (f >= 0.0) {
			lo = t, flo = f;
			if (side == -1)
				fhi /= 2.0;
			side = -1;
		} else {
			hi = t, fhi = f;
			if (side == 1)
				flo /= 2.0;
			side = 1;
		}
		const double df = guard_slope(c, &o, kind);
		const double tn = df != 0.0 ? t - f / df : -1.0;
		if (tn > lo && tn < hi) {
			if (fabs(tn - t) <= 1e-15 * h)
				return tn; /* converged: the transition sets the event's values */
			t = tn;
		} else {
			t = hi - fhi * (hi - lo) / (fhi - flo);
		}
	}
	return hi;
}

/* An event's new modes at the state o where it happened. Returns false
 * when it ends the interval (a chop). */
static bool transition(ivctx *c, int kind, ivx *o, bool *limited)
{
	const hs_seg_model *m = c->m;
	switch (kind) {
	case EV_I_ZERO: /* the current reaches 0: the other diode, or none */
		o->i = 0.0;
		o->c = o->c > 0 ? (c->src.Vn - m->Ke * o->w < 0.0 ? -1 : 0)
				: (c->src.Vp - m->Ke * o->w > 0.0 ? 1 : 0);
		if (o->c == 0 && o->s == 0)
			o->s = decide_s(c, 0.0, o->w);
		break;
	case EV_I_LIM:
		*limited = true;
		o->i = o->c > 0 ? c->ilim : -c->ilim;
		if (c->chop)
			return false;
		o->c = o->c > 0 ? 2 : -2;
		break;
	case EV_REL_LIM: o->c = o->c > 0 ? 1 : -1; break;
	case EV_REL_ZERO_P: o->c = 1, o->i = 0.0; break;
	case EV_REL_ZERO_N: o->c = -1, o->i = 0.0; break;
	case EV_W_ZERO:
		o->w = 0.0;
		o->s = decide_s(c, current_in(c, o->c, o->i, 0.0), 0.0);
		break;
	case EV_BRK_P: o->s = 1; break;
	case EV_BRK_N: o->s = -1; break;
	}
	return true;
}

/* h seconds of one bridge from x: gives the time it ran (h, or less when
 * the current limit chopped it). */
static double interval(ivctx *c, ivx *x, double h, bool *limited)
{
	enter(c, x);
	if (x->c == 2 || x->c == -2)
		*limited = true; /* held at the limit from the start */
	if (c->chop && (c->limdir & (x->c > 0 ? 1 : 2)) && fabs(x->i) >= c->ilim) {
		*limited = true; /* over the limit already: the comparator trips at once */
		return 0.0;
	}
	double rem = h;
	for (int seg = 0; seg < SEG_MAX && rem > 0.0; seg++) {
		double g0[6], g1[6];
		int kind[6], kind1[6];
		const unsigned n = guards(c, x, g0, kind);
		ivx e;
		traj(c, x, rem, &e, true);
		guards(c, &e, g1, kind1);
		double t_ev = rem;
		int k_ev = -1;
		if (seg < SEG_MAX - 1)
			for (unsigned k = 0; k < n; k++)
				if (g0[k] >= 0.0 && g1[k] < 0.0) {
					double t = locate(c, x, k, kind[k], g0[k], g1[k], rem);
					if (t < t_ev || k_ev < 0)
						t_ev = t, k_ev = kind[k];
				}
		if (k_ev < 0) { /* no event: the rest of the interval in these modes */
			c->v_int += v_integral(c, x, &e, rem);
			c->i2_int += c->d->losses ? i2_integral(c, x, &e, rem) : 0.0;
			*x = e;
			return h;
		}
		traj(c, x, t_ev, &e, false);
		c->v_int += v_integral(c, x, &e, t_ev);
		c->i2_int += c->d->losses ? i2_integral(c, x, &e, t_ev) : 0.0;
		rem -= t_ev;
		if (!transition(c, k_ev, &e, limited)) {
			*x = e;
			return h - rem;
		}
		*x = e;
	}
	return h;
}

/* ---- a step ---- */

/* The bridge that replaces a driving state chopped by the limit for the
 * rest of its period: the low side (sign-magnitude), the other diagonal
 * (locked anti-phase). */
static hs_drv_src chop_src(const hs_drv *d, int dir, double vbat)
{
	if (d->drive == HS_DRIVE_LOCKED_ANTIPHASE)
		return fixed(dir > 0 ? -vbat : vbat);
	return fixed(0.0);
}

static int limdir_of(int drives)
{
	return drives > 0 ? 1 : (drives < 0 ? 2 : 0);
}

/* A period's mean bridge (the average resolve), and the directions its
 * driving states push the current. */
static hs_drv_src mean_src(const double *len, const hs_drv_src *src, const int *drives, unsigned n,
			   int *limdir)
{
	double T = 0.0, Vp = 0.0, Vn = 0.0;
	*limdir = 0;
	for (unsigned k = 0; k < n; k++) {
		T += len[k], Vp += len[k] * src[k].Vp, Vn += len[k] * src[k].Vn;
		*limdir |= limdir_of(drives[k]);
	}
	return (hs_drv_src){Vp / T, Vn / T};
}

/* c's bridge for the average resolve: the period's mean, limited in the
 * directions its driving states push the current. */
static void set_average(ivctx *c, const double *len, const hs_drv_src *src, const int *drives,
			unsigned n)
{
	int lim;
	c->src = mean_src(len, src, drives, n, &lim);
	c->limdir = isfinite(c->ilim) ? lim : 0;
}

/* A piece of one of a switching period's intervals (its bridge src, the
 * direction it drives): chopped in the direction *chopped for the rest of
 * the period once the limit has ended a driving state, which *chopped
 * then names. */
static void switched_piece(ivctx *c, ivx *x, const hs_drv *d, hs_drv_src src, int drives,
			   int *chopped, double piece, double vbat, bool *limited)
{
	const bool chop_state = *chopped && drives == *chopped;
	c->src = chop_state ? chop_src(d, *chopped, vbat) : src;
	c->limdir = isfinite(c->ilim) && !chop_state ? limdir_of(drives) : 0;
	const double ran = interval(c, x, piece, limited);
	if (ran < piece) { /* chopped: the rest in the other state */
		*chopped = drives;
		c->src = chop_src(d, drives, vbat);
		c->limdir = 0;
		interval(c, x, piece - ran, limited);
	}
}

double hs_drv_mean_voltage(const hs_drv *d, double dc, double vbat, double i)
{
	double len[HS_DRV_MAX_IV];
	hs_drv_src src[HS_DRV_MAX_IV];
	int drives[HS_DRV_MAX_IV], lim;
	const unsigned n = hs_drv_period(d, dc, vbat, len, src, drives);
	const hs_drv_src m = mean_src(len, src, drives, n, &lim);
	return i < 0.0 ? m.Vn : m.Vp;
}

void hs_drv_step(hs_drv *d, const hs_seg_model *m, const hs_drv_mech *mc, double dc, double vbat,
		 double h, double i0, double w0, double *i1, double *w1, double *dth_rev)
{
	double len[HS_DRV_MAX_IV];
	hs_drv_src src[HS_DRV_MAX_IV];
	int drives[HS_DRV_MAX_IV];
	const unsigned n = hs_drv_period(d, dc, vbat, len, src, drives);
	const double ilim = d->ilim_A > 0.0 ? d->ilim_A : INFINITY;
	ivctx c = {.d = d, .m = m, .mc = mc, .ilim = ilim};
	ivx x = {.i = i0, .w = w0};
	bool limited = false;
	if (d->resolve == HS_RESOLVE_AVERAGE) { /* the period's mean bridge, held */
		set_average(&c, len, src, drives, n);
		interval(&c, &x, h, &limited);
		d->i_sample_A = x.i;
	} else {
		c.chop = true;
		for (unsigned p = 0; p < d->n_pwm; p++) {
			const bool last = p + 1 == d->n_pwm;
			int chopped = 0; /* the direction the limit chopped in this period */
			double t_in = 0.0;
			if (last && d->sample_s <= 0.0)
				d->i_sample_A = x.i;
			for (unsigned k = 0; k < n; k++) {
				/* the sample instant inside this interval: two pieces */
				const double cut =
				    last && d->sample_s > t_in && d->sample_s <= t_in + len[k]
					? d->sample_s - t_in
					: len[k];
				t_in += len[k];
				switched_piece(&c, &x, d, src[k], drives[k], &chopped, cut, vbat,
					       &limited);
				if (cut < len[k]) {
					d->i_sample_A = x.i;
					switched_piece(&c, &x, d, src[k], drives[k], &chopped,
						       len[k] - cut, vbat, &limited);
				} else if (last && d->sample_s == t_in) {
					d->i_sample_A = x.i; /* the sample at the interval's end */
				}
			}
		}
	}
	d->i_A = x.i;
	d->v_mean_V = c.v_int / h;
	d->i2_mean_A2 = c.i2_int / h;
	d->limited = limited;
	*i1 = x.i;
	*w1 = x.w;
	*dth_rev = x.th / HS_TWO_PI;
}

double hs_drv_start_current(const hs_drv *d, const hs_seg_model *m, double dc, double vbat,
			    double i0, double w0)
{
	if (m->L > 0.0)
		return i0;
	double len[HS_DRV_MAX_IV];
	hs_drv_src src[HS_DRV_MAX_IV];
	int drives[HS_DRV_MAX_IV];
	const unsigned n = hs_drv_period(d, dc, vbat, len, src, drives);
	const hs_drv_mech mc = {0};
	ivctx c = {
	    .m = m, .mc = &mc, .ilim = d->ilim_A > 0.0 ? d->ilim_A : INFINITY, .src = src[0]};
	if (d->resolve == HS_RESOLVE_AVERAGE)
		set_average(&c, len, src, drives, n);
	else
		c.limdir = isfinite(c.ilim) ? limdir_of(drives[0]) : 0;
	return current_in(&c, decide_c(&c, i0, w0), i0, w0);
}
