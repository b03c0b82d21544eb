/* A bank of N independent DC motor axes stepped together at a fixed dt.
 *
 * One lap per axis:  duty -> V = d*Vbat -> i -> tau = Kt*i -> omega -> theta
 * -> encoder counts. Each axis has its own parameters and solver
 * coefficients (see solver.h). The bank is allocated once with
 * hs_plant_new(); hs_plant_step() then allocates nothing, makes no system
 * call and takes no lock, so it may run on a real-time thread.
 *
 * Coulomb friction uses a stick/slip rule so that the rotor does not chatter
 * around zero speed: a stopped rotor stays stopped while the net drive
 * torque is within +-tau_coulomb, and a rotor whose speed would cross zero
 * within a step stops at zero instead.
 *
 * Duty outside the mode's range is clamped and a NaN duty is taken as 0;
 * both are counted per axis. If a state nevertheless becomes non-finite or
 * absurd (|i| or |omega| or a step's angle reaching 1e9 A, rad/s, rev: forward
 * Euler forced past its limit), the axis keeps its last good state and
 * latches HS_AXIS_FAULT_NONFINITE.
 */
#ifndef HILSIM_PLANT_H
#define HILSIM_PLANT_H

#include <stddef.h>
#include <stdint.h>

#include "hilsim/motor.h"
#include "hilsim/solver.h"
#include "hilsim/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs_plant hs_plant; /* opaque */

/* Axis flags (bit set). */
enum {
	HS_AXIS_FAULT_NONFINITE = 1u << 0, /* latched: state went non-finite or out of range */
	HS_AXIS_ENC_SATURATED = 1u << 1, /* last step moved more counts than the counter can show */
	HS_AXIS_DUTY_CLAMPED = 1u << 2,  /* reply only: a duty was clamped to the mode's range
					    since the previous reply */
	HS_AXIS_CURRENT_LIMITED = 1u << 3, /* the power stage's current limit acted in the
					      last step ([driver] current_limit_A) */
};

/* What one axis did over one step, sampled at the step's start t[n] with
 * the input of that step applied. This is one row of the offline trace. */
typedef struct hs_axis_sample {
	double duty;              /* duty after clamping, dimensionless */
	double voltage_V;         /* applied average voltage d*Vbat */
	double current_A;         /* winding current at t[n] */
	double torque_Nm;         /* motor torque Kt*i at t[n] */
	double omega_rad_s;       /* shaft speed at t[n] */
	double theta_rad;         /* shaft angle at t[n] */
	int64_t count;            /* encoder count at t[n], wrapped to counter_bits */
	double winding_C;         /* winding temperature at t[n]; NaN without a thermal model */
	double current_sampled_A; /* a power stage resolving the PWM (resolve = switching):
				   * the current the ECU read as of t[n], the sensor's (at
				   * sample_point of the last PWM period before t[n]); NaN
				   * otherwise, where it is current_A */
} hs_axis_sample;

/* The sensor view of one axis now (after the latest step). */
typedef struct hs_axis_sensor {
	int64_t count;      /* wrapped to counter_bits, signed */
	unsigned ab;        /* bit 0 = A, bit 1 = B */
	bool index;         /* index pulse high */
	double omega_rad_s; /* telemetry: speed */
	double current_A;   /* telemetry: current at the end of the step (with a power stage
			     * resolving the PWM, at its sample point in the last period) */
	double voltage_V;   /* telemetry: voltage applied over the last step */
	double winding_C;   /* winding temperature; NaN without a thermal model */
	unsigned flags;     /* HS_AXIS_* */
} hs_axis_sensor;

/* Per-axis counters of what was corrected or flagged; nothing is silent. */
typedef struct hs_axis_counters {
	uint64_t duty_nan;        /* NaN/inf duty taken as 0 */
	uint64_t duty_clamped;    /* finite duty outside the range, clamped */
	uint64_t enc_saturated;   /* steps with HS_AXIS_ENC_SATURATED */
	uint64_t nonfinite_steps; /* steps rejected because the state went non-finite */
	uint64_t current_limited; /* steps in which the power stage's current limit acted */
} hs_axis_counters;

/* Allocates a bank of n_axes (>= 1) axes, all unconfigured. Init time. */
HS_API hs_status hs_plant_new(size_t n_axes, hs_plant **out, hs_err *err);
HS_API void hs_plant_free(hs_plant *p);
HS_API size_t hs_plant_axes(const hs_plant *p);

