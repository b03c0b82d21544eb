/* A foreign FMU for hilsim's import tests: a DC motor driving a load
 * through a compliant shaft with backlash, written directly against the
 * FMI 3.0 Co-Simulation API (nothing of hilsim's plant is used).
 *
 *   L di/dt   = d*Vbat - R i - Ke w1
 *   J1 dw1/dt = Kt i - tau_s - b1 w1          tau_s = k dz(th1 - th2) + c (w1 - w2)
 *   J2 dw2/dt = tau_s - b2 w2 - tau_load      (in contact; 0 in the gap)
 *   dz(x) = x - gap (x > gap), x + gap (x < -gap), 0 between
 *
 * Classic RK4 at a fixed internal step (h_int = 10 us) inside each doStep.
 * Build variants for the malformed-FMU tests:
 *   -DTWOMASS_NO_DOSTEP   the binary lacks fmi3DoStep
 *   -DTWOMASS_CRASH       fmi3InstantiateCoSimulation dereferences NULL
 * and the parameter fail_after_steps makes doStep return fmi3Error;
 * terminate_after_steps makes it set terminateSimulation after that many;
 * crash_at_step and hang_at_step make that doStep raise SIGSEGV or never
 * return (for the supervised import);
 * spin_us makes each doStep busy-wait that long (at least), a model too
 * slow for its period, for the warm-up refusal. */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "../../../src/fmi/api/fmi3.h"

enum {
	VR_TIME,
	VR_DUTY,
	VR_LOAD,
	VR_VBAT,
	VR_R,
	VR_L,
	VR_KT,
	VR_KE,
	VR_J1,
	VR_J2,
	VR_K,
	VR_C,
	VR_GAP,
	VR_B1,
	VR_B2,
	VR_FAIL_AFTER, /* Int32 */
	VR_TH1,
	VR_W1,
	VR_TH2,
	VR_W2,
	VR_I,
	VR_TAU_S,
	VR_SPIN_US, /* parameter: doStep busy-waits this long (a slow model, for the timing check)
		     */
	VR_TERMINATE_AFTER, /* parameter: after this many doSteps, ask to end (terminateSimulation)
			     */
	VR_CRASH_AT,        /* parameter: doStep number N raises SIGSEGV */
	VR_HANG_AT,         /* parameter: doStep number N never returns */
	VR_COUNT
};

#define H_INT 1e-5

typedef struct inst {
	double v[VR_COUNT]; /* every Float64 by value reference */
	int32_t fail_after;
	long long steps_done; /* internal steps: time = steps_done*H_INT */
	long long comm_steps;
	int mode; /* 0 instantiated, 1 init, 2 step */
	fmi3LogMessageCallback log;
	fmi3InstanceEnvironment env;
} inst;

static void say(inst *x, fmi3Status st, const char *msg)
{
	if (x->log)
		x->log(x->env, st, st == fmi3OK ? "logEvents" : "logStatusError", msg);
}

static double dz(double x, double gap)
{
	return x > gap ? x - gap : x < -gap ? x + gap : 0.0;
}

/* state s = {i, w1, th1, w2, th2} */
static void deriv(const inst *x, const double *s, double *ds, double *tau_s)
{
	const double *v = x->v;
	double d = v[VR_DUTY] < -1 ? -1 : v[VR_DUTY] > 1 ? 1 : v[VR_DUTY];
	double twist = s[2] - s[4];
	double contact = fabs(twist) > v[VR_GAP];
	double ts = v[VR_K] * dz(twist, v[VR_GAP]) + contact * v[VR_C] * (s[1] - s[3]);
	ds[0] = (d * v[VR_VBAT] - v[VR_R] * s[0] - v[VR_KE] * s[1]) / v[VR_L];
	ds[1] = (v[VR_KT] * s[0] - ts - v[VR_B1] * s[1]) / v[VR_J1];
	ds[2] = s[1];
	ds[3] = (ts - v[VR_B2] * s[3] - v[VR_LOAD]) / v[VR_J2];
	ds[4] = s[3];
	if (tau_s)
		*tau_s = ts;
}

