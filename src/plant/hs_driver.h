/* The power stage of one axis (internal to the plant): an H-bridge
 * between the supply and the motor, solved exactly per segment.
 *
 * Every PWM period is a sequence of intervals in which the bridge holds
 * one state: a side on (a fixed terminal voltage), or a dead time with
 * both switches of a leg off, where the current's own sign picks the
 * diode that carries it (a terminal voltage Vp while i > 0, Vn while
 * i < 0, and the current held at 0 while the back-EMF lies between the
 * two: discontinuous conduction). A bridge turned off (coast) is such an
 * interval the whole step. A cycle-by-cycle current limit ends the
 * driving state for the rest of the period when |i| reaches it.
 *
 * Within an interval the motion is exact: the closed forms of
 * hs_segment.h while a voltage acts, a first-order mechanical closed form
 * while the current is held (at 0, or at the limit), and every event (the
 * current reaching 0 or the limit, the back-EMF leaving the diodes'
 * window, a speed crossing zero, a breakaway) located on the trajectory
 * with a bracketed root finder of fixed iteration cap. resolve = average
 * takes one interval a step with the period's mean Vp and Vn; switching
 * takes every interval of every period. A fixed amount of arithmetic a
 * step, no allocation, no system call: RT-safe. */
#ifndef HS_DRIVER_H
#define HS_DRIVER_H

#include <stdbool.h>

#include "hilsim/motor.h"
#include "hilsim/status.h"
#include "hs_segment.h"

/* One interval's bridge: the terminal voltage while i > 0 (Vp) and while
 * i < 0 (Vn), Vp <= Vn (equal when a switch sets it whatever the sign). */
typedef struct hs_drv_src {
	double Vp, Vn;
} hs_drv_src;

#define HS_DRV_MAX_IV 5 /* intervals in one PWM period, at most */
#define HS_DRV_CACHE  6 /* slip matrices kept (a period has 3 lengths; chops add) */

typedef struct hs_drv {
	bool on;
	hs_drive_mode drive;
	hs_zero_duty zero;
	hs_pwm_resolve resolve;
	double T_pwm_s, td_s, Vd_V, ilim_A, sample_s;
	unsigned n_pwm; /* PWM periods a step (switching) */
	/* what the last step did, for the sensor view */
	double i_A;        /* the current at the end of the step */
	double i_sample_A; /* the current at the sample point of the step's last period */
	double v_mean_V;   /* the terminal voltage's mean over the step */
	bool losses;       /* integrate the current's square (a thermal model is on) */
	double i2_mean_A2; /* then its mean over the step, ripple and all */
	bool limited;      /* the current limit acted in the step */
	double n_limited;  /* steps in which it acted */
	/* the slip matrices of the few interval lengths a step repeats (its
	 * PWM periods share them), for the model they were made for */
	hs_seg_mats cache[HS_DRV_CACHE];
	hs_seg_model cache_m;
	unsigned cache_next;
} hs_drv;

/* From mp's [driver] keys for step dt_s: d->on = false without them.
 * Refuses a switching resolve whose step is not a whole number of PWM
 * periods. Init time. */
hs_status hs_drv_init(hs_drv *d, const hs_motor_params *mp, double dt_s, hs_err *err);

/* One period's intervals for the applied duty dc at supply vbat: their
 * lengths in seconds, their bridges, and which of them drive the current
 * (+1, -1: the limit ends them; 0: not). Gives their number. */
unsigned hs_drv_period(const hs_drv *d, double dc, double vbat, double len_s[HS_DRV_MAX_IV],
		       hs_drv_src src[HS_DRV_MAX_IV], int drives[HS_DRV_MAX_IV]);

/* The friction and load an axis's step sees (as hs_seg_step takes them). */
typedef struct hs_drv_mech {
	double tc_Nm;    /* kinetic Coulomb friction while moving */
	double stick_Nm; /* a rotor at rest stays held while |Kt i - tl| is within it
			  * (INFINITY: locked; -1: no friction) */
	double tl_Nm;    /* load at the motor shaft */
} hs_drv_mech;

/* One step of h seconds from (i0, w0) with duty dc applied: the state at
 * its end and the angle advanced in turns; d's last-step outputs are set.
 * RT-safe. */
void hs_drv_step(hs_drv *d, const hs_seg_model *m, const hs_drv_mech *mc, double dc, double vbat,
		 double h, double i0, double w0, double *i1, double *w1, double *dth_rev);

/* The period's mean terminal voltage for a current of i's sign (the
 * average resolve's bridge). RT-safe. */
double hs_drv_mean_voltage(const hs_drv *d, double dc, double vbat, double i);

/* The current as a step with duty dc begins from (i0, w0): i0 with L > 0,
 * the algebraic current of the first interval with L = 0. RT-safe. */
double hs_drv_start_current(const hs_drv *d, const hs_seg_model *m, double dc, double vbat,
			    double i0, double w0);

#endif