/* Validates p, discretises it for solver s at dt_s (see hs_discretize) and
 * installs it on one axis, with the state reset to rest at angle 0. The
 * step size is shared: every axis of a bank must use the same dt_s.
 * The parameters are copied. Init time. */
HS_API hs_status hs_plant_configure(hs_plant *p, size_t axis, const hs_motor_params *mp,
				    hs_solver s, double dt_s, bool force, hs_err *err);

/* Installs coefficients d (from hs_discretize with the bank's dt) and the
 * parameters of mp on one axis without touching its state: a fault that
 * changes R or the friction mid-run swaps in a set computed before the
 * loop. RT-safe (copies numbers). */
HS_API void hs_plant_set_coeffs(hs_plant *p, size_t axis, const hs_discrete *d,
				const hs_motor_params *mp);

/* Every axis back to rest at angle 0, its counters zeroed, its rotor
 * released and its supply at the configured voltage; the step count back
 * to 0. The coefficients stay (a fault that swapped them restores its own).
 * RT-safe: it writes numbers only. */
HS_API void hs_plant_reset(hs_plant *p);

/* Holds the rotor still (locked-rotor fault) or releases it. RT-safe. */
HS_API void hs_plant_set_locked(hs_plant *p, size_t axis, bool locked);

/* Supply voltage used from the next step on (battery events). RT-safe. */
HS_API void hs_plant_set_vbat(hs_plant *p, size_t axis, double vbat_V);

/* Steps every axis once. duty[k] is axis k's duty; load_Nm may be NULL (no
 * load) or give the load torque at the output shaft. If pre is non-NULL,
 * pre[k] receives axis k's sample at the start of the step. The arrays hold
 * hs_plant_axes() entries and are only read/written during the call.
 * RT-safe: no allocation, no system call. */
HS_API void hs_plant_step(hs_plant *p, const double *duty, const double *load_Nm,
			  hs_axis_sample *pre);

/* As hs_plant_step, for axes first..first+count-1 only, with the arrays
 * indexed from `first` as well. Ranges that do not overlap may be stepped
 * from different threads at once. It does not advance hs_plant_steps():
 * the count is the bank's, and only hs_plant_step advances it (sim time
 * t0 + steps*dt then stays the same for every axis). */
HS_API void hs_plant_step_range(hs_plant *p, size_t first, size_t count, const double *duty,
				const double *load_Nm, hs_axis_sample *pre);

/* Reads one axis's sensor view. RT-safe. */
HS_API void hs_plant_sensor(const hs_plant *p, size_t axis, hs_axis_sensor *out);

/* Raw 64-bit count and the angle in radians (revolutions kept exactly as an
 * integer plus a fraction; see docs/plant.md). RT-safe. */
HS_API int64_t hs_plant_count_raw(const hs_plant *p, size_t axis);
HS_API double hs_plant_theta_rad(const hs_plant *p, size_t axis);

HS_API void hs_plant_counters(const hs_plant *p, size_t axis, hs_axis_counters *out);

/* One axis's HS_AXIS_FAULT_NONFINITE and HS_AXIS_ENC_SATURATED flags alone
 * (hs_plant_sensor without the rest). RT-safe. */
HS_API unsigned hs_plant_axis_flags(const hs_plant *p, size_t axis);

/* The sample hs_plant_step would give for axis with duty applied now (the
 * state at the step's start, the duty clamped and its voltage, the current
 * as the step starts), without stepping: an FMU's outputs read between
 * setting its inputs and its next step. RT-safe. */
HS_API void hs_plant_preview(const hs_plant *p, size_t axis, double duty, hs_axis_sample *out);

/* The whole bank's state (every axis's state, coefficients, supply, lock
 * and counters, and the step count) as bytes: hs_plant_state_bytes() of
 * them. hs_plant_restore() of a saved state puts the bank back exactly
 * (an FMU's get/set and serialized state). The bytes are only meaningful
 * to a bank of the same axis count in the same build. RT-safe (copies). */
HS_API size_t hs_plant_state_bytes(const hs_plant *p);
HS_API void hs_plant_save(const hs_plant *p, void *buf);
HS_API void hs_plant_restore(hs_plant *p, const void *buf);

/* Number of steps taken since configuration; sim time is t0 + steps*dt. */
HS_API uint64_t hs_plant_steps(const hs_plant *p);

#ifdef __cplusplus
}
#endif
#endif