__attribute__((unused)) static void rk4(inst *x)
{
	double s[5] = {x->v[VR_I], x->v[VR_W1], x->v[VR_TH1], x->v[VR_W2], x->v[VR_TH2]};
	double k1[5], k2[5], k3[5], k4[5], t[5];
	deriv(x, s, k1, NULL);
	for (int j = 0; j < 5; j++)
		t[j] = s[j] + 0.5 * H_INT * k1[j];
	deriv(x, t, k2, NULL);
	for (int j = 0; j < 5; j++)
		t[j] = s[j] + 0.5 * H_INT * k2[j];
	deriv(x, t, k3, NULL);
	for (int j = 0; j < 5; j++)
		t[j] = s[j] + H_INT * k3[j];
	deriv(x, t, k4, NULL);
	for (int j = 0; j < 5; j++)
		s[j] += H_INT / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
	x->v[VR_I] = s[0];
	x->v[VR_W1] = s[1];
	x->v[VR_TH1] = s[2];
	x->v[VR_W2] = s[3];
	x->v[VR_TH2] = s[4];
	deriv(x, s, k1, &x->v[VR_TAU_S]);
}

static void defaults(inst *x)
{
	memset(x->v, 0, sizeof x->v);
	x->v[VR_VBAT] = 48;
	x->v[VR_R] = 2.45;
	x->v[VR_L] = 0.513e-3;
	x->v[VR_KT] = 0.0538;
	x->v[VR_KE] = 0.0538;
	x->v[VR_J1] = 3.47e-6;
	x->v[VR_J2] = 6e-6;
	x->v[VR_K] = 2.0;
	x->v[VR_C] = 2e-4;
	x->v[VR_GAP] = 0.01;
	x->v[VR_B1] = 1e-6;
	x->v[VR_B2] = 1e-6;
	x->fail_after = 0;
	x->steps_done = x->comm_steps = 0;
	x->mode = 0;
}

const char *fmi3GetVersion(void)
{
	return "3.0";
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res,
					 fmi3Boolean visible, fmi3Boolean logging,
					 fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
					 const fmi3ValueReference req[], size_t nreq,
					 fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
					 fmi3IntermediateUpdateCallback update)
{
	(void)name, (void)res, (void)visible, (void)logging, (void)eventModeUsed,
	    (void)earlyReturnAllowed, (void)req, (void)nreq, (void)update;
#ifdef TWOMASS_CRASH
	volatile int *boom = NULL;
	*boom = 1;
#endif
	if (!token || strcmp(token, "{twomass-backlash-1}") != 0) {
		if (log)
			log(env, fmi3Error, "logStatusError", "wrong instantiation token");
		return NULL;
	}
	inst *x = calloc(1, sizeof *x);
	if (!x)
		return NULL;
	x->log = log;
	x->env = env;
	defaults(x);
	return x;
}

void fmi3FreeInstance(fmi3Instance i)
{
	free(i);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean a, fmi3Float64 b, fmi3Float64 t0,
				       fmi3Boolean c, fmi3Float64 d)
{
	(void)a, (void)b, (void)c, (void)d;
	inst *x = i;
	if (t0 != 0.0) {
		say(x, fmi3Error, "start time must be 0");
		return fmi3Error;
	}
	x->mode = 1;
	return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance i)
{
	((inst *)i)->mode = 2;
	return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance i)
{
	inst *x = i;
	defaults(x);
	return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance i)
{
	(void)i;
	return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[],
			  size_t nv)
{
	inst *x = i;
	if (n != nv)
		return fmi3Error;
	for (size_t k = 0; k < n; k++) {
		if (vr[k] >= VR_COUNT || vr[k] == VR_FAIL_AFTER)
			return fmi3Error;
		v[k] = vr[k] == VR_TIME ? (double)x->steps_done * H_INT : x->v[vr[k]];
	}
	return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
			  const fmi3Float64 v[], size_t nv)
{
	inst *x = i;
	if (n != nv)
		return fmi3Error;
	for (size_t k = 0; k < n; k++) {
		bool input = vr[k] == VR_DUTY || vr[k] == VR_LOAD;
		bool param = (vr[k] >= VR_VBAT && vr[k] <= VR_B2) || vr[k] >= VR_SPIN_US;
		if (!input && !(param && x->mode < 2)) {
			say(x, fmi3Error, "set: not an input, or a parameter after initialization");
			return fmi3Error;
		}
		x->v[vr[k]] = v[k];
	}
	return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[],
			size_t nv)
{
	inst *x = i;
	if (n != nv)
		return fmi3Error;
	for (size_t k = 0; k < n; k++) {
		if (vr[k] != VR_FAIL_AFTER)
			return fmi3Error;
		v[k] = x->fail_after;
	}
	return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance i, const fmi3ValueReference vr[], size_t n,
			const fmi3Int32 v[], size_t nv)
{
	inst *x = i;
	if (n != nv)
		return fmi3Error;
	for (size_t k = 0; k < n; k++) {
		if (vr[k] != VR_FAIL_AFTER || x->mode == 2)
			return fmi3Error;
		x->fail_after = v[k];
	}
	return fmi3OK;
}

/* The types this model has none of: any reference is wrong. */
#define NONE(T)                                                                                    \
	fmi3Status fmi3Get##T(fmi3Instance i, const fmi3ValueReference vr[], size_t n,             \
			      fmi3##T v[], size_t nv)                                              \
	{                                                                                          \
		(void)i, (void)vr, (void)v, (void)nv;                                              \
		return n ? fmi3Error : fmi3OK;                                                     \
	}                                                                                          \
	fmi3Status fmi3Set##T(fmi3Instance i, const fmi3ValueReference vr[], size_t n,             \
			      const fmi3##T v[], size_t nv)                                        \
	{                                                                                          \
		(void)i, (void)vr, (void)v, (void)nv;                                              \
		return n ? fmi3Error : fmi3OK;                                                     \
	}
NONE(Float32)
NONE(Int64)
NONE(UInt32)
NONE(Boolean)

#ifndef TWOMASS_NO_DOSTEP
fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
		      fmi3Boolean *ev, fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last)
{
	(void)noSet;
	inst *x = i;
	*ev = *term = *early = false;
	*last = t;
	double n = nearbyint(h / H_INT);
	if (x->mode != 2 || n < 1 || fabs(n * H_INT - h) > 1e-9 * h) {
		say(x, fmi3Error, "doStep: not in step mode, or h not a multiple of 10 us");
		return fmi3Error;
	}
	if (fabs(t - (double)x->steps_done * H_INT) > 1e-9) {
		say(x, fmi3Error, "doStep: the communication point is not the FMU's time");
		return fmi3Error;
	}
	if (x->fail_after > 0 && x->comm_steps >= x->fail_after) {
		char msg[96];
		snprintf(msg, sizeof msg, "doStep %lld: the model fails here (fail_after_steps)",
			 x->comm_steps);
		say(x, fmi3Error, msg);
		return fmi3Error;
	}
	if (x->v[VR_CRASH_AT] > 0 && (double)x->comm_steps + 1 >= x->v[VR_CRASH_AT])
		raise(SIGSEGV);
	while (x->v[VR_HANG_AT] > 0 && (double)x->comm_steps + 1 >= x->v[VR_HANG_AT])
		sleep(1);
	if (x->v[VR_SPIN_US] > 0) {
		struct timespec a, b;
		clock_gettime(CLOCK_MONOTONIC, &a);
		do
			clock_gettime(CLOCK_MONOTONIC, &b);
		while ((double)(b.tv_sec - a.tv_sec) * 1e6 +
			   (double)(b.tv_nsec - a.tv_nsec) * 1e-3 <
		       x->v[VR_SPIN_US]);
	}
	for (long long k = 0; k < (long long)n; k++) {
		rk4(x);
		x->steps_done++;
	}
	x->comm_steps++;
	*last = (double)x->steps_done * H_INT;
	if (x->v[VR_TERMINATE_AFTER] > 0 && (double)x->comm_steps >= x->v[VR_TERMINATE_AFTER]) {
		say(x, fmi3OK,
		    "doStep: the model ends the simulation here (terminate_after_steps)");
		*term = true;
	}
	return fmi3OK;
}
#endif
